"""Helpers shared by the ``goop`` subcommands: argument types, the planner flags (declared once,
used by ``rollout``, ``evaluate`` and ``benchmark``), output-path checks, text tables and the
episode summary."""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from agents.receding import FIRST_PREDICTIONS, PADDINGS, SOLVERS
from goop.cli import UsageError
from goop_env.files import check_suffix

__all__ = [
    "positive_int",
    "nonnegative_float",
    "PLANNER_FLAGS",
    "POLICY_PLANNER_FLAGS",
    "add_planner_flags",
    "planner_argv",
    "add_render_flags",
    "add_verbosity_flags",
    "show_progress",
    "check_output_path",
    "format_table",
    "summary_text",
    "RECORD_SUFFIXES",
    "PADDINGS",
    "SOLVERS",
]

RECORD_SUFFIXES = (".json",)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}")
    return value


# The planner flags: destination -> (flag, argparse keywords). The help texts name the paper's
# symbols; a command picks the flags it needs with add_planner_flags.
PLANNER_FLAGS: dict[str, tuple[str, dict[str, Any]]] = {
    "T": ("--T", dict(type=positive_int, metavar="STEPS", help="planning horizon T [steps]")),
    "T_l": ("--turn-length", dict(type=positive_int, metavar="STEPS",
                                  help="turn length T_l [steps]: re-plan every T_l steps")),
    "T_g": ("--game-length", dict(type=positive_int, metavar="STEPS", help="game length T_g [steps]")),
    "L": ("--L", dict(type=positive_int, metavar="ITERATIONS", help="maximum IBR iterations L per stage")),
    "epsilon": ("--epsilon", dict(type=nonnegative_float, metavar="TOL",
                                  help="IBR convergence tolerance epsilon on the change between iterations")),
    "padding": ("--padding", dict(choices=PADDINGS, help="how the shifted predictions are padded: "
                                  "the null action or the last action repeated")),
    "solver": ("--solver", dict(choices=SOLVERS, help="NLP solver of the planner's levels (default: fatrop)")),
    "order": ("--order", dict(type=lambda text: tuple(a.strip() for a in text.split(",") if a.strip()),
                              metavar="AGENT,...", help="IBR update order of the planned agents, e.g. "
                              "car_0,car_1,ambulance (default: the scenario's planner.order)")),
    "first_prediction": ("--first-prediction", dict(choices=FIRST_PREDICTIONS, help="how a planned agent is "
                                                    "predicted at the first stage: the null action (constant "
                                                    "velocity) or its solo plan on an empty road (its intention); default: the "
                                                    "scenario's planner.first_prediction")),
}

# the planner flags of the commands that play policies (rollout, evaluate)
POLICY_PLANNER_FLAGS = ("T", "T_l", "L", "epsilon", "padding", "solver", "order", "first_prediction")


def add_config_flags(parser: Any, flags: Sequence[Any]) -> None:
    """The fields ``flags`` of a run configuration (:mod:`goop.configs`) as flags ``--field-name``
    of ``parser`` (a bool field a switch, ``--flag`` / ``--no-flag`` if it is on by default; the
    help shows the default)."""
    for f in flags:
        name, text = "--" + f.name.replace("_", "-"), f.metadata["help"]
        if f.default is True:
            parser.add_argument(name, action=argparse.BooleanOptionalAction, default=True, help=text)
        elif isinstance(f.default, bool):
            parser.add_argument(name, action="store_true", help=text)
        else:
            parser.add_argument(name, type=f.metadata["parse"], default=f.default, help=f"{text} (default: {f.default})")


