"""``goop train``: its flags are the fields of :class:`goop.training.TrainConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.training as training
from goop.commands.common import add_config_command

__all__ = ["add_parser"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    return add_config_command(subparsers, "train",
                              "train one agent with Stable-Baselines3 (PPO, SAC or DQN), the others on fixed policies",
                              training, training.TrainConfig, training.train, outputs=training.output_paths)
