"""Scenarios: frozen, validated descriptions of a game, built in or loaded from TOML.

A :class:`Scenario` states the road, the dynamics model, the time step ``dt`` [s], the game
length ``T_g`` (steps; the episode length), the collision shape (``collision_radius`` [m] along
the road and ``collision_width`` [m] across it: the centres stay outside that ellipse; a disc
when the width is None), the players (name, role,
initial position and velocity, lane, goal, preference order), the planner defaults ``T``
(horizon, steps) and ``T_l`` (turn length, steps), the half-widths of the uniform Monte Carlo
perturbation of initial positions and speeds, and the environment's default ``observation`` and
``action`` types (``"full"`` and ``"continuous"``; see :mod:`goop_env.observations` and
:mod:`goop_env.actions`; the environment's own options override them).

Modules: ``schema`` (the parts of a scenario: players, planner defaults, perturbation, and the
field checks), ``traffic`` (:class:`Traffic`, cars from a seeded generator), ``scenario`` (the
:class:`Scenario`, its checks across fields and its Monte Carlo variations), ``toml_io``
(:func:`scenario_from_dict` and :func:`load_scenario`; ``Scenario.to_toml()`` writes a file that
:func:`load_scenario` reads back) and ``catalogue`` (the built-in scenarios :data:`SCENARIOS`,
one TOML file each in ``builtin/``, and the task levels :data:`LEVELS`).
"""

from goop_env.scenarios.catalogue import LEVELS, SCENARIOS, get_scenario
from goop_env.scenarios.scenario import Scenario, game_differences
from goop_env.scenarios.schema import (CONTINGENCY, FIRST_PREDICTIONS, HYPOTHESES, ROLES, Perturbation,
                                       PlannerDefaults, PlayerSpec, contingency_times, hypothesis_names)
from goop_env.scenarios.toml_io import load_scenario, scenario_from_dict
from goop_env.scenarios.traffic import Traffic

__all__ = [
    "CONTINGENCY",
    "FIRST_PREDICTIONS",
    "HYPOTHESES",
    "LEVELS",
    "ROLES",
    "Perturbation",
    "PlannerDefaults",
    "PlayerSpec",
    "Scenario",
    "SCENARIOS",
    "Traffic",
    "contingency_times",
    "game_differences",
    "hypothesis_names",
    "get_scenario",
    "load_scenario",
    "scenario_from_dict",
]
