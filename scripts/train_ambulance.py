"""Train the shipped ambulance model and evaluate it against scripted drivers and the planner.

    nice python scripts/train_ambulance.py                # the models/ambulance_ppo.zip run (minutes)
    python scripts/train_ambulance.py --quick             # a tiny run into a temporary folder (seconds)
    python scripts/train_ambulance.py --evaluate-only     # only the comparison of models/README.md

It calls ``goop train`` (the recipe of ``models/README.md``: kinematics observations, 64 batched
games (the shipped run's; the default is now 128), training-only progress shaping 0.05 and goal bonus 20, 6M steps) and then ``goop evaluate``
on the 50 held-out variations (seeds ``HELD_OUT_SEED``..) with the exact arguments recorded there.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from goop.cli import main as goop
from goop.evaluation import HELD_OUT_SEED

ROOT = Path(__file__).resolve().parent.parent
OTHERS = "car_0=scripted:yield,car_1=scripted:lane"
TRAIN = ["train", "--scenario", "highway", "--agent", "ambulance", "--algo", "ppo", "--others", OTHERS,
         "--timesteps", "6000000", "--n-envs", "64", "--eval-freq", "500000", "--progress-shaping", "0.05",
         "--goal-bonus", "20"]


def teams(model: Path, planner: bool = True) -> str:
    """The compared teams (in the order of models/README.md): scripted; with the planner,
    all-planner and ambulance planner with scripted cars; ambulance learned with scripted cars;
    with the planner, ambulance learned with planner cars."""
    out = [f"scripted=ambulance=scripted:lane,{OTHERS}"]
    if planner:
        out += ["planner=all=lexibr", f"planner+scripted=ambulance=lexibr,{OTHERS}"]
    out.append(f"learned+scripted=ambulance=sb3:{model},{OTHERS}")
    if planner:
        out.append(f"learned+planner=ambulance=sb3:{model},car_0=lexibr,car_1=lexibr")
    return ";".join(out)


def run(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="2048 steps, 2 episodes, no planner, temporary folder")
    parser.add_argument("--evaluate-only", action="store_true", help="skip training, evaluate models/ambulance_ppo.zip")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--output-folder", default=str(ROOT / "out" / "eval-final"))
    args = parser.parse_args(argv)
    if args.quick:
        folder = Path(tempfile.mkdtemp(prefix="goop-train-quick-"))
        train = [a if a != "6000000" else "2048" for a in TRAIN] + ["--output-folder", str(folder), "--quiet",
                                                                    "--eval-episodes", "2", "--final-episodes", "2"]
        train[train.index("--eval-freq") + 1] = "1024"
        train[train.index("--n-envs") + 1] = "4"
        code = goop(train)
        if code:
            return code
        return goop(["evaluate", "--scenario", "highway", "--policies", teams(folder / "ambulance_ppo.zip", planner=False),
                     "--episodes", "2", "--seed", str(HELD_OUT_SEED), "--perturb", "--output-folder",
                     str(folder / "eval"), "--quiet"])
    model = ROOT / "models" / "ambulance_ppo.zip"
    if not args.evaluate_only:
        code = goop(TRAIN + ["--output-folder", str(model.parent), "--overwrite"])  # replaces the shipped model
        if code:
            return code
    return goop(["evaluate", "--scenario", "highway", "--policies", teams(Path(os.path.relpath(model))), "--episodes",
                 str(args.episodes), "--seed", str(HELD_OUT_SEED), "--perturb", "--output-folder", args.output_folder])


if __name__ == "__main__":
    sys.exit(run())
