"""Decision time of the ambulance alone: the distilled planner against the planner it imitates.

Every ``act`` call of the ambulance's policy is timed (``time.perf_counter`` around the call) over
``--episodes`` seeded Monte Carlo variations of ``highway`` from ``goop.evaluation.HELD_OUT_SEED``,
with ``car_0=scripted:yield,car_1=scripted:lane``; printed per policy: mean, median, 99th
percentile and max per step [ms], and the mean over the planner's decision stages (the steps that
re-plan: the total over the episode / the number of decision stages). Policies: the planner as shipped (``lexibr``, T_l = 5), the teacher as distilled
(``lexibr`` with T_l = 1: a decision stage at every step) and ``distilled:MODEL``.

    python scripts/bench_distilled.py --quick
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.base import make_policies  # noqa: E402
from goop.evaluation import HELD_OUT_SEED  # noqa: E402
from goop_env.env import GoopEnv  # noqa: E402
from goop_env.rollout import rollout  # noqa: E402

CARS = {"car_0": "scripted:yield", "car_1": "scripted:lane"}


class Timed:
    """A policy whose ``act`` calls are timed [s]."""

    def __init__(self, policy):
        self.policy, self.times = policy, []

    def reset(self, seed=None):
        self.policy.reset(seed)

    def stats(self):
        stats = getattr(self.policy, "stats", None)
        return stats() if stats is not None else {}

    def act(self, observation):
        t0 = time.perf_counter()
        action = self.policy.act(observation)
        self.times.append(time.perf_counter() - t0)
        return action


def measure(spec: str, episodes: int, **options) -> tuple[np.ndarray, int]:
    env = GoopEnv("highway", perturb=True)
    policies = make_policies(env, {"ambulance": spec, **CARS}, **options)
    timed = Timed(policies["ambulance"])
    policies["ambulance"] = timed
    stages = 0
    for i in range(episodes):
        record = rollout(env, policies, seed=HELD_OUT_SEED + i)
        stages += len((record.policy_stats.get("ambulance") or {}).get("stages", []))
    return np.asarray(timed.times) * 1e3, stages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="models/ambulance_distilled.pt")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--quick", action="store_true", help="3 episodes")
    args = parser.parse_args()
    episodes = 3 if args.quick else args.episodes
    rows = [("planner (lexibr, T_l = 5)", "lexibr", {}), ("teacher (lexibr, T_l = 1)", "lexibr", {"T_l": 1}),
            ("distilled", f"distilled:{args.model}", {})]
    print(f"ambulance decision time per step [ms], {episodes} held-out variations of highway from seed {HELD_OUT_SEED}")
    print(f"{'policy':<28} {'steps':>6} {'mean':>8} {'median':>8} {'p99':>8} {'max':>8} {'per stage':>10}")
    for name, spec, options in rows:
        times, stages = measure(spec, episodes, **options)
        per_stage = f"{times.sum() / stages:10.3f}" if stages else f"{'-':>10}"
        print(f"{name:<28} {len(times):6d} {times.mean():8.3f} {np.median(times):8.3f} "
              f"{np.percentile(times, 99):8.3f} {times.max():8.3f} {per_stage}")


if __name__ == "__main__":
    main()