def add_config_command(subparsers: Any, name: str, help: str, module: Any, config_class: type,
                       action: Any, outputs: Callable[[Path], Sequence[Path]] | None = None) -> argparse.ArgumentParser:
    """The subcommand ``name`` whose flags are the fields ``module.FLAGS`` of ``config_class``: it
    builds the config from the parsed flags, calls ``action(config) -> (model_path, data)`` and
    prints what it saved: ``outputs(model_path)`` (by default the model and its ``.json``)."""

    def run(args: argparse.Namespace) -> int:
        config = config_class(**{f.name: getattr(args, f.name) for f in module.FLAGS})
        model_path, _ = action(config)
        if not config.quiet:
            saved = [str(p) for p in outputs(model_path)] if outputs else [str(model_path), str(model_path.with_suffix(".json"))]
            print(f"saved {', '.join(saved[:-1])} and {saved[-1]}")
        return 0

    p = subparsers.add_parser(name, help=help, description=module.__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_flags(p, module.FLAGS)
    p.set_defaults(run=run)
    return p


def add_planner_flags(parser: Any, names: Sequence[str] = POLICY_PLANNER_FLAGS,
                      **overrides: dict[str, Any]) -> None:
    """Add the planner flags ``names`` (keys of :data:`PLANNER_FLAGS`) to ``parser`` (a parser or
    an argument group), each stored under its key. ``overrides[name]`` changes keywords of one
    flag (``nargs``, ``default``, ``dest``, ...); its ``note`` is appended to the help text."""
    for name in names:
        flag, keywords = PLANNER_FLAGS[name]
        keywords = {"dest": name, "default": None, **keywords, **overrides.get(name, {})}
        note = keywords.pop("note", None)
        if note:
            keywords["help"] = f"{keywords['help']} ({note})"
        parser.add_argument(flag, **keywords)


def planner_argv(args: argparse.Namespace, names: Sequence[str]) -> list[str]:
    """The planner flags of ``names`` that reproduce ``args`` (those not ``None``)."""
    out: list[str] = []
    for name in names:
        value = getattr(args, name, None)
        if value is not None:
            out += [PLANNER_FLAGS[name][0], ",".join(value) if isinstance(value, tuple) else str(value)]
    return out


def add_backend_flags(parser: Any, what: str = "runs") -> None:
    """``--workers``, ``--backend`` and ``--ray-address`` (:mod:`goop.backends`)."""
    from goop.backends import BACKENDS

    parser.add_argument("--workers", type=positive_int, default=1,
                        help=f"parallel {what} (local process pool, or Ray CPUs; default: 1)")
    parser.add_argument("--backend", choices=BACKENDS, default="process",
                        help="local process pool (the default), or a Ray cluster (pip install 'goop[ray]')")
    parser.add_argument("--ray-address", default=None, help="Ray cluster address (default: start a local Ray)")


def add_render_flags(parser: Any) -> None:
    """``--video PATH`` and ``--plot PATH``, the outputs ``rollout`` and ``replay`` draw."""
    parser.add_argument("--video", metavar="PATH", help="video file, .mp4 (H.264) or .gif")
    parser.add_argument("--plot", metavar="PATH", help="trajectory figure, .png (or .pdf, .svg)")


def add_verbosity_flags(parser: Any) -> None:
    """``--progress`` or ``--quiet`` (see :func:`show_progress`)."""
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("--progress", action="store_true", help="show a progress bar (default: when on a terminal)")
    verbosity.add_argument("--quiet", action="store_true", help="no progress bar and no 'wrote ...' lines")


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to show a progress bar: ``--progress``, or on a terminal unless ``--quiet``."""
    return not args.quiet and bool(args.progress or sys.stderr.isatty())


def check_output_path(path: str | os.PathLike, what: str, suffixes: Sequence[str]) -> Path:
    """Check, before any work is done, that ``path`` can be written as a ``what`` file: its suffix
    is one of ``suffixes``, it is not a folder, and its folder (or the nearest existing parent, the
    rest is created when writing) accepts a new file. Raises ``ValueError``."""
    path = Path(path)
    check_suffix(path, what, suffixes)
    if path.is_dir():
        raise UsageError(f"{what} path {str(path)!r} is a folder, expected a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"cannot write {what} {str(path)!r}: {str(parent)!r} is not a folder")
    try:  # the real test (os.access is meaningless for root)
        fd, probe = tempfile.mkstemp(prefix=".goop-write-test.", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise UsageError(f"cannot write {what} {str(path)!r}: folder {str(parent)!r} is not writable ({err.strerror})") from None
    return path


def format_table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A plain-text table; a cell may hold several lines (separated by newlines)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(line) for row in cells for line in row[j].split("\n")) for j in range(len(headers))]
    out = []
    for r, row in enumerate(cells):
        split = [cell.split("\n") for cell in row]
        for k in range(max(len(s) for s in split)):
            parts = [(s[k] if k < len(s) else "").ljust(w) for s, w in zip(split, widths)]
            out.append("  ".join(parts).rstrip())
        if r == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join(out)


def summary_text(record: Any, wall_time: float | None = None, video_time: float | None = None) -> str:
    """The end-of-episode summary of a ``RolloutRecord``: a header line, a table per agent
    (policy, collision, goal reached, closest distance to the goal, the per-level violations summed
    over the steps and the number of steps each level was violated) and, for planners that report
    decision stages, their timings. ``wall_time`` [s]: the episode loop (policies, env, video
    frames); ``video_time`` [s]: the part spent drawing and encoding frames."""
    from goop_env.rendering import violated_levels

    steps = int(record.steps)
    collided = [a for a, c in record.collision.items() if c]
    head = f"{record.scenario.get('name', '?')} (seed {record.seed}): {steps} steps = {steps * float(record.dt):.1f} s simulated"
    if wall_time is not None:
        head += f", episode wall time {wall_time:.2f} s"
        if video_time is not None:
            head += f" (of which video frames {video_time:.2f} s)"
    head += f"; {'collision: ' + ', '.join(collided) if collided else 'no collision'}"
    rows = []
    for agent in record.agents:
        names = list(record.preferences.get(agent, []))
        levels = record.violations.get(agent, [])
        lines = []
        for k, name in enumerate(names):
            total = sum(float(step[k]) for step in levels)
            count = sum(1 for step in levels if k in violated_levels(step))
            lines.append(f"{k + 1} {name:<13} {total:9.3g}  ({count}/{steps} steps)")
        rows.append([
            agent,
            record.policies.get(agent, "?"),
            (record.outcome or {}).get(agent, "-"),
            f"{float((record.progress or {}).get(agent, float('nan'))):.2f}",
            "yes" if record.collision.get(agent) else "no",
            "yes" if record.goal_reached.get(agent) else "no",
            f"{float(record.min_goal_distance.get(agent, float('nan'))):.1f}",
            "\n".join(lines) or "-",
        ])
    text = head + "\n\n" + format_table(
        ["agent", "policy", "outcome", "progress", "collision", "goal reached", "min goal dist [m]", "violations by level: sum over steps (steps violated)"],
        rows,
    )
    planners = _planner_lines(record)
    if planners:
        text += "\n\nplanner time per decision stage:\n" + "\n".join(planners)
    return text


def _planner_lines(record: Any) -> list[str]:
    """One line per distinct planner statistics (a planner shared by several agents reports once)."""
    groups: list[tuple[Any, list[str]]] = []
    for agent, stats in (record.policy_stats or {}).items():
        if not isinstance(stats, dict) or not stats.get("stages"):
            continue
        for known, agents in groups:
            if known == stats:
                agents.append(agent)
                break
        else:
            groups.append((stats, [agent]))
    lines = []
    for stats, agents in groups:
        stages = stats["stages"]
        times = [float(s.get("time", float("nan"))) for s in stages]
        iterations = [s.get("iterations") for s in stages if s.get("iterations") is not None]
        converged = sum(1 for s in stages if s.get("converged"))
        fallen = sum(1 for s in stages if s.get("fallbacks"))
        player_fallbacks = sum(len(s.get("fallbacks") or []) for s in stages)
        L = (stats.get("config") or {}).get("L")
        policy = record.policies.get(agents[0], "?")
        line = f"  {policy} ({', '.join(agents)}): {len(stages)} stages, mean {statistics.fmean(times):.3f} s, " \
               f"median {statistics.median(times):.3f} s, max {max(times):.3f} s, total {sum(times):.2f} s"
        if iterations:
            line += f"; iterations mean {statistics.fmean(iterations):.2f}"
        if L is not None and L >= 2:  # at L = 1 one response is compared with the prediction: no convergence test
            line += f"; converged {converged}/{len(stages)}"
        else:
            changes = [float(s["change"]) for s in stages if s.get("change") is not None and math.isfinite(s["change"])]
            if changes:
                line += f"; change (prediction to plan) mean {statistics.fmean(changes):.3g}"
        line += f"; fallbacks in {fallen}/{len(stages)} stages ({player_fallbacks} player-stages)"
        if stats.get("build_time") is not None:
            line += f"; build (compile) {float(stats['build_time']):.2f} s"
        lines.append(line)
    return lines
