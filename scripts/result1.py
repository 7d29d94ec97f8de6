"""Result 1 of the paper: the Result-1 criteria (``goop.result1``) on seed 0 and on Monte Carlo
variations of ``highway`` and ``city``, every vehicle planned by IBR over time (L = 1), and the
stacked figure of both scenarios on seed 0.

    python scripts/result1.py                      # seeds 0..9 perturbed -> docs/result1.md, docs/result1.png
    python scripts/result1.py --seeds 0 1 2 --output-folder out/result1
    python scripts/result1.py --scenarios docs/result1/round3/variant-a-highway.toml \
        docs/result1/round3/variant-a-city.toml --output-folder docs/result1/variant-a
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from goop.result1 import SCENARIOS, study  # noqa: E402
from goop_env.files import atomic_write_text  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)), help="seeds of the variations")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), metavar="NAME_OR_TOML",
                        help="the highway and city scenarios: built-in names or scenario files (default: highway city)")
    parser.add_argument("--output-folder", default="docs", help="where result1.md and result1.png go")
    args = parser.parse_args(argv)
    folder = Path(args.output_folder)
    results = study(args.seeds, scenarios=args.scenarios, progress=True)
    command = " ".join(["python scripts/result1.py", *(["--scenarios", *args.scenarios]
                                                       if list(args.scenarios) != list(SCENARIOS) else []),
                        "--seeds", *map(str, args.seeds)])
    lines = ["# Result 1: the preference orders decide who makes way", "",
             f"`{command}`: every vehicle planned by "
             "lexicographic IBR over time (L = 1, the scenario's T and T_l); seed 0 unperturbed, and "
             f"{len(args.seeds)} Monte Carlo variations (`perturb=True`). Criteria: `goop/result1.py`.", ""]
    for name in args.scenarios:
        r = results[name]
        lines += [f"## {name}", "", "| criterion | seed 0 | variations |", "|---|---|---|"]
        n = len(r["variations"])
        for criterion, ok in r["nominal"].items():
            hits = sum(v[criterion] for v in r["variations"])
            lines.append(f"| {criterion} | {'yes' if ok else 'no'} | {hits}/{n} |")
        lines.append("")
    atomic_write_text(folder / "result1.md", "\n".join(lines))
    from goop.cli import main as goop

    goop(["rollout", "--compare", ",".join(args.scenarios), "--policy", "all=lexibr", "--seed", "0",
          "--plot", str(folder / "result1.png"), "--quiet"])
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
