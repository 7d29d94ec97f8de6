"""One decision stage of the planner on ``overtake`` (T = 20, T_l = 1, L = 1, all three players
planned, fatrop), measured end to end (issue 13's planner target).

Prints the median stage time from the planner's own record statistics, the end-to-end time per
stage (rollout wall time minus a scripted rollout's, over the stages) and, unless
``--no-profile``, a cProfile breakdown of a further rollout (top functions by tottime).

    python scripts/bench_stage.py --quick
    python scripts/bench_stage.py --no-profile --jit   # the NLP functions compiled (cached)
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from goop_env.env import GoopEnv  # noqa: E402
from goop_env.rollout import rollout  # noqa: E402

from agents.base import make_policies  # noqa: E402


def run(scenario: str, kind: str, seed: int, **options):
    env = GoopEnv(scenario)
    policies = make_policies(env, {a: kind for a in env.possible_agents}, **options)
    t0 = time.perf_counter()
    record = rollout(env, policies, seed=seed)
    wall = time.perf_counter() - t0
    planner = getattr(next(iter(policies.values())), "planner", None)
    return wall, record, planner, policies


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="overtake")
    ap.add_argument("--T", type=int, default=20)
    ap.add_argument("--T-l", type=int, default=1)
    ap.add_argument("--L", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="rollouts measured (the median is reported)")
    ap.add_argument("--quick", action="store_true", help="one measured rollout and the profile")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--jit", action="store_true", help="compile the NLP functions (solver_options={'jit': True}, "
                    "cached: see agents.nlp.jit_options)")
    ap.add_argument("--top", type=int, default=30)
    args = ap.parse_args()
    repeats = 1 if args.quick else args.repeats
    opts = dict(T=args.T, T_l=args.T_l, L=args.L, **({"solver_options": {"jit": True}} if args.jit else {}))
    scripted = min(run(args.scenario, "scripted", args.seed)[0] for _ in range(3))
    medians, cpu, e2e = [], [], []
    for _ in range(repeats):
        wall, record, planner, policies = run(args.scenario, "lexibr", args.seed, **opts)
        stages = planner.stats()["stages"]
        medians.append(float(np.median([s["time"] for s in stages])) * 1e3)
        cpu.append(float(np.median([s["cpu_time"] for s in stages])) * 1e3)
        e2e.append((wall - scripted) / len(stages) * 1e3)
    print(f"{args.scenario} T={args.T} T_l={args.T_l} L={args.L}: {len(stages)} stages; "
          f"stage median {np.median(medians):.2f} ms (record; CPU {np.median(cpu):.2f} ms); "
          f"end to end {np.median(e2e):.2f} ms/stage (scripted rollout {scripted * 1e3:.1f} ms)")
    if args.no_profile:
        return
    env = GoopEnv(args.scenario)
    policies = make_policies(env, {a: "lexibr" for a in env.possible_agents}, **opts)
    prof = cProfile.Profile()
    prof.enable()
    rollout(env, policies, seed=args.seed)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(args.top)
    print(out.getvalue())


if __name__ == "__main__":
    main()
