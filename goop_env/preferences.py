"""Named objectives (violation functions) and ordered preferences.

Every objective is written once as a list of *residuals* ``r(x, u)`` of one stage (the state
``x`` reached after applying control ``u``), each satisfied when ``r <= 0``. Its violation on a
stage is the squared hinge ``sum_r max(0, r)^2`` and on a trajectory the sum over stages, so it
is zero exactly when the objective is satisfied and positive otherwise. The environment evaluates
residuals numerically; the planner evaluates the same functions on CasADi symbols and writes the
hinge in a smooth form with one slack per residual (``min s^2  s.t.  s >= r``).

Objectives (parameters in brackets, SI units):

==============  ===========================================================================
reach_goal      distance along the road still to drive to the goal line beyond ``tolerance``
                [m] (default 1.0): the goal ``(gx, gy)`` stands for the line ``x = gx``
                across the road, crossed in the direction of the player's lane
stay_on_road    the vehicle centre within ``margin`` [m] (default 1.0) of the road edges
stay_in_lane    the vehicle centre within ``margin`` [m] (1.0) of the edges of ``lane``
                (default: the player's own lane)
not_brake       deceleration along the lane direction beyond ``tolerance`` [m/s^2] (0.0)
speed_limit     speed beyond ``v_max`` [m/s] (default 10.0)
comfort         each control component beyond ``threshold`` (default 0.0: all effort)
==============  ===========================================================================

``collision`` is not a preference level but the hard shared constraint between every pair of
players: each centre outside the other's ellipse of semi-axes ``collision_radius`` along the road
and ``collision_width`` across it (a disc when the width is not given).

A :class:`Preference` is an ordered tuple of objectives, highest priority first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, partial
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np

from goop_env.dynamics import Model
from goop_env.road import Road

__all__ = [
    "Context",
    "Objective",
    "Preference",
    "OBJECTIVES",
    "collision_residual",
    "colliding",
    "goal_test",
    "stage_violation",
    "trajectory_violation",
]

_EPS = 1e-6  # smoothing inside square roots, [m^2] or [m^2/s^2]


@dataclass(frozen=True)
class Context:
    """What an objective needs to know about its player: the dynamics ``model``, the ``road``,
    the player's own ``lane`` index, its ``goal`` position ``(gx, gy)`` [m] and its top speed
    ``max_speed`` [m/s] (None: the model's)."""

    model: Model
    road: Road
    lane: int
    goal: tuple[float, float]
    max_speed: float | None = None

    @cached_property
    def direction(self) -> float:
        """+1 if the player's lane drives +x, -1 if it drives -x."""
        return float(self.road.directions[self.lane])

    def clip_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The bounds ``(low, high)``, each ``(n,)``, that the environment clips the player's state
        to after every step: the model's, and driving forwards in its lane's direction at up to
        ``max_speed`` (``model.velocity_bounds``)."""
        return self.model.velocity_bounds(self.direction, self.max_speed)

    def terminal_conditions(self, x: Any) -> list[tuple[Any, float, float]]:
        """``(expression, low, high)`` conditions on the last planned state ``x`` (symbolic):
        the vehicle can still stop moving sideways inside the drivable area
        (``model.lateral_stop``), so that the next stage's problem has a feasible point; empty
        when the model has no such notion."""
        stop = self.model.lateral_stop(x)
        return [] if stop is None else [(stop, *self.road.lateral_limits())]

    def state_bounds(self, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """The player's hard state bounds ``(low, high)``, each ``(n,)``, that every planner problem
        keeps: :meth:`clip_bounds`, with the centre's lateral position ``py`` (state 1: every state
        begins with the position) in the road's drivable area (leaving it is a crash), ``margin``
        [m] inside its limits (a planner's allowance for its solver's tolerances: the environment
        tests the limits exactly)."""
        low, high = self.clip_bounds()
        y_low, y_high = self.road.lateral_limits()
        low[1], high[1] = max(low[1], y_low + margin), min(high[1], y_high - margin)
        return low, high


def _sqrt(v: Any) -> Any:
    return v**0.5


# Each objective's residuals take its parameters first (in the order of its defaults in OBJECTIVES), then the
# context, the state and the control: an Objective binds its parameters once (a positional partial).


def _reach_goal(tolerance: float, ctx: Context, x: Any, u: Any) -> list[Any]:
    px, _ = ctx.model.position(x)
    return [ctx.direction * (ctx.goal[0] - px) - tolerance]


def _stay_on_road(margin: float, ctx: Context, x: Any, u: Any) -> list[Any]:
    _, py = ctx.model.position(x)
    low, high = ctx.road.edge_distances(py)
    return [margin - low, margin - high]


def _stay_in_lane(margin: float, lane: int | None, ctx: Context, x: Any, u: Any) -> list[Any]:
    lane = ctx.lane if lane is None else lane
    px, py = ctx.model.position(x)
    offset = ctx.road.lateral_offset(px, py, lane)
    half = float(ctx.road.widths[lane]) / 2 - margin
    return [offset - half, -offset - half]


def _not_brake(tolerance: float, ctx: Context, x: Any, u: Any) -> list[Any]:
    return [-ctx.model.longitudinal_acceleration(x, u, ctx.direction) - tolerance]


def _speed_limit(v_max: float, ctx: Context, x: Any, u: Any) -> list[Any]:
    vx, vy = ctx.model.velocity(x)
    return [_sqrt(vx * vx + vy * vy + _EPS) - v_max]


def _comfort(threshold: float, ctx: Context, x: Any, u: Any) -> list[Any]:
    out = []
    for j in range(ctx.model.control_dim):
        out += [u[j] - threshold, -u[j] - threshold]
    return out


@dataclass(frozen=True)
class _Kind:
    residuals: Callable[..., list[Any]]
    defaults: Mapping[str, Any]
    scale: float  # size of violation (objective's unit) at which the reward's term is one half
    description: str


OBJECTIVES: Mapping[str, _Kind] = MappingProxyType(
    {
        "reach_goal": _Kind(_reach_goal, {"tolerance": 1.0}, 100.0, "distance to the goal line [m]"),
        "stay_on_road": _Kind(_stay_on_road, {"margin": 1.0}, 1.0, "distance outside the road [m]"),
        "stay_in_lane": _Kind(_stay_in_lane, {"margin": 1.0, "lane": None}, 1.0, "distance outside the lane [m]"),
        "not_brake": _Kind(_not_brake, {"tolerance": 0.0}, 1.0, "deceleration [m/s^2]"),
        "speed_limit": _Kind(_speed_limit, {"v_max": 10.0}, 1.0, "speed above the limit [m/s]"),
        "comfort": _Kind(_comfort, {"threshold": 0.0}, 2.0, "control effort"),
    }
)


@dataclass(frozen=True)
class Objective:
    """One named objective with its parameters, e.g. ``Objective("speed_limit", {"v_max": 12})``."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.name!r}; expected one of {sorted(OBJECTIVES)}")
        kind = OBJECTIVES[self.name]
        unknown = set(self.params) - set(kind.defaults)
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {sorted(unknown)} for objective {self.name!r}; expected {sorted(kind.defaults)}"
            )
        merged = {**kind.defaults, **self.params}
        for key, value in merged.items():
            if key == "lane":
                if value is not None and not (isinstance(value, int) and value >= 0):
                    raise ValueError(f"objective {self.name!r} parameter 'lane' must be a lane index, got {value!r}")
            elif not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"objective {self.name!r} parameter {key!r} must be a non-negative number, got {value!r}"
                )
        object.__setattr__(self, "params", MappingProxyType(merged))
        object.__setattr__(self, "_residuals", partial(kind.residuals, *merged.values()))  # (in the defaults' order)

    @property
    def scale(self) -> float:
        return OBJECTIVES[self.name].scale

    def __reduce__(self) -> tuple[Any, ...]:  # pickles (process pools, Ray) as its name and parameters
        return Objective, (self.name, dict(self.params))

    def residuals(self, ctx: Context, x: Any, u: Any) -> list[Any]:
        """Stage residuals (satisfied when ``<= 0``) of state ``x`` and control ``u``; numeric or
        CasADi. With numpy arrays of shape ``(n, T)`` each residual has shape ``(T,)``."""
        return self._residuals(ctx, x, u)

    def to_dict(self) -> dict[str, Any]:
        params = {k: v for k, v in self.params.items() if v is not None}
        return {"name": self.name, **params}


