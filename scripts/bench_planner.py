"""Speed of the lexicographic IBR-over-time planner (agents.lexibr), closed loop.

For each scenario, horizon T, iteration limit L and solver, one planner controls all three
players through a full rollout of the environment (seeded, unperturbed unless ``--perturb``)
and this script reports, from the planner's own measurements:

- ``build``: the build ("compile") time of all players' and levels' NLPs [s];
- ``stage median`` / ``stage p90``: wall time per decision stage (all IBR iterations, every
  player and level; measured around the IBR call) [ms]; ``cpu ms``: the median CPU time of the
  process per stage (all threads), which other jobs on a shared machine inflate much less;
- ``level [ms]``: the mean solver time per level *solve* (skipped levels excluded), per level
  index k = 1..K over all players; ``skip``: the fraction of level solves skipped;
- ``iters``: mean IBR iterations per stage; ``fallbacks``: stages with a fallback.

Each row is appended to ``--out`` (JSON lines) as soon as it is measured; rows already in the
file are skipped, so an interrupted run resumes. ``--quick``: the grid of the speed targets
(``highway`` and ``overtake``, the scenario's T and T = 20, L = 1 and 3, ipopt and fatrop, plus
the Jacobi variant at L = 1 on fatrop, ipopt with dual warm starts ``+wd`` and fatrop with
ipopt as backup solver ``+bk``). Timings are noisy on a shared machine: compare rows of
one run.

    python scripts/bench_planner.py --quick
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from goop_env.env import GoopEnv  # noqa: E402
from goop_env.rollout import rollout  # noqa: E402

from agents.lexibr import LexIBRPlanner, PlannerConfig  # noqa: E402


def measure(scenario: str, T: int | None, L: int, solver: str, parallel: bool = False, seed: int = 0,
            perturb: bool = False, warm_duals: bool = False, backup: str | None = None) -> dict:
    """One closed-loop rollout with every player planned; the statistics of its stages."""
    env = GoopEnv(scenario, perturb=perturb)
    config = PlannerConfig(T=T, L=L, solver=solver, parallel=parallel, epsilon=1e-3, warm_duals=warm_duals,
                           backup_solver=backup)
    planner = LexIBRPlanner(env.base_scenario, env.possible_agents, config, env=env)
    record = rollout(env, planner.policies(), seed=seed)
    planner.close()
    stages = planner.stats()["stages"]
    times = np.array([s["time"] for s in stages]) * 1e3
    cpu = np.array([s["cpu_time"] for s in stages]) * 1e3
    K = max(len(v) for s in stages for v in s["level_times"].values())
    solve_times: list[list[float]] = [[] for _ in range(K)]
    n_solves = n_skipped = 0
    for s in stages:
        for agent, lt in s["level_times"].items():
            skipped = s.get("skipped", {}).get(agent, [0] * len(lt))
            for k, (t, sk) in enumerate(zip(lt, skipped)):
                solved = s["iterations"] - sk
                n_solves += s["iterations"]
                n_skipped += sk
                if solved > 0:
                    solve_times[k].append(t / solved * 1e3)
    return {
        "scenario": scenario, "T": planner.T, "T_l": planner.T_l, "L": L, "solver": solver, "parallel": parallel,
        "warm_duals": warm_duals, "backup": backup, "seed": seed, "build_s": round(planner.build_time, 4),
        "stage_median_ms": round(float(np.median(times)), 2), "stage_p90_ms": round(float(np.percentile(times, 90)), 2),
        "stage_cpu_median_ms": round(float(np.median(cpu)), 2),
        "level_ms": [round(float(np.mean(v)), 2) if v else None for v in solve_times],
        "skip_fraction": round(n_skipped / max(n_solves, 1), 3),
        "iterations": round(float(np.mean([s["iterations"] for s in stages])), 2),
        "fallback_stages": sum(1 for s in stages if s["fallbacks"]), "stages": len(stages),
        "collision": bool(any(record.collision.values())), "cpu_count": os.cpu_count(),
    }


def _key(row: dict) -> tuple:
    return (row["scenario"], row["T"], row["L"], row["solver"], row["parallel"], row.get("warm_duals", False),
            row.get("backup"), row["seed"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the speed-target grid (see the module docstring)")
    parser.add_argument("--scenarios", nargs="+", default=["highway", "overtake"])
    parser.add_argument("--T", nargs="+", default=["default", "20"], help="horizons ('default': the scenario's)")
    parser.add_argument("--L", nargs="+", type=int, default=[1, 3])
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fatrop"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--perturb", action="store_true", help="Monte Carlo variations of the initial states")
    parser.add_argument("--out", default="results/bench_planner.jsonl")
    args = parser.parse_args(argv)
    grid = []
    for scenario in args.scenarios:
        for T in args.T:
            Tv = None if T == "default" else int(T)
            for L in args.L:
                for solver in args.solvers:
                    for seed in args.seeds:
                        grid.append(dict(scenario=scenario, T=Tv, L=L, solver=solver, seed=seed))
            if args.quick:
                grid.append(dict(scenario=scenario, T=Tv, L=1, solver="fatrop", seed=0, parallel=True))
                grid.append(dict(scenario=scenario, T=Tv, L=1, solver="ipopt", seed=0, warm_duals=True))
                grid.append(dict(scenario=scenario, T=Tv, L=1, solver="fatrop", seed=0, backup="ipopt"))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.exists():
        for line in out.read_text().splitlines():
            try:
                done.add(_key(json.loads(line)))
            except (json.JSONDecodeError, KeyError):
                continue
    header = (f"{'scenario':9} {'T':>3} {'L':>2} {'solver':9} {'par':3} {'build s':>8} {'median ms':>10} "
              f"{'p90 ms':>8} {'cpu ms':>7} {'level ms (k=1..K)':24} {'skip':>5} {'iters':>5} {'fb':>3}")
    print(header)
    from tqdm import tqdm

    for job in tqdm(grid, desc="bench_planner", unit="run", file=sys.stderr):
        row = measure(job["scenario"], job["T"], job["L"], job["solver"], job.get("parallel", False), job["seed"],
                      args.perturb, job.get("warm_duals", False), job.get("backup"))
        if _key(row) not in done:
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
        solver = row["solver"] + ("+wd" if row["warm_duals"] else "") + ("+bk" if row["backup"] else "")
        print(f"{row['scenario']:9} {row['T']:>3} {row['L']:>2} {solver:9} {'yes' if row['parallel'] else 'no':3} "
              f"{row['build_s']:>8.3f} {row['stage_median_ms']:>10.1f} {row['stage_p90_ms']:>8.1f} "
              f"{row['stage_cpu_median_ms']:>7.1f} "
              f"{str(row['level_ms']):24} {row['skip_fraction']:>5.2f} {row['iterations']:>5.2f} "
              f"{row['fallback_stages']:>3}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
