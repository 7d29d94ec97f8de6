"""The built-in scenarios, one TOML file each in ``goop_env/scenarios/builtin/`` (package data).

Built-in scenarios (see :data:`SCENARIOS`): ``highway``, ``city`` (the paper's qualitative
study: the same road and initial states, different preference orders), ``overtake`` (the
efficiency study, K = 3), ``overtake-k2`` (K = 2), ``highway-traffic`` (the ambulance of
``highway`` among 6 cars in both directions, drawn by :class:`Traffic`), ``highway-wide`` (the
paper's game on 3.0 m lanes) and ``highway-dense`` (the ambulance among 10 cars).

Task levels (see :data:`LEVELS`): the paper's highway game family from easiest to hardest by
design, ``highway-wide`` (the paper's three players on 3.0 m lanes and a 0.5 m verge),
``highway`` (the paper's: 2.2 m lanes, 0.25 m verge), ``highway-traffic`` (3.5 m lanes, 6
generated cars) and ``highway-dense`` (3.5 m lanes, 10 generated cars); all with the same
ambulance, its goal line 200 m down the road, the same preferences, game length and Monte Carlo
perturbation. Alone at its limits the ambulance of every built-in scenario crosses its goal line
at least 3 s before the game ends, from any start of the perturbation.

A new built-in is a new file in ``builtin/`` and its name in :data:`BUILTIN_NAMES`.
"""

from __future__ import annotations

from pathlib import Path

from goop_env.scenarios.scenario import Scenario
from goop_env.scenarios.toml_io import load_scenario

__all__ = ["BUILTIN_DIR", "BUILTIN_NAMES", "LEVELS", "SCENARIOS", "get_scenario"]

BUILTIN_DIR = Path(__file__).with_name("builtin")
"""The folder of the built-in scenarios' files, ``<name>.toml`` each."""

BUILTIN_NAMES = ("highway", "city", "overtake", "overtake-k2", "highway-traffic", "highway-wide", "highway-dense")
"""The built-in scenarios, in the order :data:`SCENARIOS` lists them."""

SCENARIOS: dict[str, Scenario] = {name: load_scenario(BUILTIN_DIR / f"{name}.toml") for name in BUILTIN_NAMES}

LEVELS: dict[str, tuple[str, ...]] = {
    "highway": ("highway-wide", "highway", "highway-traffic", "highway-dense"),
}
"""Task levels: task family -> its built-in scenarios, in the order of their design (road width, then traffic;
docs/tasks.md has which of them leave headroom)."""


def get_scenario(name: str) -> Scenario:
    """A built-in scenario by name."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {sorted(SCENARIOS)}")
    return SCENARIOS[name]
