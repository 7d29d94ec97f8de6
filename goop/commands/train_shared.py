"""``goop train-shared``: its flags are the fields of :class:`goop.shared_training.SharedTrainConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.shared_training as shared_training
from goop.commands.common import add_config_command

__all__ = ["add_parser"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    return add_config_command(subparsers, "train-shared",
                              "train several agents with one shared PPO policy (parameter sharing), the others on fixed policies",
                              shared_training, shared_training.SharedTrainConfig, shared_training.train_shared)
