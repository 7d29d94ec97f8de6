"""The run harness of the commands that train a model (``goop train``, ``goop train-shared``,
``goop distill``): the checks of their options, the refusal to replace existing outputs without
``--overwrite``, torch's threads, the clock, and the provenance every model's ``.json`` records.

Each command checks its options with the ``check_*`` functions here (a ``ValueError`` naming the
flag and the value), builds a :class:`Run` before anything is written, calls :meth:`Run.start`
when its loop begins and writes its config through :meth:`Run.write_config` (or
:meth:`Run.recorded` for a writer of its own): its own fields, then the :data:`PROVENANCE` keys.
"""

from __future__ import annotations

import json
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any, Collection, Iterable, Mapping

from goop.configs import flag
from goop.evaluation import HELD_OUT_SEED
from goop_env.files import atomic_write_text

__all__ = ["PROVENANCE", "Run", "goop_version", "threads_flag", "check_integers", "check_choice", "check_seed",
           "check_seeds", "refuse_existing"]

PROVENANCE = ("train_wall_time", "goop_version", "command", "argv")
"""The keys every trained model's config ends with: the training wall time [s], the installed goop
version (:func:`goop_version`), the ``goop`` command line that reproduces the run and the
process's ``sys.argv``."""


def goop_version() -> str:
    """The installed goop package's version, or ``"unknown"``."""
    try:
        return metadata.version("goop")
    except metadata.PackageNotFoundError:
        return "unknown"


def threads_flag() -> Any:
    """The run configuration field ``threads`` (:func:`goop.configs.flag`): torch's threads, 1 by
    default; not part of the replayed command line."""
    return flag(1, "torch threads (1: leave the other cores to the environments and other jobs)", int, replay=False)


def check_integers(config: Any, names: Iterable[str], minimum: int = 1) -> None:
    """Each field ``names`` of ``config`` is an integer >= ``minimum`` (``ValueError`` naming the
    flag ``--field-name`` and the value otherwise)."""
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
            raise ValueError(f"--{name.replace('_', '-')} must be {kind}, got {value!r}")


def check_choice(flag: str, value: Any, choices: Collection[Any]) -> None:
    """``value`` of the flag ``--flag`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"--{flag} must be one of {list(choices)}, got {value!r}")


def check_seed(seed: Any) -> None:
    """``--seed`` is an integer below the held-out seeds (:data:`goop.evaluation.HELD_OUT_SEED`)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < HELD_OUT_SEED:
        raise ValueError(f"--seed must be an integer in 0..{HELD_OUT_SEED - 1} (the held-out seeds start at "
                         f"{HELD_OUT_SEED}), got {seed!r}")


def check_seeds(seed: int, count: int, what: str) -> None:
    """The seeds ``seed .. seed + count - 1`` of ``count`` ``what`` (games, episodes) stay below the
    held-out seeds."""
    if seed + count > HELD_OUT_SEED:
        raise ValueError(f"--seed {seed} with {count} {what} would use seeds up to {seed + count - 1}, into the "
                         f"held-out seeds {HELD_OUT_SEED}.. (goop.evaluation.HELD_OUT_SEED); use a seed below "
                         f"{HELD_OUT_SEED - count + 1}")


def refuse_existing(paths: Iterable[str | Path], overwrite: bool, what: str, instead: str) -> None:
    """Unless ``overwrite``, a ``ValueError`` naming the first of ``paths`` that exists (``what``
    it is, e.g. "a trained model"; ``instead``: the flags that choose other paths)."""
    existing = [Path(p) for p in paths if Path(p).exists()]
    if existing and not overwrite:
        raise ValueError(f"{str(existing[0])!r} exists ({what}); pass --overwrite to replace it, "
                         f"or choose another {instead}")


class Run:
    """One run of a training command. Built after its options are checked and before anything is
    written: refuses to replace any of ``outputs`` without ``overwrite`` (:func:`refuse_existing`).
    ``command`` is the ``goop`` command line that reproduces the run."""

    def __init__(self, command: str, outputs: Iterable[str | Path], *, overwrite: bool, threads: int, what: str,
                 instead: str) -> None:
        outputs = [Path(p) for p in outputs]
        refuse_existing(outputs, overwrite, what, instead)
        self.command, self.folder, self.threads = command, outputs[0].parent, threads
        self.started: float | None = None

    def start(self) -> None:
        """The loop begins: torch uses ``threads`` threads, the first output's folder is made and
        the clock starts."""
        import torch

        torch.set_num_threads(self.threads)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.started = time.perf_counter()

    def elapsed(self) -> float:
        """Seconds since :meth:`start`."""
        return time.perf_counter() - self.started

    def recorded(self, data: Mapping[str, Any], train_wall_time: float | None = None) -> dict[str, Any]:
        """``data`` followed by the :data:`PROVENANCE` (``train_wall_time`` [s]: the command's own
        measure of its training, by default :meth:`elapsed`)."""
        wall = self.elapsed() if train_wall_time is None else train_wall_time
        return {**data, "train_wall_time": wall, "goop_version": goop_version(), "command": self.command,
                "argv": list(sys.argv)}

    def write_config(self, model_path: str | Path, data: Mapping[str, Any],
                     train_wall_time: float | None = None) -> dict[str, Any]:
        """Write :meth:`recorded` ``data`` as the ``.json`` beside ``model_path``, atomically; return it."""
        from agents.learned import config_path

        config = self.recorded(data, train_wall_time)
        atomic_write_text(config_path(model_path), json.dumps(config, indent=2) + "\n")
        return config
