"""The all-planner team's goal rate on held-out variations, for a fatrop barrier start.

Every vehicle of ``--scenario`` planned by ``lexibr`` on ``--episodes`` Monte Carlo variations from
``goop.evaluation.HELD_OUT_SEED``; prints the ambulance's goal rate and the collision rate. The
defaults of ``agents.nlp.default_solver_options`` unless ``--mu-init`` / ``--bound-push`` are given
(fatrop's own defaults: 0.1 and 0.01, the start before the issue-13 speed work):

    python scripts/planner_goal_rate.py                                  # the current default start
    python scripts/planner_goal_rate.py --mu-init 0.1 --bound-push 0.01  # fatrop's default start
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.base import make_policies  # noqa: E402
from goop.evaluation import HELD_OUT_SEED  # noqa: E402
from goop_env.env import GoopEnv  # noqa: E402
from goop_env.rollout import rollout  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--mu-init", type=float)
    parser.add_argument("--bound-push", type=float)
    args = parser.parse_args()
    start = {k: v for k, v in (("mu_init", args.mu_init), ("bound_push", args.bound_push)) if v is not None}
    env = GoopEnv(args.scenario)
    goals = collisions = 0
    for seed in range(HELD_OUT_SEED, HELD_OUT_SEED + args.episodes):
        policies = make_policies(env, {a: "lexibr" for a in env.possible_agents},
                                 solver_options={"fatrop": start} if start else None)
        record = rollout(env, policies, seed=seed, perturb=True)
        goals += record.goal_step["ambulance"] is not None
        collisions += any(record.collision.values())
    print(f"{args.scenario}, barrier start {start or 'default'}: ambulance goal rate {goals / args.episodes:.2f}, "
          f"collision rate {collisions / args.episodes:.2f} ({args.episodes} held-out variations)")


if __name__ == "__main__":
    main()
