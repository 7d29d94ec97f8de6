"""``goop train-shared``: its flags are the fields of :class:`goop.shared_training.SharedTrainConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.shared_training as shared_training
from goop.commands.common import add_config_flags

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "train-shared",
        help="train several agents with one shared PPO policy (parameter sharing), the others on fixed policies",
        description=shared_training.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config_flags(p, shared_training.FLAGS)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    config = shared_training.SharedTrainConfig(**{f.name: getattr(args, f.name) for f in shared_training.FLAGS})
    model_path, _ = shared_training.train_shared(config)
    if not config.quiet:
        print(f"saved {model_path} and {model_path.with_suffix('.json')}")
    return 0
