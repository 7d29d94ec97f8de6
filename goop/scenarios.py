"""A scenario named on the command line or in a config: a built-in name or a TOML file."""

from __future__ import annotations

from pathlib import Path

__all__ = ["resolve_scenario"]


def resolve_scenario(text: str):
    """A built-in scenario by name, or a scenario TOML file by path."""
    from goop_env.scenarios import SCENARIOS, get_scenario, load_scenario

    if text in SCENARIOS:
        return get_scenario(text)
    if Path(text).suffix == ".toml" or Path(text).is_file():
        return load_scenario(text)
    raise ValueError(f"unknown scenario {text!r}; expected one of {sorted(SCENARIOS)} or a .toml file")
