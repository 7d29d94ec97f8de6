"""Run configurations whose fields are command-line flags (``goop train``, ``goop train-shared``,
``goop distill``): a dataclass field made with :func:`flag` is a flag ``--field-name``, added to a
parser by :func:`goop.commands.common.add_config_flags` and replayed by :func:`replay_command`
(the command line a trained model's config records)."""

from __future__ import annotations

import shlex
from dataclasses import Field, field
from typing import Any, Callable, Sequence

__all__ = ["flag", "replay_command"]


def flag(default: Any, text: str, parse: Callable[[str], Any] = str, replay: bool = True) -> Any:
    """A config field that is also a flag ``--field-name`` with help ``text``, its value read by
    ``parse`` (a bool field is a switch); ``replay``: part of :func:`replay_command`."""
    return field(default=default, metadata={"help": text, "parse": parse, "replay": replay})


def replay_command(command: str, config: Any, flags: Sequence[Field]) -> str:
    """The command line ``command --flag value ...`` that reproduces ``config`` (the fields
    ``flags`` marked for replay; None left out; a switch as ``--flag`` when on, left out when off,
    except a switch that is on by default: ``--no-flag`` when off)."""
    parts = shlex.split(command)
    for f in flags:
        value = getattr(config, f.name)
        if not f.metadata["replay"] or value is None:
            continue
        name = f.name.replace("_", "-")
        if isinstance(value, bool):
            if value or f.default is True:
                parts.append(f"--{name}" if value else f"--no-{name}")
            continue
        parts += ["--" + name, repr(value) if isinstance(value, float) else str(value)]
    return shlex.join(parts)
