"""The all-planner team's goal rate on held-out variations, for a fatrop barrier start.

Every vehicle of ``--scenario`` planned by ``lexibr`` on ``--episodes`` Monte Carlo variations from
``goop.evaluation.HELD_OUT_SEED``; prints the ambulance's goal rate and the collision rate. The
planner's own starts (``agents.nlp``: fatrop's own at each player's first level, a small barrier at
the later ones) unless ``--mu-init`` / ``--bound-push`` are given, which then set that start for
every level and instance (fatrop's own defaults: 0.1 and 0.01):

    python scripts/planner_goal_rate.py                                  # the current default start
    python scripts/planner_goal_rate.py --mu-init 0.1 --bound-push 0.01  # fatrop's default start
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from goop.evaluation import HELD_OUT_SEED, Team, evaluate, summarize  # noqa: E402
from goop.scenarios import resolve_scenario  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--mu-init", type=float)
    parser.add_argument("--bound-push", type=float)
    args = parser.parse_args()
    start = {k: v for k, v in (("mu_init", args.mu_init), ("bound_push", args.bound_push)) if v is not None}
    scenario = resolve_scenario(args.scenario)
    teams = [Team("planner", {a: "lexibr" for a in scenario.agents})]
    with tempfile.TemporaryDirectory(prefix="goop-goal-rate-") as folder:  # the rows are not kept
        rows = evaluate(scenario, teams, episodes=args.episodes, seed=HELD_OUT_SEED, perturb=True, folder=Path(folder),
                        progress=False, policy_options={"solver_options": {"fatrop": start}} if start else None)
    (entry,) = summarize(rows, teams, scenario)[1]
    print(f"{args.scenario}, barrier start {start or 'default'}: ambulance goal rate {entry['ambulance_goal_rate']:.2f}, "
          f"collision rate {entry['collision_rate']:.2f} ({args.episodes} held-out variations)")


if __name__ == "__main__":
    main()
