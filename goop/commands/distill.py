"""``goop distill``: its flags are the fields of :class:`goop.distillation.DistillConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.distillation as distillation
from goop.commands.common import add_config_flags

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "distill",
        help="train a network by imitation of the planner (behaviour cloning, then DAgger)",
        description=distillation.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config_flags(p, distillation.FLAGS)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    config = distillation.DistillConfig(**{f.name: getattr(args, f.name) for f in distillation.FLAGS})
    model_path, _ = distillation.distill(config)
    if not config.quiet:
        print(f"saved {model_path} and {model_path.with_suffix('.json')}")
    return 0
