"""Random search of Round 3 (docs/result1/README.md): draw two-way-road variants (geometry, speeds,
objective parameters, planner options; the same for highway and city, only the orders differ),
screen each on seed 0 and a few perturbed seeds, log JSON lines.

    python scripts/result1_search.py --n 100 --seeds 0 1 2 3 --log docs/result1/round3/search.jsonl --rng 1
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from result1_round3 import grid  # noqa: E402

ORDERS = {"c0c1a": ["car_0", "car_1", "ambulance"], "c1c0a": ["car_1", "car_0", "ambulance"],
          "ac0c1": ["ambulance", "car_0", "car_1"], "c0ac1": ["car_0", "ambulance", "car_1"],
          "c1ac0": ["car_1", "ambulance", "car_0"]}


def draw(rng: np.random.Generator, space: dict) -> tuple[str, dict]:
    pick = {k: v[rng.integers(len(v))] for k, v in space.items()}
    w = pick["w"]
    radius, width = pick["shape"]
    options = {"first_prediction": pick["first"], "padding": pick["padding"]}
    if pick["order"] == "jacobi":
        options["parallel"] = True
    else:
        options["order"] = ORDERS[pick["order"]]
    changes = {
        "road": {"lane_width": w, "verge": pick["verge"]},
        "collision_radius": radius, "collision_width": width,
        "planner": {"T": pick["T"], "T_l": pick["T_l"]},
        "players": {"ambulance": {"max_speed": pick["amb_top"]},
                    "car_0": {"max_speed": pick["car_top"], "position": [pick["x0"], 0.0]},
                    "car_1": {"max_speed": pick["car_top"], "position": [pick["x1"], w]}},
        "objectives": {"car": {"stay_in_lane": {"margin": pick["lane_margin"]},
                               "not_brake": {"tolerance": pick["nb_tol"]},
                               "reach_goal": {"tolerance": pick["goal_tol"]}},
                       "ambulance": {"stay_on_road": {"margin": pick["road_margin"]}}},
        "options": options,
    }
    label = " ".join(f"{k}={v}" for k, v in pick.items())
    return label, changes


SPACE = {
    "w": [2.75, 3.0, 3.25, 3.5],
    "verge": [0.5, 1.0, 1.5, 2.0, 2.5],
    "shape": [(4.5, 2.0), (5.0, 2.2), (4.0, 2.0), (5.5, 2.3)],
    "T": [15, 20, 25],
    "T_l": [5, 5, 3],
    "amb_top": [14.0, 16.0, 20.0],
    "car_top": [8.25, 8.75, 10.0],
    "x0": [12.0, 18.0, 25.0],
    "x1": [50.0, 60.0, 70.0, 80.0, 90.0],
    "lane_margin": [0.5, 0.7, 0.9],
    "road_margin": [0.6, 1.0],
    "nb_tol": [0.0, 0.5, 1.0],
    "goal_tol": [250.0, 1.0],
    "first": ["null", "solo", "solo"],
    "padding": ["null", "repeat"],
    "order": ["c0c1a", "c0c1a", "c1c0a", "ac0c1", "c0ac1", "c1ac0", "jacobi"],
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=50)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--rng", type=int, default=0)
    parser.add_argument("--log", default=None)
    parser.add_argument("--fix", default="{}", help="JSON: space entries fixed to one value")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.rng)
    space = dict(SPACE)
    for k, v in json.loads(args.fix).items():
        space[k] = [tuple(v) if k == "shape" else v]
    variants = [draw(rng, space) for _ in range(args.n)]
    grid(variants, args.seeds, args.log)
    return 0


if __name__ == "__main__":
    sys.exit(main())
