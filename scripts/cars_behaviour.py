"""What the cars do against the planner ambulance on the held-out variations of ``highway``
(models/README.md, "Cars (PPO, parameter sharing)").

    python scripts/cars_behaviour.py sb3:models/cars_ppo.zip                 # both cars, 50 episodes, seeds 10000..
    python scripts/cars_behaviour.py "car_0=scripted:yield,car_1=scripted:lane" --episodes 10

Plays ``--episodes`` episodes (seeds ``--seed`` + i, Monte Carlo variations) with
``ambulance=lexibr`` (or ``--ambulance``) and the cars on the given policy (one for both, or
assignments), and prints per car, averaged over the episodes (from the rollout records' states):
its lowest speed along its lane and its start speed [m/s], its largest lateral offset from its
start [m], its closest distance to the ambulance [m] (centre to centre) and its return
(environment reward).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from agents.base import as_assignments, make_policies, parse_assignments
    from goop.evaluation import HELD_OUT_SEED
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("cars", help="the cars' policy (one for both, e.g. sb3:models/cars_ppo.zip) or assignments")
    parser.add_argument("--ambulance", default="lexibr")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    args = parser.parse_args(argv)
    env = GoopEnv("highway", perturb=True)
    cars = [a for a in env.possible_agents if a != "ambulance"]
    policies = make_policies(env, {"ambulance": args.ambulance, **parse_assignments(as_assignments(args.cars), cars)})
    rows: dict[str, list[list[float]]] = {a: [] for a in cars}
    for seed in range(args.seed, args.seed + args.episodes):
        record = rollout(env, policies, seed=seed)
        states = np.array(record.states)  # (T + 1, N, n): px, py, then the model's own states
        for agent in cars:
            j = env.agent_index[agent]
            speed = env.model.velocity(states[:, j].T)[0] * env.directions[j]  # along its lane's direction
            gap = np.hypot(*(states[:, 0, :2] - states[:, j, :2]).T).min()
            rows[agent].append([speed.min(), speed[0], np.abs(states[:, j, 1] - states[0, j, 1]).max(), gap,
                                sum(record.rewards[agent])])
    print(f"cars {args.cars}, ambulance {args.ambulance}, {args.episodes} episodes from seed {args.seed}:")
    for agent, values in rows.items():
        low, start, lateral, gap, ret = np.mean(values, axis=0)
        print(f"  {agent}: lowest speed {low:.2f} m/s (start {start:.2f}), largest lateral offset {lateral:.2f} m, "
              f"closest to the ambulance {gap:.2f} m (min {np.min(np.array(values)[:, 3]):.2f}), return {ret:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