@dataclass(frozen=True)
class Preference:
    """An ordered tuple of objectives, highest priority first (level 1 = ``objectives[0]``)."""

    objectives: tuple[Objective, ...]

    def __post_init__(self) -> None:
        if len(self.objectives) == 0:
            raise ValueError("a preference needs at least one objective")
        names = [o.name for o in self.objectives]
        if len(set(names)) != len(names):
            raise ValueError(f"a preference lists an objective twice: {names}")
        K = len(self.objectives)  # per level, the reward's weight 2^(K-k) and scale c_k
        object.__setattr__(self, "_weights", tuple((1 << (K - 1 - k), o.scale) for k, o in enumerate(self.objectives)))
        object.__setattr__(self, "_level_residuals", tuple(o._residuals for o in self.objectives))  # level by level

    @classmethod
    def of(cls, *items: str | Objective | Mapping[str, Any]) -> "Preference":
        """Build from names, ``Objective`` values or ``{"name": ..., **params}`` mappings."""
        objectives = []
        for item in items:
            if isinstance(item, Objective):
                objectives.append(item)
            elif isinstance(item, str):
                objectives.append(Objective(item))
            elif isinstance(item, Mapping):
                params = dict(item)
                if "name" not in params:
                    raise ValueError(f"an objective entry needs a 'name', got {dict(item)!r}")
                objectives.append(Objective(params.pop("name"), params))
            else:
                raise ValueError(f"cannot read an objective from {item!r}")
        return cls(tuple(objectives))

    @property
    def K(self) -> int:
        return len(self.objectives)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objectives)

    def stage_violations(self, ctx: Context, x: Any, u: Any) -> list[Any]:
        """Per-level violation of one stage, numeric: a list of K floats, or of K arrays ``(B,)``
        when ``x`` ``(n, B)`` and ``u`` ``(m, B)`` hold B stages (the batched environment)."""
        return [stage_violation(residuals(ctx, x, u)) for residuals in self._level_residuals]  # (o.residuals)

    @property
    def goal_tolerance(self) -> float:
        """The ``reach_goal`` tolerance [m] (1.0 when the preference has no ``reach_goal``): how
        near the goal line counts as crossing it (the environment's ``goal_reached``)."""
        return next((o.params["tolerance"] for o in self.objectives if o.name == "reach_goal"), 1.0)

    def reward(self, violations: list[float]) -> float:
        """Lexicographic weighting of per-level violations ``v_k`` (k = 1..K)::

            reward = - sum_k 2^(K-k) * h_k / (h_k + c_k),    h_k = sqrt(v_k)

        ``h_k`` is the size of the violation in the objective's own unit (metres beyond the
        goal tolerance or outside the road/lane, m/s^2 of braking, m/s over the limit, control
        effort) and ``c_k`` the objective's scale in that unit (the violation that costs half of
        the level's weight). Each normalised term lies in [0, 1), so a fully violated level
        costs more than all lower levels fully violated together; with ``c = 100 m`` for
        ``reach_goal`` the term still falls steadily over a whole road (0.70 at 240 m, 0.22 at
        30 m), so progress towards the goal pays everywhere. (Only a fully violated level is
        guaranteed to outweigh the lower ones: no finite weighting is lexicographic for small
        violations; the per-level vector in ``infos`` is the exact record.)

        ``violations`` may also be K arrays ``(B,)`` (or an array ``(K, B)``) of B stages: then
        the B rewards ``(B,)``, term by term the same arithmetic."""
        total = 0.0
        for (weight, scale), v in zip(self._weights, violations):
            if type(v) is float:  # one stage
                if v > 0.0:
                    h = math.sqrt(v)
                    total += weight * h / (h + scale)
            elif isinstance(v, np.ndarray):  # B stages at once: a zero violation's term is exactly 0.0
                h = np.sqrt(v)
                total = total + weight * h / (h + scale)
            elif v > 0.0:
                h = math.sqrt(v)
                total += weight * h / (h + scale)
        return -total

    def to_list(self) -> list[dict[str, Any]]:
        return [o.to_dict() for o in self.objectives]


