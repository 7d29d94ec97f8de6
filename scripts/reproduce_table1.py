#!/usr/bin/env python
"""Reproduce the paper's Table I (baseline vs lexicographic IBR over time): a thin wrapper of
``goop benchmark`` (see ``goop/benchmark.py`` for the definitions of every number).

    python scripts/reproduce_table1.py --quick                 # a few minutes
    nice python scripts/reproduce_table1.py --workers 2        # the full study (resumable)
    python scripts/reproduce_table1.py --backend ray --workers 8 --ray-address auto
"""

from __future__ import annotations

import argparse
import sys

from goop.cli import main as goop_main


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        from goop.commands.benchmark import add_parser

        parser = argparse.ArgumentParser(prog="reproduce_table1.py")
        add_parser(parser.add_subparsers()).print_help()
        return 0
    return goop_main(["benchmark", *argv])


if __name__ == "__main__":
    sys.exit(main())
