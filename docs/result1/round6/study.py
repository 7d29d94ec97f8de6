"""Round 6 (docs/result1/README.md): the Result 1 criteria of the built-in `highway` and `city` on
seed 0 and on the Monte Carlo seeds 0-99, one JSON file per scenario, and the table per set of
ten seeds (``python docs/result1/round6/study.py [--radius 5.0] [--tag builtin]``; ``--summary``
prints the tables of the JSON files here). ``--radius``: the scenarios with another collision
length (design C1's 5.0 m)."""

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))


def run(name: str, radius: float | None, tag: str) -> None:
    from goop.result1 import study
    from goop_env.scenarios import get_scenario

    scenario = get_scenario(name) if radius is None else replace(get_scenario(name), collision_radius=radius)
    path = HERE / f"{tag}-{name}.toml"
    path.write_text(scenario.to_toml())
    out = study(list(range(100)), scenarios=[str(path)])[str(path)]
    path.unlink()
    (HERE / f"{tag}-{name}.json").write_text(json.dumps({"nominal": out["nominal"], "variations": out["variations"]}))


def table(tag: str) -> str:
    lines, joint = [f"### {tag}", "", "| criterion | seed 0 | " + " | ".join(f"{i}-{i + 9}" for i in range(0, 100, 10))
                    + " | of 100 |", "|---" * 13 + "|"], None
    for name in ("highway", "city"):
        data = json.loads((HERE / f"{tag}-{name}.json").read_text())
        V = data["variations"]
        sets = {k: [sum(v[k] for v in V[i:i + 10]) for i in range(0, len(V), 10)] for k in data["nominal"]}
        ok = [all(sets[k][j] >= 8 for k in sets) for j in range(len(V) // 10)]
        joint = ok if joint is None else [a and b for a, b in zip(joint, ok)]
        for k, counts in sets.items():
            lines.append(f"| {name}: {k} | {'yes' if data['nominal'][k] else 'no'} | "
                         + " | ".join(str(c) for c in counts) + f" | {sum(counts)} |")
    lines += ["", f"Sets of ten with every criterion of both scenarios in at least 8: {sum(joint)} of {len(joint)} "
              f"({', '.join(f'{10 * j}-{10 * j + 9}' for j, good in enumerate(joint) if good)})."]
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--radius", type=float)
    parser.add_argument("--tag", default="builtin")
    parser.add_argument("--scenario", choices=("highway", "city"), nargs="+", default=["highway", "city"])
    parser.add_argument("--summary", action="store_true")
    args = parser.parse_args()
    if args.summary:
        print("\n\n".join(table(t) for t in ("builtin", "builtin-no-margin", "c1-margin")))
    else:
        for name in args.scenario:
            run(name, args.radius, args.tag)