def stage_violation(residuals: list[Any]) -> Any:
    """Squared hinge ``sum max(0, r)^2`` of scalar residuals (a float), or of residual arrays
    ``(B,)`` of B stages (an array ``(B,)``, summed in the same order)."""
    total = 0.0
    for r in residuals:
        if type(r) is float:  # one stage
            if r > 0.0:
                total += r * r
        elif isinstance(r, np.ndarray):
            p = np.maximum(r, 0.0)
            total = total + p * p
        elif r > 0.0:
            total += float(r) * float(r)
    return total


def trajectory_violation(objective: Objective, ctx: Context, xs: np.ndarray, us: np.ndarray) -> float:
    """Violation of a trajectory: ``xs`` states reached, shape ``(n, T)``, ``us`` controls, shape
    ``(m, T)``; the sum over the T stages of the squared hinge."""
    return float(sum(np.sum(np.maximum(np.asarray(r, dtype=float), 0.0) ** 2) for r in objective.residuals(ctx, xs, us)))


def collision_residual(p_i: tuple[Any, Any], p_j: tuple[Any, Any], radius: float, width: float | None = None) -> Any:
    """The shared collision constraint between two vehicle centres, which holds when ``<= 0``:
    ``radius^2 - (dx^2 + (radius / width)^2 dy^2)``, i.e. the centres stay outside an ellipse
    with semi-axes ``radius`` along the road (x) and ``width`` across it [m] (a disc when
    ``width`` is None). Numeric (also on arrays) or symbolic."""
    dx, dy = p_i[0] - p_j[0], p_i[1] - p_j[1]
    if width is None or width == radius:
        return radius * radius - (dx * dx + dy * dy)
    k = radius / width
    return radius * radius - (dx * dx + k * k * dy * dy)


