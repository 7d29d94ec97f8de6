"""The parts of a scenario and their field checks: a player (:class:`PlayerSpec`), the planner
defaults (:class:`PlannerDefaults`, with its braking contingency :data:`CONTINGENCY` and the
:data:`HYPOTHESES` of the vehicles it does not control) and the Monte
Carlo perturbation (:class:`Perturbation`).

Every check raises a ``ValueError`` naming the field (``scenario field 'players[car_0].lane' ...``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from goop_env.preferences import Preference

__all__ = ["CONTINGENCY", "FIRST_PREDICTIONS", "HYPOTHESES", "ROLES", "Perturbation", "PlannerDefaults", "PlayerSpec",
           "contingency_times", "hypothesis_names"]

ROLES = ("ambulance", "car")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _finite(where: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"scenario field {where!r} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ValueError(f"scenario field {where!r} must be positive, got {value!r}")
    if nonneg and value < 0:
        raise ValueError(f"scenario field {where!r} must be non-negative, got {value!r}")
    return float(value)


def _pair(where: str, value: Any, **kw: bool) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"scenario field {where!r} must be a pair of numbers, got {value!r}")
    return (_finite(f"{where}[0]", value[0], **kw), _finite(f"{where}[1]", value[1], **kw))


def _ordered(where: str, value: Any, **kw: bool) -> tuple[float, float]:
    low, high = _pair(where, value, **kw)
    if low > high:
        raise ValueError(f"scenario field {where!r} must be a range (low, high) with low <= high, got {value!r}")
    return low, high


def _int(where: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"scenario field {where!r} must be an integer >= {minimum}, got {value!r}")
    return value


@dataclass(frozen=True)
class PlayerSpec:
    """One player: ``name`` (the agent id), ``role`` (``ambulance`` or ``car``), initial
    ``position`` (x, y) [m] and ``velocity`` (vx, vy) [m/s], its ``lane`` index, its ``goal``
    (x, y) [m], its ``preference`` (highest priority first) and its top speed ``max_speed``
    [m/s] (None: the dynamics model's limit; the environment clips the speed to it and planners
    keep to it)."""

    name: str
    role: str
    position: tuple[float, float]
    velocity: tuple[float, float]
    lane: int
    goal: tuple[float, float]
    preference: Preference
    max_speed: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f"scenario field 'players.name' must be an identifier, got {self.name!r}")
        where = f"players[{self.name}]"
        if self.role not in ROLES:
            raise ValueError(f"scenario field '{where}.role' must be one of {ROLES}, got {self.role!r}")
        object.__setattr__(self, "position", _pair(f"{where}.position", self.position))
        object.__setattr__(self, "velocity", _pair(f"{where}.velocity", self.velocity))
        object.__setattr__(self, "goal", _pair(f"{where}.goal", self.goal))
        _int(f"{where}.lane", self.lane, 0)
        if not isinstance(self.preference, Preference):
            raise ValueError(f"scenario field '{where}.preference' must be a Preference, got {self.preference!r}")
        if self.max_speed is not None:
            object.__setattr__(self, "max_speed", _finite(f"{where}.max_speed", self.max_speed, positive=True))


# how a planned player is predicted at the first stage, before it has a plan: the padding's
# actions from the measured state ("null": constant velocity), or its "solo" plan, its
# lexicographic best response on a road without the others (its intention, as a siren announces it)
FIRST_PREDICTIONS = ("null", "solo")


# what a vehicle the planner does not control may do, each a track it keeps clear of
# (agents.lexibr.ibr: "keep" its predicted action, "continue" its last observed action repeated, "brake" at
# its limit, "straight" its speed along the road)
HYPOTHESES = ("keep", "continue", "brake", "straight")


def hypothesis_names(what: str, names: Any) -> tuple[str, ...]:
    """``names`` as a tuple of :data:`HYPOTHESES`, at least one, each once; a ``ValueError``
    naming ``what`` and the value otherwise."""
    if isinstance(names, (str, bytes)) or not names or not all(isinstance(h, str) and h in HYPOTHESES for h in names) \
            or len(set(names)) != len(names):
        raise ValueError(f"{what} must be a list of some of {HYPOTHESES}, each once, got {names!r}")
    return tuple(names)


# [s] after the planner's horizon: where its braking contingency is checked (every 0.5 s until
# the ambulance stops from its top speed, 14 m/s at 4 m/s^2)
CONTINGENCY = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5)


def contingency_times(what: str, times: Any) -> tuple[float, ...]:
    """``times`` as a tuple of floats, each in (0, 60) s (a planner's contingency); a
    ``ValueError`` naming ``what`` and the value otherwise."""
    if isinstance(times, (str, bytes)) or not all(
            isinstance(t, (int, float)) and not isinstance(t, bool) and 0 < t < 60 for t in times):
        raise ValueError(f"{what} must be a list of times in (0, 60) s, got {times!r}")
    return tuple(float(t) for t in times)


@dataclass(frozen=True)
class PlannerDefaults:
    """The planner settings a scenario's users start from: horizon ``T`` and turn length ``T_l``
    (both in steps, ``1 <= T_l <= T``), the IBR update ``order`` (the players, each once, in
    the order they best-respond; None: the players' order) and ``first_prediction`` (one of
    :data:`FIRST_PREDICTIONS`). The order and the first prediction decide which equilibrium IBR
    over time finds when several exist. ``contingency``: the times [s] after the horizon at which
    a plan's braking contingency is kept clear of the vehicles the planner does not control
    (empty: none; see ``agents.lexibr.ibr``); ``hypotheses``: what those vehicles may do, each kept
    clear of (some of :data:`HYPOTHESES`); ``T_mixed``: the horizon [steps] when some player is not
    planned by the planner (a mixed team; None: ``T``)."""

    T: int = 15
    T_l: int = 5
    order: tuple[str, ...] | None = None
    first_prediction: str = "null"
    contingency: tuple[float, ...] = CONTINGENCY
    hypotheses: tuple[str, ...] = ("keep",)
    T_mixed: int | None = None

    def __post_init__(self) -> None:
        _int("planner.T", self.T, 1)
        _int("planner.T_l", self.T_l, 1)
        if self.T_l > self.T:
            raise ValueError(f"scenario field 'planner.T_l' must be <= planner.T = {self.T}, got {self.T_l!r}")
        if self.T_mixed is not None:
            _int("planner.T_mixed", self.T_mixed, self.T_l)
        if self.order is not None:
            if isinstance(self.order, str) or not all(isinstance(a, str) for a in self.order):
                raise ValueError(f"scenario field 'planner.order' must be a list of player names, got {self.order!r}")
            object.__setattr__(self, "order", tuple(self.order))
        if self.first_prediction not in FIRST_PREDICTIONS:
            raise ValueError(f"scenario field 'planner.first_prediction' must be one of {FIRST_PREDICTIONS}, "
                             f"got {self.first_prediction!r}")
        object.__setattr__(self, "contingency", contingency_times("scenario field 'planner.contingency'",
                                                                 self.contingency))
        object.__setattr__(self, "hypotheses", hypothesis_names("scenario field 'planner.hypotheses'", self.hypotheses))


@dataclass(frozen=True)
class Perturbation:
    """Half-widths of the uniform Monte Carlo perturbation: ``position`` (dx, dy) [m] and
    ``speed`` [m/s] (added along each player's lane direction)."""

    position: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _pair("perturbation.position", self.position, nonneg=True))
        object.__setattr__(self, "speed", _finite("perturbation.speed", self.speed, nonneg=True))
