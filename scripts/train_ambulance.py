"""Train the shipped ambulance model and evaluate it against scripted drivers and the planner.

    nice python scripts/train_ambulance.py                # the models/ambulance_ppo.zip run (minutes)
    python scripts/train_ambulance.py --quick             # a tiny run into a temporary folder (seconds)
    python scripts/train_ambulance.py --evaluate-only     # only the comparison of models/README.md

It calls ``goop train`` (environment reward only, no progress shaping) and then ``goop evaluate``
with the exact arguments recorded in ``models/README.md``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from goop.cli import main as goop

ROOT = Path(__file__).resolve().parent.parent
OTHERS = "car_0=scripted:yield,car_1=scripted:lane"
TRAIN = ["train", "--scenario", "highway", "--agent", "ambulance", "--algo", "ppo", "--others", OTHERS,
         "--timesteps", "300000", "--seed", "0", "--perturb", "--eval-freq", "50000", "--eval-episodes", "10"]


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
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--output-folder", default=str(ROOT / "out" / "eval-ambulance2"))
    args = parser.parse_args(argv)
    if args.quick:
        folder = Path(tempfile.mkdtemp(prefix="goop-train-quick-"))
        train = [a if a != "300000" else "2048" for a in TRAIN] + ["--output-folder", str(folder), "--quiet"]
        train[train.index("--eval-freq") + 1] = "1024"
        train[train.index("--eval-episodes") + 1] = "2"
        code = goop(train)
        if code:
            return code
        return goop(["evaluate", "--scenario", "highway", "--policies", teams(folder / "ambulance_ppo.zip", planner=False),
                     "--episodes", "2", "--perturb", "--output-folder", str(folder / "eval"), "--quiet"])
    model = ROOT / "models" / "ambulance_ppo.zip"
    if not args.evaluate_only:
        code = goop(TRAIN + ["--output-folder", str(model.parent), "--overwrite"])  # replaces the shipped model
        if code:
            return code
    return goop(["evaluate", "--scenario", "highway", "--policies", teams(Path(os.path.relpath(model))), "--episodes",
                 str(args.episodes), "--perturb", "--output-folder", args.output_folder])


if __name__ == "__main__":
    sys.exit(run())
