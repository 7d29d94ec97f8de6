"""The ``goop`` command: ``goop scenarios``, ``goop rollout``, ``goop replay``, ``goop benchmark``,
``goop train``, ``goop train-shared``, ``goop distill``, ``goop evaluate``, ``goop leaderboard``.

Every subcommand lives in a module that provides ``add_parser(subparsers) -> ArgumentParser``;
the parser it returns sets ``run=`` (a function ``run(args) -> int``) with ``set_defaults``. The
modules are listed in :data:`COMMANDS` and imported when the command line is parsed, so they
must be light at import time (import CasADi, torch, ... inside ``run``).

Bad input (an unknown scenario, policy, agent or flag value, an unwritable path) is reported as
one line ``goop: error: ...`` on stderr with exit status 2: a command raises :class:`UsageError`
or ``ValueError`` and :func:`main` turns it into that line.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

__all__ = ["COMMANDS", "GoopArgumentParser", "UsageError", "main", "build_parser"]

# command name -> module providing add_parser(subparsers)
COMMANDS: dict[str, str] = {
    "scenarios": "goop.commands.scenarios",
    "rollout": "goop.commands.rollout",
    "replay": "goop.commands.replay",
    "benchmark": "goop.commands.benchmark",
    "train": "goop.commands.train",
    "train-shared": "goop.commands.train_shared",
    "distill": "goop.commands.distill",
    "evaluate": "goop.commands.evaluate",
    "leaderboard": "goop.commands.leaderboard",
}


EXAMPLES = """examples:
  goop scenarios                                   # the built-in scenarios
  goop rollout --scenario highway --policy all=lexibr --seed 0 \\
      --video out/highway.mp4 --plot out/highway.png --record out/highway.json
  goop rollout --scenario city --policy ambulance=lexibr,car_0=scripted:yield,car_1=scripted:lane -n 40
  goop replay out/highway.json --video out/replay.gif

'goop COMMAND --help' shows the options and an example of each command.
"""


class UsageError(ValueError):
    """A bad command-line value; printed as one line, exit status 2."""


class GoopArgumentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors (unknown flag, bad flag value, ...) are one line
    ``goop: error: ...`` with exit status 2, like the errors the commands raise. Subcommand
    parsers inherit it."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"goop: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``goop`` parser with every subcommand of :data:`COMMANDS`."""
    parser = GoopArgumentParser(
        prog="goop",
        description="goop: games of ordered preference on the road (ambulance and cars).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(module).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``goop`` command with ``argv`` (default: ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help (0) or a command-line error (2, already printed)
        return exit_.code if isinstance(exit_.code, int) else 2
    if getattr(args, "run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.run(args) or 0)
    except BrokenPipeError:  # e.g. `goop scenarios | head -1`: the reader left, nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (UsageError, ValueError, OSError) as err:
        print(f"goop: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("goop: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
