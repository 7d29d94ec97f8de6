"""``goop leaderboard``: every entry on every task, on the held-out test seeds (see :mod:`goop.leaderboard`)."""

from __future__ import annotations

import argparse
import shlex
from typing import Any

import goop.leaderboard as board
from goop.commands.common import add_backend_flags, check_output_path, positive_int

__all__ = ["add_parser", "run"]

QUICK = {"tasks": ("highway", "city"), "episodes": 5}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "leaderboard",
        help="play every entry on every task (resumable) and write docs/leaderboard.md and its figure",
        description=board.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--tasks", nargs="+", default=None, metavar="TASK",
                   help=f"tasks (built-in scenarios or TOML files; default: {' '.join(board.TASKS)})")
    p.add_argument("--entries", nargs="+", default=None, metavar="ENTRY",
                   help=f"entries (default: all of {' '.join(e.name for e in board.ENTRIES)})")
    p.add_argument("--episodes", type=positive_int, default=None,
                   help=f"held-out variations per task and team (default: {board.TEST_EPISODES})")
    p.add_argument("--quick", action="store_true",
                   help=f"a smoke run: tasks {' '.join(QUICK['tasks'])}, {QUICK['episodes']} episodes (flags override)")
    p.add_argument("--output-folder", default="results/leaderboard",
                   help="where the episodes (per task) and entries.json go (default: results/leaderboard)")
    p.add_argument("--page", default="docs/leaderboard.md",
                   help="the page to write, its figure beside it as .png (default: docs/leaderboard.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_backend_flags(p, "episodes")
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    tasks = args.tasks or (QUICK["tasks"] if args.quick else board.TASKS)
    episodes = args.episodes or (QUICK["episodes"] if args.quick else board.TEST_EPISODES)
    page = check_output_path(args.page, "--page", (".md",))
    import torch

    torch.set_num_threads(1)  # small policy networks: one thread acts faster than several
    command = "goop leaderboard " + shlex.join(_argv(args))
    scores = board.run_leaderboard(tasks, args.entries, episodes=episodes, folder=args.output_folder, page=page,
                                   workers=args.workers, backend=args.backend, ray_address=args.ray_address,
                                   progress=not args.quiet, command=command.strip())
    for task, rows in scores.items():
        print(task + ": " + "; ".join(f"{r['entry']} crash {r['crash_rate'].value:.2f} success "
                                      f"{r['success_rate'].value:.2f} progress {r['progress'].value:.2f}" for r in rows))
    print(f"wrote {page} and {page.with_suffix('.png')}")
    return 0


def _argv(args: argparse.Namespace) -> list[str]:
    out = []
    for flag, value in (("--tasks", args.tasks), ("--entries", args.entries)):
        out += [flag, *value] if value else []
    if args.episodes:
        out += ["--episodes", str(args.episodes)]
    if args.quick:
        out.append("--quick")
    if args.output_folder != "results/leaderboard":
        out += ["--output-folder", args.output_folder]
    if args.page != "docs/leaderboard.md":
        out += ["--page", args.page]
    if args.workers != 1:
        out += ["--workers", str(args.workers)]
    if args.backend != "process":
        out += ["--backend", args.backend]
    return out
