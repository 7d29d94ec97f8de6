"""``goop train``: its flags are the fields of :class:`goop.training.TrainConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.training as training
from goop.commands.common import add_config_flags

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "train",
        help="train one agent with Stable-Baselines3 (PPO, SAC or DQN), the others on fixed policies",
        description=training.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config_flags(p, training.FLAGS)
    p.set_defaults(run=run)
    return p


def run(args: argparse.Namespace) -> int:
    config = training.TrainConfig(**{f.name: getattr(args, f.name) for f in training.FLAGS})
    model_path, _ = training.train(config)
    if not config.quiet:
        csv_path, png_path = training.curve_paths(model_path)
        print(f"saved {model_path}, {model_path.with_suffix('.json')}, {csv_path} and {png_path}")
    return 0
