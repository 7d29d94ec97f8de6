"""``goop distill``: its flags are the fields of :class:`goop.distillation.DistillConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.distillation as distillation

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "distill",
        help="train a network by imitation of the planner (behaviour cloning, then DAgger)",
        description=distillation.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    for f in distillation.FLAGS:
        flag, text = "--" + f.name.replace("_", "-"), f"{f.metadata['help']} (default: {f.default})"
        if isinstance(f.default, bool):
            p.add_argument(flag, action="store_true", help=f.metadata["help"])
        else:
            p.add_argument(flag, type=f.metadata["parse"], default=f.default, help=text)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    config = distillation.DistillConfig(**{f.name: getattr(args, f.name) for f in distillation.FLAGS})
    model_path, _ = distillation.distill(config)
    if not config.quiet:
        print(f"saved {model_path} and {model_path.with_suffix('.json')}")
    return 0
