"""``goop benchmark``: the Table I study (definitions of every number in :mod:`goop.benchmark`)."""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import goop.benchmark as study
from agents.options import SLACKS, WARM_STARTS
from goop.commands.common import add_backend_flags, add_planner_flags, positive_int

__all__ = ["add_parser", "run", "config_from_args"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    quick = study.QUICK
    p = subparsers.add_parser(
        "benchmark", help="the paper's efficiency study (Table I): baseline vs IBR over time",
        description=study.__doc__.split("\n\n")[0] + " Writes results.csv (one row per run, resumable), "
        "table1.md and table1.png to --output-folder.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help=f"reduced study: {quick['variations']} variations, L in {list(quick['L_values'])}, "
                        f"T={quick['T']}, T_l={quick['T_l']}, T_g={quick['T_g']} (flags below override)")
    p.add_argument("--variations", type=positive_int, default=None, help="Monte Carlo variations (default 20; quick 2)")
    add_planner_flags(
        p, ("L", "T", "T_l", "T_g"),
        L={"nargs": "+", "dest": "L_values",
           "note": f"one IBR run per value; default {list(study.FULL_L)}, quick {list(quick['L_values'])}"},
        T={"note": f"for every method; default {study.StudyConfig.T}, quick {quick['T']}"},
        T_l={"note": f"default {study.StudyConfig.T_l}, quick {quick['T_l']}"},
        T_g={"note": f"default {study.StudyConfig.T_g}, quick {quick['T_g']}"},
    )
    p.add_argument("--with-1000", action="store_true", help="also run IBR with L = 1000 (slow)")
    p.add_argument("--K", type=int, nargs="+", choices=sorted(study.SCENARIOS_BY_K), default=None, dest="K_values",
                   help="preference levels: 2 = overtake-k2, 3 = overtake (default both)")
    p.add_argument("--no-baseline", action="store_true", help="IBR only")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo variations (default: 0)")
    p.add_argument("--baseline-max-wall-time", type=float, default=None,
                   help="cap [s] on each baseline round's Newton solve (default: the baseline's, 30 s)")
    p.add_argument("--baseline-warm-start", choices=WARM_STARTS, default="shifted",
                   help="baseline rounds and stages start from the last point (shifted, default) or from zero "
                        "multipliers, as the reference restarts (zeros)")
    p.add_argument("--baseline-slacks", choices=SLACKS, default="squared",
                   help="baseline level objectives: squared slacks, as IBR's levels (default), or linear, as the reference's")
    p.add_argument("--baseline-outer-collisions", action="store_true",
                   help="baseline collision rows only in the shared outer level, as the reference's (default: in "
                        "every inner level too)")
    p.add_argument("--ibr-solver", choices=("ipopt", "fatrop"), default="ipopt",
                   help="NLP solver of IBR's levels (default: ipopt, the baseline's solver)")
    p.add_argument("--ibr-skip-tol", type=float, default=0.0,
                   help="IBR's skip_tol: a level its start meets within this is not solved (default 0: every level; "
                        "the closed-loop planner's default is 1e-3)")
    add_backend_flags(p, "runs")
    p.add_argument("--output-folder", default="results/table1", help="where results.csv, table1.md, table1.png go (default: results/table1)")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write table1.md and table1.png from the results.csv already there")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")
    p.set_defaults(run=run)
    return p


def config_from_args(args: argparse.Namespace) -> study.StudyConfig:
    """The study the flags describe (``--quick`` first, explicit flags over it)."""
    base: dict[str, Any] = dict(study.QUICK) if args.quick else {}
    for name in ("variations", "L_values", "T", "T_l", "T_g", "K_values"):
        value = getattr(args, name, None)
        if value is not None:
            base[name] = tuple(value) if isinstance(value, list) else value
    L_values = tuple(base.get("L_values", study.FULL_L))
    if args.with_1000 and 1000 not in L_values:
        L_values += (1000,)
    base["L_values"] = L_values
    return study.StudyConfig(seed=args.seed, baseline=not args.no_baseline,
                             baseline_max_wall_time=args.baseline_max_wall_time,
                             baseline_warm_start=getattr(args, "baseline_warm_start", "shifted"),
                             baseline_slacks=getattr(args, "baseline_slacks", "squared"),
                             baseline_inner_collisions=not getattr(args, "baseline_outer_collisions", False),
                             ibr_solver=getattr(args, "ibr_solver", "ipopt"),
                             ibr_skip_tol=getattr(args, "ibr_skip_tol", 0.0), **base)


def run(args: argparse.Namespace) -> int:
    import signal

    stopped: list[int] = []

    def interrupt(signum: int, frame: Any) -> None:
        stopped.append(signum)
        raise KeyboardInterrupt

    # `kill` or Ctrl-C stops the workers and keeps the CSV, without the run it interrupted
    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        return _run(args, stop=lambda: bool(stopped))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run(args: argparse.Namespace, stop: Any = None) -> int:
    from goop.table1 import write_plot, write_table

    config = config_from_args(args)
    t0 = time.perf_counter()
    folder = Path(args.output_folder)
    if args.report_only:
        rows = study.results_csv(folder).rows()
        if not rows:
            raise ValueError(f"no results to report in {str(folder / 'results.csv')!r}")
        write_table(rows, folder / "table1.md")
        write_plot(rows, folder / "table1.png")
    else:
        study.run_study(config, folder, workers=args.workers, backend=args.backend, ray_address=args.ray_address,
                        progress=not args.quiet, stop=stop)
    if not args.quiet:
        print((folder / "table1.md").read_text())
        print(f"study settings: {asdict(config)}; {time.perf_counter() - t0:.1f} s")
    print(f"wrote {folder / 'results.csv'}, {folder / 'table1.md'}, {folder / 'table1.png'}")
    return 0
