# pip install pre-commit && pre-commit install: ruff (the configuration of pyproject.toml) on every commit
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff
