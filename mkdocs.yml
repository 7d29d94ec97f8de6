site_name: goop
site_description: Games of ordered preference on the road, a PettingZoo benchmark with a lexicographic planner
repo_url: https://github.com/goop-benchmark/goop
docs_dir: docs
site_dir: out/site
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_root_heading: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
nav:
  - Home: index.md
  - Environment: environment.md
  - Tasks: tasks.md
  - Leaderboard: leaderboard.md
  - The planner:
      - Lexicographic IBR over time: planner.md
      - Among vehicles it does not control: planner-safety.md
      - Held-out safety table: planner-safety-table.md
  - Learning: learning.md
  - Integrations: integrations.md
  - Command line: cli.md
  - "The paper's results":
      - Result 1: result1.md
      - Table I: table1.md
  - Research history: research-history.md
  - API reference: api.md
