"""``goop evaluate``: teams of policies on the same seeded episodes (see :mod:`goop.evaluation`)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import Any

import goop.evaluation as evaluation
from goop.commands.common import (POLICY_PLANNER_FLAGS, add_backend_flags, add_planner_flags, planner_argv,
                                  positive_int)

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "evaluate",
        help="compare teams of policies on the same seeded episodes (Markdown and CSV table)",
        description=evaluation.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", default="highway", help="built-in scenario name or TOML file (default: highway)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--policies", help='teams: "NAME=AGENT=POLICY,...;NAME=all=POLICY"')
    which.add_argument("--teams", choices=evaluation.TEAM_PRESETS,
                       help="a preset of teams: standard = planner, planner+scripted, learned, learned+planner, "
                       "scripted (and planner+learned with --cars-model)")
    p.add_argument("--ambulance-model", metavar="PATH", default=None,
                   help=f"--teams standard: the learned ambulance (default: {evaluation.AMBULANCE_MODEL})")
    p.add_argument("--cars-model", metavar="PATH", default=None,
                   help="--teams standard: learned cars (one shared model: an SB3 .zip, sb3:PATH, or a distilled "
                   ".pt, distilled:PATH), adds the team planner+learned")
    p.add_argument("--episodes", type=positive_int, default=None,
                   help=f"episodes per team (default: {evaluation.HELD_OUT_EPISODES} with --perturb, else 20)")
    p.add_argument("--seed", type=int, default=evaluation.HELD_OUT_SEED,
                   help="seed of episode 0; episode i uses seed + i (default: goop.evaluation.HELD_OUT_SEED = "
                   f"{evaluation.HELD_OUT_SEED}, the held-out variations training never sees)")
    p.add_argument("--perturb", action="store_true", help="Monte Carlo variations of the initial states")
    p.add_argument("--output-folder", default="out/eval", help="where episodes.csv, summary.{md,csv,png} go")
    p.add_argument("--overwrite", action="store_true", help="start afresh instead of resuming episodes.csv")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_backend_flags(p, "episodes")
    planner = p.add_argument_group("planner options (default: the scenario's / planner's)")
    add_planner_flags(planner, POLICY_PLANNER_FLAGS)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    from goop.cli import UsageError
    from goop.figures import evaluation_figure, save_figure
    from goop.scenarios import resolve_scenario
    from goop_env.files import atomic_write_text

    scenario = resolve_scenario(args.scenario)
    if args.teams is None and (args.ambulance_model or args.cars_model):
        raise UsageError("--ambulance-model and --cars-model go with --teams standard; with --policies name "
                         "the models in the teams (sb3:PATH)")
    if args.teams is not None:
        teams = evaluation.standard_teams(scenario, args.ambulance_model or evaluation.AMBULANCE_MODEL, args.cars_model)
    else:
        teams = evaluation.parse_teams(args.policies, scenario.agents)
    if args.episodes is None:
        args.episodes = evaluation.HELD_OUT_EPISODES if args.perturb else 20
    options = {name: getattr(args, name) for name in POLICY_PLANNER_FLAGS}
    if any(spec.startswith("sb3") for t in teams for spec in t.assignments.values()):
        import torch

        torch.set_num_threads(1)  # small policy networks: one thread acts faster than several
    folder = Path(args.output_folder)
    rows = evaluation.evaluate(scenario, teams, episodes=args.episodes, seed=args.seed, perturb=args.perturb,
                               folder=folder, overwrite=args.overwrite, progress=not args.quiet,
                               policy_options=options, scenario_label=args.scenario, workers=args.workers,
                               backend=args.backend, ray_address=args.ray_address)
    markdown, table = evaluation.summarize(rows, teams, scenario, command="goop evaluate " + shlex.join(_argv(args)))
    atomic_write_text(folder / "summary.md", markdown)
    atomic_write_text(folder / "summary.csv", evaluation.summary_csv(table))
    save_figure(evaluation_figure(table, scenario), folder / "summary.png")
    print(markdown)
    return 0


def _argv(args: argparse.Namespace) -> list[str]:
    """The evaluate flags that reproduce ``args``."""
    out = ["--scenario", args.scenario]
    out += ["--policies", args.policies] if args.teams is None else ["--teams", args.teams]
    for flag, value in (("--ambulance-model", args.ambulance_model), ("--cars-model", args.cars_model)):
        out += [flag, value] if value else []
    out += ["--episodes", str(args.episodes), "--seed", str(args.seed), "--output-folder", args.output_folder]
    if args.perturb:
        out.append("--perturb")
    return out + planner_argv(args, POLICY_PLANNER_FLAGS)
