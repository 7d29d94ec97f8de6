"""``goop distill``: its flags are the fields of :class:`goop.distillation.DistillConfig`."""

from __future__ import annotations

import argparse
from typing import Any

import goop.distillation as distillation
from goop.commands.common import add_config_command

__all__ = ["add_parser"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    return add_config_command(subparsers, "distill",
                              "train a network by imitation of the planner (behaviour cloning, then DAgger)",
                              distillation, distillation.DistillConfig, distillation.distill)
