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
``--n-cars K ...`` measures a traffic scenario with K generated cars each (planner stage time
against the number of vehicles N = K + 1). With several seeds or ``--n-cars``, a summary table
(medians over the seeds) follows the rows.

    python scripts/bench_planner.py --quick
    python scripts/bench_planner.py --scenarios highway-traffic --n-cars 2 4 6 8 --T default --L 1 \
        --solvers fatrop ipopt --seeds 0 1 2 --perturb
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
from goop_env.scenarios import get_scenario  # noqa: E402

from agents.lexibr import LexIBRPlanner, PlannerConfig  # noqa: E402


def measure(scenario: str, T: int | None, L: int, solver: str, parallel: bool = False, seed: int = 0,
            perturb: bool = False, warm_duals: bool = False, backup: str | None = None,
            n_cars: int | None = None) -> dict:
    """One closed-loop rollout with every player planned; the statistics of its stages.
    ``n_cars``: the scenario's traffic with that many cars (``Scenario.with_traffic``)."""
    game = get_scenario(scenario) if n_cars is None else get_scenario(scenario).with_traffic(n_cars=n_cars)
    env = GoopEnv(game, perturb=perturb)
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
        "scenario": scenario, "n_cars": n_cars, "N": len(env.possible_agents), "T": planner.T, "T_l": planner.T_l, "L": L, "solver": solver, "parallel": parallel,
        "warm_duals": warm_duals, "backup": backup, "seed": seed, "build_s": round(planner.build_time, 4),
        "stage_median_ms": round(float(np.median(times)), 2), "stage_p90_ms": round(float(np.percentile(times, 90)), 2),
        "stage_cpu_median_ms": round(float(np.median(cpu)), 2),
        "level_ms": [round(float(np.mean(v)), 2) if v else None for v in solve_times],
        "skip_fraction": round(n_skipped / max(n_solves, 1), 3),
        "iterations": round(float(np.mean([s["iterations"] for s in stages])), 2),
        "fallback_stages": sum(1 for s in stages if s["fallbacks"]), "stages": len(stages),
        "collision": bool(any(record.collision.values())), "perturb": perturb, "cpu_count": os.cpu_count(),
    }


def _key(row: dict) -> tuple:
    return (row["scenario"], row.get("n_cars"), row["T"], row["L"], row["solver"], row["parallel"],
            row.get("warm_duals", False), row.get("backup"), row["seed"], row.get("perturb", False))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the speed-target grid (see the module docstring)")
    parser.add_argument("--scenarios", nargs="+", default=["highway", "overtake"])
    parser.add_argument("--T", nargs="+", default=["default", "20"], help="horizons ('default': the scenario's)")
    parser.add_argument("--L", nargs="+", type=int, default=[1, 3])
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fatrop"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--perturb", action="store_true", help="Monte Carlo variations of the initial states")
    parser.add_argument("--n-cars", nargs="+", type=int, default=[None], metavar="K",
                        help="traffic scenarios (e.g. highway-traffic): measure each with K generated cars (N = K + 1)")
    parser.add_argument("--out", default="results/bench_planner.jsonl")
    args = parser.parse_args(argv)
    grid = []
    for scenario in args.scenarios:
        for T in args.T:
            Tv = None if T == "default" else int(T)
            for L in args.L:
                for solver in args.solvers:
                    for seed in args.seeds:
                        for n_cars in args.n_cars:
                            grid.append(dict(scenario=scenario, T=Tv, L=L, solver=solver, seed=seed, n_cars=n_cars))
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
    header = (f"{'scenario':9} {'N':>2} {'seed':>4} {'T':>3} {'L':>2} {'solver':9} {'par':3} {'build s':>8} {'median ms':>10} "
              f"{'p90 ms':>8} {'cpu ms':>7} {'level ms (k=1..K)':24} {'skip':>5} {'iters':>5} {'fb':>3}")
    print(header)
    from tqdm import tqdm

    rows = []
    for job in tqdm(grid, desc="bench_planner", unit="run", file=sys.stderr):
        row = measure(job["scenario"], job["T"], job["L"], job["solver"], job.get("parallel", False), job["seed"],
                      args.perturb, job.get("warm_duals", False), job.get("backup"), job.get("n_cars"))
        if _key(row) not in done:
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
        solver = row["solver"] + ("+wd" if row["warm_duals"] else "") + ("+bk" if row["backup"] else "")
        print(f"{row['scenario']:9} {row['N']:>2} {row['seed']:>4} {row['T']:>3} {row['L']:>2} {solver:9} {'yes' if row['parallel'] else 'no':3} "
              f"{row['build_s']:>8.3f} {row['stage_median_ms']:>10.1f} {row['stage_p90_ms']:>8.1f} "
              f"{row['stage_cpu_median_ms']:>7.1f} "
              f"{str(row['level_ms']):24} {row['skip_fraction']:>5.2f} {row['iterations']:>5.2f} "
              f"{row['fallback_stages']:>3}", flush=True)
        rows.append(row)
    if len(args.seeds) > 1 or args.n_cars != [None]:
        print(summary(rows))
    return 0


def summary(rows: list[dict]) -> str:
    """Per scenario, N, solver and L: the median over the runs (seeds) of their stage medians
    (wall and CPU), p90s and build times, and the fallback stages summed (a markdown table)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["solver"], r["L"], r["N"]), []).append(r)
    lines = ["| scenario | solver | L | N | runs | stage median [ms] | CPU [ms] | p90 [ms] | build [s] | skipped "
             "level solves | fallback stages |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (scenario, solver, L, N), g in sorted(groups.items()):
        med = {k: float(np.median([r[k] for r in g])) for k in ("stage_median_ms", "stage_cpu_median_ms",
                                                                 "stage_p90_ms", "build_s", "skip_fraction")}
        lines.append(f"| {scenario} | {solver} | {L} | {N} | {len(g)} | {med['stage_median_ms']:.1f} | "
                     f"{med['stage_cpu_median_ms']:.1f} | {med['stage_p90_ms']:.1f} | {med['build_s']:.2f} | "
                     f"{med['skip_fraction']:.0%} | {sum(r['fallback_stages'] for r in g)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
