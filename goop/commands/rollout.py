"""``goop rollout``: one episode of a scenario with any mix of policies; writes a video, a figure
and a JSON record, and prints a summary.

Every output is checked before the episode starts (supported suffix, writable folder) and written
atomically, so a bad path costs no solve time and an interrupted run leaves no half-written file.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from goop.cli import UsageError
from goop_env.actions import ACTION_TYPES
from goop_env.observations import OBSERVATION_TYPES
from goop.commands.common import (
    POLICY_PLANNER_FLAGS,
    RECORD_SUFFIXES,
    add_planner_flags,
    add_render_flags,
    add_verbosity_flags,
    check_output_path,
    positive_int,
    show_progress,
    summary_text,
)

__all__ = ["add_parser", "run"]

EXAMPLES = """examples:
  goop rollout --scenario highway --policy all=lexibr --seed 0 \\
      --video out/highway.mp4 --plot out/highway.png --record out/highway.json
  goop rollout --scenario city --policy ambulance=lexibr,car_0=scripted:yield,car_1=scripted:lane \\
      --T 15 --turn-length 5 --L 3 --output-folder out
  goop rollout --scenario overtake --perturb --seed 7 --policy all=scripted:lane -n 30 --video out/overtake.gif
  goop scenarios --show highway > my.toml && goop rollout --scenario-file my.toml --policy all=scripted:yield
  goop rollout --compare highway,city --policy all=lexibr --plot out/result1.png

policies (--policy AGENT=POLICY,... or all=POLICY): lexibr (the lexicographic IBR-over-time planner; agents
given the same planner share one computation), scripted:constant, scripted:lane, scripted:yield, and the
kinds registered in agents/base.py (e.g. sb3:PATH for a trained Stable-Baselines3 model).
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "rollout",
        help="run one episode; write a video (.mp4/.gif), a figure (.png) and a JSON record",
        description="Run one episode of a scenario with a policy per agent, optionally writing a video "
        "(MP4 or GIF, at the scenario's real time rate), a trajectory figure and a JSON record "
        "(replayable with 'goop replay'), and print a summary per agent.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    game = p.add_argument_group("game")
    which = game.add_mutually_exclusive_group()
    which.add_argument("--scenario", default="highway", metavar="NAME",
                       help="built-in scenario (see 'goop scenarios'; default: highway)")
    which.add_argument("--scenario-file", metavar="TOML", help="scenario file (as written by 'goop scenarios --show')")
    which.add_argument("--compare", metavar="NAME,NAME,...",
                       help="play several scenarios (built-in names or .toml files) with the same policies and seed "
                            "and draw their road panels stacked into one figure (--plot), e.g. highway,city (the "
                            "paper's Result 1)")
    game.add_argument("--policy", default="all=lexibr", metavar="ASSIGNMENTS",
                      help="per-agent policies, AGENT=POLICY,... and/or all=POLICY (default: all=lexibr)")
    game.add_argument("--seed", type=int, default=0, help="seed of the episode and the policies (default: 0)")
    game.add_argument("--perturb", action="store_true",
                      help="play a Monte Carlo variation of the initial states, drawn from the seed")
    game.add_argument("--observation", choices=sorted(OBSERVATION_TYPES), default=None, metavar="TYPE",
                      help=f"observation type of every agent: {', '.join(sorted(OBSERVATION_TYPES))} "
                           "(default: the scenario's, full)")
    game.add_argument("--action", choices=sorted(ACTION_TYPES), default=None, metavar="TYPE",
                      help=f"action type of every agent: {', '.join(sorted(ACTION_TYPES))} (default: the scenario's, "
                           "continuous; planners and scripted drivers emit it, the nearest meta-action for discrete)")
    game.add_argument("-n", "--n-steps", type=positive_int, metavar="N",
                      help="stop after at most N steps (default: the scenario's game length T_g)")
    planner = p.add_argument_group("planner options (None = the scenario's / planner's defaults)")
    add_planner_flags(planner)
    out = p.add_argument_group("outputs")
    add_render_flags(out)
    out.add_argument("--record", metavar="PATH", help="episode record, .json (see 'goop replay')")
    out.add_argument("--output-folder", metavar="DIR",
                     help="write every output not given explicitly to DIR/<scenario>-seed<seed>.{mp4,png,json}")
    out.add_argument("--no-render", action="store_true", help="no video (with --output-folder: only figure and record)")
    add_verbosity_flags(out)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    if args.compare:
        return _compare(args)
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout
    from goop_env.scenarios import get_scenario, load_scenario

    scenario = load_scenario(args.scenario_file) if args.scenario_file else get_scenario(args.scenario)
    outputs = _outputs(args, scenario.name)
    n_steps = min(args.n_steps, scenario.T_g) if args.n_steps else None
    env = GoopEnv(scenario, render_mode="rgb_array" if outputs["video"] else None, perturb=args.perturb,
                  max_cycles=n_steps, observation=args.observation, action=args.action)
    policies, names = _policies(env, args)
    progress = show_progress(args)

    from goop.video import VideoWriter

    video_time = [0.0]  # [s] drawing and encoding frames, inside the episode's wall time
    start = time.perf_counter()
    if outputs["video"]:
        with VideoWriter(outputs["video"], fps=1.0 / env.dt) as writer:

            def add_frame(e: Any, t: int) -> None:
                tic = time.perf_counter()
                writer.append(e.render())
                video_time[0] += time.perf_counter() - tic

            record = rollout(env, policies, seed=args.seed, policy_names=names, progress=progress, on_step=add_frame)
        frames = writer.frames
    else:
        record = rollout(env, policies, seed=args.seed, policy_names=names, progress=progress)
    wall = time.perf_counter() - start
    env.close()
    written = []
    if outputs["video"]:
        written.append(f"wrote {outputs['video']} ({frames} frames at {1.0 / env.dt:g} frames/s)")
    if outputs["record"]:
        record.save(outputs["record"])
        written.append(f"wrote {outputs['record']}")
    if outputs["plot"]:
        from goop.figures import save_trajectory_figure

        save_trajectory_figure(record, outputs["plot"])
        written.append(f"wrote {outputs['plot']}")
    print(summary_text(record, wall_time=wall, video_time=video_time[0] if outputs["video"] else None))
    if written and not args.quiet:
        print("\n" + "\n".join(written))
    return 0


