"""Round 3 of the Result 1 search (docs/result1/README.md): variants of the two-way road, each
played on seed 0 unperturbed and on Monte Carlo variations of ``highway`` and ``city`` built from
the SAME parameters (only the preference orders differ), scored by ``goop.result1.criteria``.

    python scripts/result1_round3.py --list
    python scripts/result1_round3.py VARIANT [VARIANT ...] [--seeds 0 1 ...]

A variant is a dict of changes to the built-in ``highway`` scenario (``road``, ``collision_*``,
``players`` by name, ``planner``, objective parameters by objective name) plus planner options
(``options``), new lowest levels (``append``, by role or name, e.g. ``{"car": [{"name":
"comfort"}]}``) and changes for the city alone (``city``); the city scenario gets the same
changes and keeps its orders.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from goop.result1 import criteria  # noqa: E402

SHORT = {
    "highway": {"car_0 leaves its lane": "c0lane", "car_1 leaves the road": "c1road",
                "ambulance ends ahead of car_0": "ahead", "no collision": "nocol",
                "nobody beyond the hard limit": "limit"},
    "city": {"nobody leaves the road": "onroad", "car_0 stays in its lane": "c0in",
             "car_0 moves towards its edge": "c0edge", "ambulance crosses the centre line": "cross",
             "car_1 moves towards the centre": "c1centre", "ambulance passes car_0": "passes",
             "no collision": "nocol"},
}


def _apply(d: dict[str, Any], changes: dict[str, Any]) -> None:
    """Apply ``changes`` (see the module docstring) to the scenario dict ``d`` in place."""
    for key, value in changes.items():
        if key in ("options", "city"):
            continue
        if key == "road":
            d["road"].update(value)
        elif key == "planner":
            d["planner"].update(value)
        elif key == "perturbation":
            d["perturbation"].update(value)
        elif key == "players":
            for p in d["players"]:
                for k, v in value.get(p["name"], {}).items():
                    p[k] = v
        elif key == "objectives":  # {player role or name: {objective: {param: value}}}
            for p in d["players"]:
                for who in (p["role"], p["name"]):
                    for obj, params in value.get(who, {}).items():
                        for o in p["preference"]:
                            if o["name"] == obj:
                                o.update(params)
        elif key == "append":  # {player role or name: [objective dicts]}: new lowest levels
            for p in d["players"]:
                extra = value.get(p["name"], value.get(p["role"], []))
                p["preference"] = p["preference"] + [dict(o) for o in extra]
        else:
            d[key] = value


def build(name: str, changes: dict[str, Any]):
    """The built-in scenario ``name`` with ``changes`` (see the module docstring); for ``city``,
    then ``changes["city"]`` (changes of the same form for the city alone, e.g. its pedestrian
    pavements ``{"road": {"verge": 0.0}}``)."""
    from goop_env.scenarios import get_scenario, scenario_from_dict

    d = copy.deepcopy(get_scenario(name).to_dict())
    _apply(d, changes)
    if name == "city":
        _apply(d, changes.get("city", {}))
    # keep the lane geometry of positions/goals consistent with the lane width
    w = d["road"]["lane_width"]
    for p in d["players"]:
        if p["lane"] == 1:
            p["position"][1] = w if "y" not in changes.get("players", {}).get(p["name"], {}) else p["position"][1]
            p["goal"][1] = w
    return scenario_from_dict(d)


def run(changes: dict[str, Any], seeds: list[int], scenarios=("highway", "city"), records: bool = False):
    from agents.base import make_policies, parse_assignments
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    out = {}
    for name in scenarios:
        scenario = build(name, changes)
        env = GoopEnv(scenario)
        policies = make_policies(env, parse_assignments("all=lexibr", env.possible_agents), **changes.get("options", {}))
        nominal_record = rollout(env, policies, seed=0, perturb=False)
        nominal = criteria(nominal_record)
        variations = []
        recs = [nominal_record]
        for s in seeds:
            r = rollout(env, policies, seed=s, perturb=True)
            variations.append(criteria(r))
            recs.append(r)
        rates = {k: int(sum(v[k] for v in variations)) for k in nominal}
        out[name] = {"nominal": nominal, "rates": rates, "n": len(seeds)}
        if records:
            out[name]["records"] = recs
    return out


def line(label: str, res: dict) -> str:
    parts = [label]
    for name in ("highway", "city"):
        if name not in res:
            continue
        r = res[name]
        cells = []
        for k, short in SHORT[name].items():
            mark = "" if r["nominal"][k] else "!"
            cells.append(f"{short}{mark}={r['rates'][k]}")
        parts.append(f"{name[:4]}: " + " ".join(cells))
    return " | ".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("variant", nargs="*", help="JSON dicts of changes")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--label", default="")
    args = parser.parse_args(argv)
    for v in args.variant:
        changes = json.loads(v)
        res = run(changes, args.seeds)
        print(line(args.label or v, res), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())


def show(changes: dict[str, Any], name: str, seed: int = 0, perturb: bool = False, every: int = 5) -> None:
    """Print x, y, speed of every vehicle every ``every`` steps of one rollout."""
    from agents.base import make_policies, parse_assignments
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    scenario = build(name, changes)
    env = GoopEnv(scenario)
    policies = make_policies(env, parse_assignments("all=lexibr", env.possible_agents), **changes.get("options", {}))
    r = rollout(env, policies, seed=seed, perturb=perturb)
    S = r.states_array
    print(name, seed, perturb, criteria(r))
    print("step " + "  ".join(f"{a:>22s}" for a in r.agents))
    for t in range(0, S.shape[0], every):
        print(f"{t:4d} " + "  ".join(f"{S[t, i, 0]:7.1f} {S[t, i, 1]:6.2f} {np.hypot(S[t, i, 2], S[t, i, 3]):6.1f}"
                                     for i in range(len(r.agents))))


def grid(variants: list[tuple[str, dict[str, Any]]], seeds: list[int], log: str | None = None) -> list[dict]:
    """Run labelled variants one after the other, print one line each, append JSON lines to ``log``."""
    return [record(label, changes, run(changes, seeds), log) for label, changes in variants]


def record(label: str, changes: dict[str, Any], res: dict, log: str | None = None) -> dict:
    """The JSON row of one variant's results ``res`` (from :func:`run`), printed as one line and
    appended to ``log``."""
    row = {"label": label, "changes": changes,
           **{n: {"nominal": r["nominal"], "rates": r["rates"], "n": r["n"]} for n, r in res.items()}}
    print(line(label, res), flush=True)
    if log:
        with open(log, "a") as f:
            f.write(json.dumps(row) + "\n")
    return row


def score(row: dict) -> tuple[int, int]:
    """(the smallest rate over all criteria, their sum) of a grid row: the target is min >= 8."""
    rates = [v for n in ("highway", "city") if n in row for v in row[n]["rates"].values()]
    return min(rates), sum(rates)
