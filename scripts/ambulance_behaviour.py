"""What an ambulance policy does on the held-out variations of ``highway`` (models/README.md).

    python scripts/ambulance_behaviour.py sb3:models/ambulance_ppo.zip     # 50 episodes, seeds 10000..
    python scripts/ambulance_behaviour.py lexibr --episodes 10

Plays ``--episodes`` episodes (seeds ``--seed`` + i, Monte Carlo variations) with the ambulance on
the given policy and ``car_0=scripted:yield,car_1=scripted:lane`` (or ``--others``), and prints,
averaged over the episodes (from the rollout records' states): the ambulance's largest lateral
position [m], its closest distance to each car [m] (centre to centre), its top speed [m/s], where it
ends (x [m]) and its return (environment reward).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from agents.base import make_policies, parse_assignments
    from goop.evaluation import HELD_OUT_SEED
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", help="the ambulance's policy, e.g. sb3:models/ambulance_ppo.zip")
    parser.add_argument("--others", default="car_0=scripted:yield,car_1=scripted:lane")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    args = parser.parse_args(argv)
    env = GoopEnv("highway", perturb=True)
    team = {"ambulance": args.policy, **parse_assignments(args.others, [a for a in env.possible_agents if a != "ambulance"])}
    policies = make_policies(env, team)
    lateral, closest, top, returns, goals, reached = [], {a: [] for a in env.possible_agents[1:]}, [], [], 0, []
    for seed in range(args.seed, args.seed + args.episodes):
        record = rollout(env, policies, seed=seed)
        states = np.array(record.states)  # (T + 1, N, n): px, py, then the model's own states
        lateral.append(states[:, 0, 1].max())
        reached.append(states[-1, 0, 0])
        top.append(float(np.max(env.model.speed(states[:, 0].T))))
        for j, agent in enumerate(env.possible_agents[1:], start=1):
            closest[agent].append(np.hypot(*(states[:, 0, :2] - states[:, j, :2]).T).min())
        returns.append(sum(record.rewards["ambulance"]))
        goals += bool(record.goal_reached["ambulance"])
    print(f"{args.policy}, {args.episodes} episodes from seed {args.seed}: goal {goals}/{args.episodes}; largest lateral "
          f"position {np.mean(lateral):.2f} m ({min(lateral):.2f}..{max(lateral):.2f}); "
          + "; ".join(f"closest to {a} {np.mean(d):.2f} m (min {min(d):.2f})" for a, d in closest.items())
          + f"; top speed {np.mean(top):.1f} m/s; final x {np.mean(reached):.1f} m; return {np.mean(returns):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