def _compare(args: argparse.Namespace) -> int:
    """``--compare A,B,...``: one episode per scenario, one stacked figure (``--plot``)."""
    from goop.figures import FIGURE_SUFFIXES, comparison_figure, save_figure
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout
    from goop.scenarios import resolve_scenario

    names = [n.strip() for n in args.compare.split(",") if n.strip()]
    if not names:
        raise UsageError(f"--compare {args.compare!r} names no scenario; e.g. --compare highway,city")
    if not args.plot:
        raise UsageError("--compare draws one figure: give --plot PATH (.png, .pdf or .svg)")
    for flag in ("video", "record", "output_folder"):
        if getattr(args, flag):
            raise UsageError(f"--compare writes only the figure; drop --{flag.replace('_', '-')}")
    scenarios = [resolve_scenario(n) for n in names]  # an unknown name or a bad file fails here, before any episode
    plot = check_output_path(args.plot, "figure", FIGURE_SUFFIXES)
    records = []
    for scenario in scenarios:
        n_steps = min(args.n_steps, scenario.T_g) if args.n_steps else None
        env = GoopEnv(scenario, perturb=args.perturb, max_cycles=n_steps, observation=args.observation,
                      action=args.action)
        policies, assigned = _policies(env, args)
        start = time.perf_counter()
        record = rollout(env, policies, seed=args.seed, policy_names=assigned, progress=show_progress(args))
        print(summary_text(record, wall_time=time.perf_counter() - start) + "\n")
        records.append(record)
    save_figure(comparison_figure(records), plot)
    if not args.quiet:
        print(f"wrote {plot}")
    return 0


def _outputs(args: argparse.Namespace, scenario_name: str) -> dict[str, Path | None]:
    """The output paths (explicit, or defaults in --output-folder), all checked before running."""
    from goop.figures import FIGURE_SUFFIXES
    from goop.video import VIDEO_SUFFIXES

    if args.no_render and args.video:
        raise UsageError(f"--no-render and --video {args.video!r} contradict each other; drop one")
    stem = f"{scenario_name}-seed{args.seed}" + ("-perturbed" if args.perturb else "")
    folder = Path(args.output_folder) if args.output_folder else None
    if folder is not None and folder.exists() and not folder.is_dir():
        raise UsageError(f"--output-folder {str(folder)!r} is not a folder")
    wanted = {
        "video": args.video or (folder / f"{stem}.mp4" if folder is not None and not args.no_render else None),
        "plot": args.plot or (folder / f"{stem}.png" if folder is not None else None),
        "record": args.record or (folder / f"{stem}.json" if folder is not None else None),
    }
    kinds = {"video": ("video", VIDEO_SUFFIXES), "plot": ("figure", FIGURE_SUFFIXES), "record": ("record", RECORD_SUFFIXES)}
    checked: dict[str, Path | None] = {}
    for key, path in wanted.items():
        checked[key] = None if path is None else check_output_path(path, *kinds[key])
    paths = [p.resolve() for p in checked.values() if p is not None]
    if len(set(paths)) != len(paths):
        raise UsageError(f"two outputs share one path: {[str(p) for p in checked.values() if p is not None]}")
    return checked


def _policies(env: Any, args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, str]]:
    from agents.base import POLICY_KINDS, make_policies, parse_assignments

    assignments = parse_assignments(args.policy, list(env.possible_agents))
    for agent, spec in assignments.items():
        kind = spec.partition(":")[0]
        if kind not in POLICY_KINDS:
            raise UsageError(f"unknown policy {spec!r} for agent {agent!r}; expected one of {sorted(POLICY_KINDS)}"
                             " (with an option as KIND:OPTION, e.g. scripted:yield)")
    policies = make_policies(env, assignments, **{name: getattr(args, name) for name in POLICY_PLANNER_FLAGS})
    return policies, dict(assignments)