def colliding(positions: Any, radius: float, width: float | None = None) -> list[bool]:
    """Whether each vehicle is in a collision: another vehicle's centre inside the ellipse of
    semi-axes ``radius`` along the road and ``width`` across it [m] (a disc of ``radius`` when
    ``width`` is None; see :func:`collision_residual`).
    ``positions``: N rows whose first two entries are ``(px, py)`` [m] (position pairs, or whole
    states, which begin with the position: a list of lists or an array ``(N, >= 2)``). The one
    collision test of the environment, the batched environment, the renderer and the figures.
    Each ``positions[i][0]`` may be an array ``(B,)`` (B games at once, e.g. ``positions`` of
    shape ``(N, n, B)``): then each entry of the result is a boolean array ``(B,)``."""
    r2 = radius * radius
    k2 = 1.0 if width is None else (radius / width) ** 2
    n = len(positions)
    out: list[Any] = [False] * n
    for i in range(n):
        xi, yi = positions[i][0], positions[i][1]
        for j in range(i + 1, n):
            dx, dy = xi - positions[j][0], yi - positions[j][1]
            hit = dx * dx + k2 * dy * dy < r2
            if hit is not False:  # (True, or B games' bools)
                out[i] = out[i] | hit
                out[j] = out[j] | hit
    return out


def goal_test(px: Any, goal_x: Any, direction: Any, tolerance: Any) -> tuple[Any, Any]:
    """The environment's goal rule: ``(distance, reached)``. A goal is the line ``x = goal_x``
    across the road, driven towards in ``direction`` (+1: +x, -1: -x): ``distance`` [m] is what
    is left to drive along the road to it from ``px`` (0 once it is crossed) and ``reached``
    whether ``px`` is within ``tolerance`` [m] of it or beyond it (vehicles never reverse, so a
    fast one cannot skip it between two samples). Floats, or arrays of one shape (B games, or N
    vehicles of B games). The ``reach_goal`` objective is the same rule as a residual."""
    ahead = direction * (goal_x - px)
    if isinstance(ahead, float):  # a float or a numpy scalar
        return float(ahead if ahead > 0.0 else 0.0), bool(ahead <= tolerance)
    return np.maximum(ahead, 0.0), ahead <= tolerance
