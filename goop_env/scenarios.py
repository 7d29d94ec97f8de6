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

Traffic: a scenario's ``traffic`` field (a :class:`Traffic`: ``n_cars``, ``seed``, ``start``,
``gap`` (spacing), ``speed``, ``lanes``, the cars' ``preference``) generates its last players from
a seeded generator; its file keeps the generator, not the cars, so a file with ``n_cars = 8`` is a
scenario with 8 cars; ``scenario.with_traffic(n_cars=8, seed=3)`` in code.

``Scenario.to_toml()`` writes a file that :func:`load_scenario` reads back.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from goop_env.actions import ACTION_TYPES
from goop_env.dynamics import MODELS, Model, make_model
from goop_env.observations import OBSERVATION_TYPES
from goop_env.preferences import Context, Preference, colliding
from goop_env.road import Road, RoadSpec

__all__ = [
    "FIRST_PREDICTIONS",
    "LEVELS",
    "Perturbation",
    "PlannerDefaults",
    "PlayerSpec",
    "Scenario",
    "SCENARIOS",
    "Traffic",
    "get_scenario",
    "load_scenario",
    "scenario_from_dict",
]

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
    (empty: none; see ``agents.lexibr.ibr``)."""

    T: int = 15
    T_l: int = 5
    order: tuple[str, ...] | None = None
    first_prediction: str = "null"
    contingency: tuple[float, ...] = CONTINGENCY

    def __post_init__(self) -> None:
        _int("planner.T", self.T, 1)
        _int("planner.T_l", self.T_l, 1)
        if self.T_l > self.T:
            raise ValueError(f"scenario field 'planner.T_l' must be <= planner.T = {self.T}, got {self.T_l!r}")
        if self.order is not None:
            if isinstance(self.order, str) or not all(isinstance(a, str) for a in self.order):
                raise ValueError(f"scenario field 'planner.order' must be a list of player names, got {self.order!r}")
            object.__setattr__(self, "order", tuple(self.order))
        if self.first_prediction not in FIRST_PREDICTIONS:
            raise ValueError(f"scenario field 'planner.first_prediction' must be one of {FIRST_PREDICTIONS}, "
                             f"got {self.first_prediction!r}")
        object.__setattr__(self, "contingency", contingency_times("scenario field 'planner.contingency'",
                                                                 self.contingency))


@dataclass(frozen=True)
class Perturbation:
    """Half-widths of the uniform Monte Carlo perturbation: ``position`` (dx, dy) [m] and
    ``speed`` [m/s] (added along each player's lane direction)."""

    position: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _pair("perturbation.position", self.position, nonneg=True))
        object.__setattr__(self, "speed", _finite("perturbation.speed", self.speed, nonneg=True))


# the cars of the two-way road cruise: their goal counts as reached anywhere on the road, so
# reach_goal does not drive them to full throttle for the whole game (it stays their last level)
_CRUISING_GOAL = {"name": "reach_goal", "tolerance": 250.0}
_NOT_BRAKE = {"name": "not_brake", "tolerance": 0.5}  # [m/s^2] of deceleration allowed
_STAY_IN_LANE = {"name": "stay_in_lane", "margin": 0.3}  # [m] inside the lane edges
# the two-way road's cars, highest first: the paper's three levels, then a comfort tie-break (all
# control effort, the lowest level: once every preference is met, move the controls as little as possible)
_HIGHWAY_CARS = (_NOT_BRAKE, _STAY_IN_LANE, _CRUISING_GOAL, "comfort")
_CITY_CARS = (_STAY_IN_LANE, _NOT_BRAKE, _CRUISING_GOAL, "comfort")


@dataclass(frozen=True)
class Traffic:
    """Cars generated from a seeded generator (``numpy.random.default_rng(seed)``), appended to a
    scenario's other players as ``car_0 .. car_{n_cars-1}``:

    - ``n_cars``: how many; ``lanes``: the lanes they drive in (None: every lane of the road), as
      evenly as they divide (shuffled: which car gets the extra one is drawn);
    - in each lane, in order along the road, the first car's centre is at ``x = start +
      U(0, gap[1] - gap[0])`` [m] and every next one ``U(gap[0], gap[1])`` [m] further (the
      spacing, i.e. the density: mean gap ``(gap[0] + gap[1]) / 2``); lateral position the
      lane's centre;
    - speeds ``U(speed[0], speed[1])`` [m/s] along the lane's direction of travel (both
      directions on a two-way road);
    - each car's goal is the end of the road in its lane's direction, its ``preference``
      (default: the highway cars', cruising) and its top speed ``max_speed`` (None: the model's).

    Cars are named in order of ``x``. The same fields give the same cars; the scenario checks that
    they fit on the road and that no two vehicles overlap in any Monte Carlo variation (the
    generator is a start, the perturbation varies it)."""

    n_cars: int
    seed: int = 0
    start: float = 15.0
    gap: tuple[float, float] = (15.0, 35.0)
    speed: tuple[float, float] = (6.0, 10.0)
    lanes: tuple[int, ...] | None = None
    preference: Preference = field(default_factory=lambda: Preference.of(*_HIGHWAY_CARS))
    max_speed: float | None = None

    def __post_init__(self) -> None:
        _int("traffic.n_cars", self.n_cars, 1)
        _int("traffic.seed", self.seed, 0)
        object.__setattr__(self, "start", _finite("traffic.start", self.start))
        object.__setattr__(self, "gap", _ordered("traffic.gap", self.gap, positive=True))
        object.__setattr__(self, "speed", _ordered("traffic.speed", self.speed, nonneg=True))
        if self.lanes is not None:
            if isinstance(self.lanes, (str, bytes)) or not isinstance(self.lanes, (list, tuple)) or not self.lanes:
                raise ValueError(f"scenario field 'traffic.lanes' must be a non-empty list of lane indices, "
                                 f"got {self.lanes!r}")
            for lane in self.lanes:
                _int("traffic.lanes", lane, 0)
            if len(set(self.lanes)) != len(self.lanes):
                raise ValueError(f"scenario field 'traffic.lanes' lists a lane twice, got {list(self.lanes)!r}")
            object.__setattr__(self, "lanes", tuple(self.lanes))
        if not isinstance(self.preference, Preference):
            raise ValueError(f"scenario field 'traffic.preference' must be a Preference, got {self.preference!r}")
        if self.max_speed is not None:
            object.__setattr__(self, "max_speed", _finite("traffic.max_speed", self.max_speed, positive=True))
            if self.speed[1] > self.max_speed:
                raise ValueError(f"scenario field 'traffic.speed' must stay within traffic.max_speed = "
                                 f"{self.max_speed:g}, got {list(self.speed)!r}")

    def cars(self, road: RoadSpec) -> tuple[PlayerSpec, ...]:
        """The generated cars on ``road`` (module docstring of :class:`Traffic`)."""
        geometry = Road(road)
        lanes = self.lanes if self.lanes is not None else tuple(range(geometry.n_lanes))
        if max(lanes) >= geometry.n_lanes:
            raise ValueError(f"scenario field 'traffic.lanes' must be lanes < {geometry.n_lanes}, got {list(lanes)!r}")
        rng = np.random.default_rng(self.seed)
        lane_of = rng.permutation(np.resize(np.array(lanes), self.n_cars))
        low, high = self.gap
        drawn = []
        for lane in lanes:
            count = int(np.sum(lane_of == lane))
            if count == 0:
                continue
            xs = self.start + np.cumsum(np.concatenate([[rng.uniform(0.0, high - low)], rng.uniform(low, high, count - 1)]))
            speeds = rng.uniform(*self.speed, count)
            drawn += [(round(float(x), 2), int(lane), round(float(v), 2)) for x, v in zip(xs, speeds)]
        drawn.sort(key=lambda c: (c[0], c[1]))
        cars = []
        for k, (x, lane, v) in enumerate(drawn):
            direction, y = float(geometry.directions[lane]), geometry.lane_centre(lane)
            goal = (geometry.length if direction > 0 else 0.0, y)
            cars.append(PlayerSpec(f"car_{k}", "car", (x, y), (direction * v, 0.0), lane, goal, self.preference,
                                   self.max_speed))
        return tuple(cars)

    def farthest(self, road: RoadSpec) -> float:
        """The largest ``x`` [m] a car can get, whatever the seed: ``start``, the first gap's
        jitter and ``gap[1]`` for every further car of the fullest lane."""
        n_lanes = len(self.lanes) if self.lanes is not None else Road(road).n_lanes
        per_lane = -(-self.n_cars // n_lanes)
        return self.start + (self.gap[1] - self.gap[0]) + (per_lane - 1) * self.gap[1]

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_cars": self.n_cars, "seed": self.seed, "start": self.start, "gap": list(self.gap),
            "speed": list(self.speed),
            **({} if self.lanes is None else {"lanes": list(self.lanes)}),
            "preference": self.preference.to_list(),
            **({} if self.max_speed is None else {"max_speed": self.max_speed}),
        }


@dataclass(frozen=True)
class Scenario:
    """A game of ordered preference on the road (see the module docstring)."""

    name: str
    description: str
    road: RoadSpec
    players: tuple[PlayerSpec, ...]
    dt: float = 0.1
    T_g: int = 80
    collision_radius: float = 2.5
    collision_width: float | None = None
    dynamics: str = "double_integrator"
    dynamics_params: Mapping[str, float] = field(default_factory=dict)
    planner: PlannerDefaults = PlannerDefaults()
    perturbation: Perturbation = Perturbation()
    observation: str = "full"
    action: str = "continuous"
    traffic: Traffic | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"scenario field 'name' must be a non-empty string, got {self.name!r}")
        _finite("dt", self.dt, positive=True)
        _int("T_g", self.T_g, 1)
        _finite("collision_radius", self.collision_radius, nonneg=True)
        if self.collision_width is not None:
            _finite("collision_width", self.collision_width, positive=True)
        if self.dynamics not in MODELS:
            raise ValueError(f"scenario field 'dynamics' must be one of {sorted(MODELS)}, got {self.dynamics!r}")
        if "dt" in self.dynamics_params:
            raise ValueError("scenario field 'dynamics_params' must not set 'dt' (use the top-level 'dt')")
        make_model(self.dynamics, dt=self.dt, **self.dynamics_params)  # validates the parameters
        if not isinstance(self.players, tuple) or len(self.players) < 1:
            raise ValueError(f"scenario field 'players' must be a non-empty tuple, got {self.players!r}")
        names = [p.name for p in self.players]
        if len(set(names)) != len(names):
            raise ValueError(f"scenario field 'players' has duplicate names: {names}")
        n_lanes = 2 if self.road.layout == "two_way" else self.road.n_lanes
        for p in self.players:
            if p.lane >= n_lanes:
                raise ValueError(f"scenario field 'players[{p.name}].lane' must be < {n_lanes}, got {p.lane!r}")
            for obj in p.preference.objectives:
                lane = obj.params.get("lane")
                if lane is not None and lane >= n_lanes:
                    raise ValueError(
                        f"scenario field 'players[{p.name}].preference.{obj.name}.lane' must be < {n_lanes}, got {lane!r}"
                    )
        if self.traffic is not None:
            self._check_traffic(n_lanes)
        if self.planner.order is not None and sorted(self.planner.order) != sorted(names):
            raise ValueError(f"scenario field 'planner.order' must list the players {names} once each, "
                             f"got {list(self.planner.order)}")
        if self.planner.T_l > self.T_g:
            raise ValueError(f"scenario field 'planner.T_l' must be <= T_g = {self.T_g}, got {self.planner.T_l!r}")
        if self.observation not in OBSERVATION_TYPES:
            raise ValueError(f"scenario field 'observation' must be one of {sorted(OBSERVATION_TYPES)}, "
                             f"got {self.observation!r}")
        if self.action not in ACTION_TYPES:
            raise ValueError(f"scenario field 'action' must be one of {sorted(ACTION_TYPES)}, got {self.action!r}")
        object.__setattr__(self, "dynamics_params", dict(self.dynamics_params))

    def _check_traffic(self, n_lanes: int) -> None:
        """The generated cars are the last players, fit on the road and, whatever the seed,
        overlap no other vehicle at the start of any Monte Carlo variation."""
        traffic = self.traffic
        if not isinstance(traffic, Traffic):
            raise ValueError(f"scenario field 'traffic' must be a Traffic or None, got {traffic!r}")
        n = traffic.n_cars
        if len(self.players) < n or self.players[len(self.players) - n:] != traffic.cars(self.road):
            raise ValueError(f"scenario field 'players': the last {n} players must be the cars 'traffic' generates "
                             f"(Scenario.with_traffic builds them; traffic=None keeps edited cars)")
        lanes = traffic.lanes if traffic.lanes is not None else tuple(range(n_lanes))
        farthest = traffic.farthest(self.road)
        if farthest > self.road.length:
            raise ValueError(f"scenario field 'traffic.n_cars' = {traffic.n_cars} does not fit on the "
                             f"{self.road.length:g} m road: cars may reach x = {farthest:g} m (start {traffic.start:g} m, "
                             f"gap up to {traffic.gap[1]:g} m, {len(lanes)} lane(s))")
        road, (dpx, dpy) = self.make_road(), self.perturbation.position
        if self._may_overlap(traffic.gap[0] - 2 * dpx, 0.0):
            raise ValueError(f"scenario field 'traffic.gap' must start above the collision length "
                             f"{self.collision_radius:g} m plus twice the perturbation {dpx:g} m, got {list(traffic.gap)!r}")
        centres = [road.lane_centre(lane) for lane in lanes]
        for i, a in enumerate(lanes):
            for b, cb in zip(lanes[i + 1:], centres[i + 1:]):
                if self._may_overlap(0.0, abs(centres[i] - cb) - 2 * dpy):
                    raise ValueError(f"scenario field 'traffic.lanes': cars in lanes {a} and {b} may overlap side by "
                                     f"side (lanes {abs(centres[i] - cb):g} m apart), got {list(lanes)!r}")
        for p in self.players[: len(self.players) - n]:
            for lane, centre in zip(lanes, centres):
                dx = max(traffic.start - p.position[0], p.position[0] - farthest, 0.0) - 2 * dpx
                if self._may_overlap(dx, abs(p.position[1] - centre) - 2 * dpy):
                    raise ValueError(f"scenario field 'traffic.start' = {traffic.start:g}: cars in lane {lane} may "
                                     f"start on players[{p.name}] at {p.position}")

    def _may_overlap(self, dx: float, dy: float) -> bool:
        """Whether two centres at least ``dx`` apart along the road and ``dy`` across (negative:
        zero) can be in a collision (the environment's test)."""
        return colliding([(0.0, 0.0), (max(dx, 0.0), max(dy, 0.0))], self.collision_radius, self.collision_width)[0]

    def with_traffic(self, traffic: Traffic | None = None, **changes: Any) -> "Scenario":
        """This scenario with its generated cars replaced by those of ``traffic`` (None: its own
        :class:`Traffic`) with ``changes`` to its fields, e.g. ``with_traffic(n_cars=8, seed=3)``."""
        base = traffic if traffic is not None else self.traffic
        if base is None:
            raise ValueError(f"scenario {self.name!r} has no traffic; pass a Traffic")
        try:
            new = replace(base, **changes)
        except TypeError as err:
            raise ValueError(f"unknown traffic field in {sorted(changes)}: {err}") from err
        explicit = self.players[: len(self.players) - self.traffic.n_cars] if self.traffic is not None else self.players
        return replace(self, players=explicit + new.cars(self.road), traffic=new)

    # -- derived objects -------------------------------------------------------------------

    @property
    def agents(self) -> list[str]:
        return [p.name for p in self.players]

    def player(self, name: str) -> PlayerSpec:
        for p in self.players:
            if p.name == name:
                return p
        raise ValueError(f"unknown agent {name!r}; scenario {self.name!r} has {self.agents}")

    def collision_shape(self, margin: float = 0.0, lateral_margin: float | None = None) -> tuple[float, float | None]:
        """The collision ellipse's semi-axes ``(radius, width)`` [m] (``width`` None: a disc),
        widened by ``margin`` along the road and ``lateral_margin`` across it [m] (None: ``margin``;
        what a planner keeps beyond the environment's test). A disc stays a disc: ``margin``."""
        if self.collision_width is None:
            return self.collision_radius + margin, None
        across = margin if lateral_margin is None else lateral_margin
        return self.collision_radius + margin, self.collision_width + across

    def make_model(self) -> Model:
        return make_model(self.dynamics, dt=self.dt, **self.dynamics_params)

    def make_road(self) -> Road:
        return Road(self.road)

    def contexts(self, model: Model | None = None, road: Road | None = None) -> dict[str, Context]:
        """Per-player objective contexts, sharing one model and one road."""
        model = model or self.make_model()
        road = road or self.make_road()
        return {p.name: Context(model, road, p.lane, p.goal, p.max_speed) for p in self.players}

    def initial_states(self, model: Model | None = None) -> np.ndarray:
        """Initial joint state, shape ``(N, n)`` in player order."""
        model = model or self.make_model()
        return np.array([model.state_from_velocity(*p.position, *p.velocity) for p in self.players])

    def initial_state_box(self, model: Model | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``(low, high)``, each ``(N, n)`` in player order, of every initial state that
        :meth:`sample` can give (the exact initial states lie inside)."""
        model = model or self.make_model()
        road = self.make_road()
        dpx, dpy = self.perturbation.position
        lows, highs = [], []
        for p in self.players:
            dv = float(road.directions[p.lane]) * self.perturbation.speed
            corners = np.array([model.state_from_velocity(p.position[0] + sx * dpx, p.position[1] + sy * dpy,
                                                          p.velocity[0] + sv * dv, p.velocity[1])
                                for sx in (-1, 1) for sy in (-1, 1) for sv in (-1, 0, 1)])
            lows.append(corners.min(axis=0))
            highs.append(corners.max(axis=0))
        return np.array(lows), np.array(highs)

    def sample(self, rng: np.random.Generator) -> "Scenario":
        """A Monte Carlo variation: positions and speeds perturbed uniformly within the
        half-widths of ``perturbation``; everything else unchanged, but for ``traffic``: the
        variation's cars are no longer the generator's, so it lists them as players."""
        px, py, vx, vy = self.varied_starts(self.sample_shifts(rng))
        players = tuple(replace(p, position=(float(px[i]), float(py[i])), velocity=(float(vx[i]), float(vy[i])))
                        for i, p in enumerate(self.players))
        return replace(self, players=players, traffic=None)

    def sample_shifts(self, rng: np.random.Generator) -> np.ndarray:
        """The random draw of one variation: ``(N, 3)`` uniform in ``[-1, 1]``, per player (in
        order) the shifts of its position ``(x, y)`` and of its speed, in units of the
        half-widths of ``perturbation``."""
        return rng.uniform(-1.0, 1.0, size=(len(self.players), 3))

    def varied_starts(self, shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The initial positions and velocities ``(px, py, vx, vy)`` [m, m/s] of the variation
        with ``shifts`` ``(..., N, 3)`` (:meth:`sample_shifts`; leading axes: several variations
        at once), each of shape ``(..., N)``: the speed shift is along each player's lane
        direction."""
        position = np.array([p.position for p in self.players])
        velocity = np.array([p.velocity for p in self.players])
        road = self.make_road()
        direction = np.array([float(road.directions[p.lane]) for p in self.players])
        dpx, dpy = self.perturbation.position
        px = position[:, 0] + dpx * shifts[..., 0]
        py = position[:, 1] + dpy * shifts[..., 1]
        vx = velocity[:, 0] + direction * self.perturbation.speed * shifts[..., 2]
        return px, py, vx, np.broadcast_to(velocity[:, 1], px.shape)

    # -- serialisation ---------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "dt": self.dt,
            "T_g": self.T_g,
            "collision_radius": self.collision_radius,
            **({} if self.collision_width is None else {"collision_width": self.collision_width}),
            "dynamics": self.dynamics,
            "dynamics_params": dict(self.dynamics_params),
            "road": {
                "layout": self.road.layout,
                "length": self.road.length,
                "lane_width": self.road.lane_width,
                "n_lanes": self.road.n_lanes,
                "verge": self.road.verge,
                **({"pavement": self.road.pavement} if self.road.pavement else {}),
            },
            "planner": {"T": self.planner.T, "T_l": self.planner.T_l,
                        **({} if self.planner.order is None else {"order": list(self.planner.order)}),
                        **({} if self.planner.first_prediction == "null"
                           else {"first_prediction": self.planner.first_prediction}),
                        **({} if self.planner.contingency == CONTINGENCY
                           else {"contingency": list(self.planner.contingency)})},
            "perturbation": {"position": list(self.perturbation.position), "speed": self.perturbation.speed},
            # the interface defaults, written only when not the environment's defaults
            **({} if self.observation == "full" else {"observation": self.observation}),
            **({} if self.action == "continuous" else {"action": self.action}),
            # generated cars are written as their generator, the other players one by one
            **({} if self.traffic is None else {"traffic": self.traffic.to_dict()}),
            "players": [
                {
                    "name": p.name,
                    "role": p.role,
                    "position": list(p.position),
                    "velocity": list(p.velocity),
                    "lane": p.lane,
                    "goal": list(p.goal),
                    "preference": p.preference.to_list(),
                    **({} if p.max_speed is None else {"max_speed": p.max_speed}),
                }
                for p in self.players[: len(self.players) - (self.traffic.n_cars if self.traffic else 0)]
            ],
        }

    def to_toml(self) -> str:
        """The scenario as TOML text that :func:`load_scenario` reads back."""
        import tomli_w

        return f"# goop scenario {self.name!r}\n" + tomli_w.dumps(self.to_dict(), multiline_strings=False)


_TOP_KEYS = {"name", "description", "dt", "T_g", "collision_radius", "collision_width", "dynamics", "dynamics_params", "road",
             "planner", "perturbation", "players", "observation", "action", "traffic"}
_PLAYER_KEYS = {"name", "role", "position", "velocity", "lane", "goal", "preference", "max_speed"}
_REQUIRED_PLAYER_KEYS = _PLAYER_KEYS - {"max_speed"}
_TRAFFIC_KEYS = {"n_cars", "seed", "start", "gap", "speed", "lanes", "preference", "max_speed"}


def _table(where: str, value: Any, keys: set[str]) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"scenario field {where!r} must be a table, got {value!r}")
    unknown = set(value) - keys
    if unknown:
        raise ValueError(f"unknown scenario field(s) {sorted(unknown)} in {where!r}; expected {sorted(keys)}")
    return dict(value)


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Build and validate a scenario from a mapping laid out like :meth:`Scenario.to_dict`."""
    data = _table("scenario", data, _TOP_KEYS)
    for required in ("name", "road", "players"):
        if required not in data:
            raise ValueError(f"scenario field {required!r} is missing")
    road = RoadSpec(**_table("road", data["road"], {"layout", "length", "lane_width", "n_lanes", "verge", "pavement"}))
    if not isinstance(data["players"], list):
        raise ValueError(f"scenario field 'players' must be a list of tables, got {data['players']!r}")
    players = []
    for i, raw in enumerate(data["players"]):
        p = _table(f"players[{i}]", raw, _PLAYER_KEYS)
        missing = _REQUIRED_PLAYER_KEYS - set(p)
        if missing:
            raise ValueError(f"scenario field(s) {sorted(missing)} missing in 'players[{i}]'")
        if not isinstance(p["preference"], list):
            raise ValueError(f"scenario field 'players[{i}].preference' must be a list, got {p['preference']!r}")
        p["preference"] = Preference.of(*p["preference"])
        players.append(PlayerSpec(**p))
    kwargs: dict[str, Any] = {k: data[k] for k in ("dt", "T_g", "collision_radius", "collision_width", "dynamics",
                                                   "observation", "action")
                              if k in data}
    if "dynamics_params" in data:
        kwargs["dynamics_params"] = _table("dynamics_params", data["dynamics_params"], set(data["dynamics_params"]))
    if "planner" in data:
        kwargs["planner"] = PlannerDefaults(**_table("planner", data["planner"], {"T", "T_l", "order", "first_prediction",
                                                                                  "contingency"}))
    if "perturbation" in data:
        pert = _table("perturbation", data["perturbation"], {"position", "speed"})
        if "position" in pert:
            pert["position"] = tuple(pert["position"]) if isinstance(pert["position"], list) else pert["position"]
        kwargs["perturbation"] = Perturbation(**pert)
    if "traffic" in data:
        traffic = _table("traffic", data["traffic"], _TRAFFIC_KEYS)
        if "n_cars" not in traffic:
            raise ValueError("scenario field 'traffic.n_cars' is missing")
        if "preference" in traffic:
            if not isinstance(traffic["preference"], list):
                raise ValueError(f"scenario field 'traffic.preference' must be a list, got {traffic['preference']!r}")
            traffic["preference"] = Preference.of(*traffic["preference"])
        kwargs["traffic"] = Traffic(**traffic)
        players += kwargs["traffic"].cars(road)
    return Scenario(
        name=data["name"], description=data.get("description", ""), road=road, players=tuple(players), **kwargs
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file; a malformed or invalid file raises ``ValueError``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise ValueError(f"cannot read scenario file {str(path)!r}: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"scenario file {str(path)!r} is not valid TOML: {err}") from err
    try:
        return scenario_from_dict(data)
    except TypeError as err:  # a wrong field inside a nested dataclass
        raise ValueError(f"scenario file {str(path)!r}: {err}") from err


# -- built-in scenarios ----------------------------------------------------------------------

# The paper's qualitative road (Result 1; docs/research-history.md has the six research rounds that
# chose it): a narrow two-way rural road, lanes narrower than a car plus its clearance, so that where
# the ambulance overtakes, three vehicles abreast only just fit between the hard limits and a car
# must choose between leaving its lane (or the road) and braking.
_TWO_WAY = RoadSpec(layout="two_way", length=250.0, lane_width=2.2, n_lanes=2, verge=0.25)
# the city street: the same road, the kerb at the road edge and people on the pavement behind it
_CITY_STREET = replace(_TWO_WAY, verge=0.0, pavement=2.0)
_TWO_LANES = RoadSpec(layout="same_direction", length=250.0, lane_width=4.0, n_lanes=2)


def _two_way(name: str, description: str, ambulance: Preference, cars: Preference, road: RoadSpec = _TWO_WAY,
             contingency: tuple[float, ...] = CONTINGENCY) -> Scenario:
    """The paper's qualitative road: the ambulance behind ``car_0`` in lane 0 (driving +x),
    ``car_1`` coming the other way in lane 1, all three kinematic bicycles (a car can only move
    sideways by driving forwards). ``car_1`` starts 60 m ahead so that it meets the ambulance
    while the ambulance (accelerating to its 14 m/s) overtakes ``car_0`` (cruising at 8 m/s, at
    most 8.5). The collision shape is an ellipse of semi-axes 6 m along the road (a car's length
    and a safety gap) and 2.3 m across it. The cars best-respond first and predict the ambulance
    by its solo plan (they hear its siren). The ambulance's goal is the line 200 m down the road;
    alone at its limits it crosses it in at most 14.5 s of the game's 18 s (3.5 s to spare from
    any start of the Monte Carlo variations); the paper's figure is the first 8 s."""
    w = road.lane_width
    return Scenario(
        name=name,
        description=description,
        road=road,
        players=(
            PlayerSpec("ambulance", "ambulance", (0.0, 0.0), (12.0, 0.0), 0, (200.0, 0.0), ambulance, max_speed=14.0),
            PlayerSpec("car_0", "car", (16.0, 0.0), (8.0, 0.0), 0, (240.0, 0.0), cars, max_speed=8.5),
            PlayerSpec("car_1", "car", (60.0, w), (-8.0, 0.0), 1, (0.0, w), cars, max_speed=8.5),
        ),
        dt=0.1,
        T_g=180,
        collision_radius=6.0,
        collision_width=2.3,
        dynamics="kinematic_bicycle",
        dynamics_params={"accel_max": 4.0},
        planner=PlannerDefaults(T=18, T_l=5, order=("car_0", "car_1", "ambulance"), first_prediction="solo",
                                contingency=contingency),
        perturbation=Perturbation(position=(2.0, 0.25), speed=1.0),
    )


def _overtake(name: str, description: str, ambulance: Preference, cars: Preference) -> Scenario:
    """The efficiency study: the ambulance behind two cars driving side by side in the two
    lanes of a same-direction road. Its goal is the line 240 m down the road; alone at its limits
    it crosses it in at most 9 s of the game's 12.5 s (the Table I study plays its own, shorter
    game length)."""
    return Scenario(
        name=name,
        description=description,
        road=_TWO_LANES,
        players=(
            PlayerSpec("ambulance", "ambulance", (0.0, 2.0), (10.0, 0.0), 0, (240.0, 2.0), ambulance),
            PlayerSpec("car_0", "car", (15.0, 0.0), (7.0, 0.0), 0, (240.0, 0.0), cars),
            PlayerSpec("car_1", "car", (15.0, 4.0), (7.0, 0.0), 1, (240.0, 4.0), cars),
        ),
        dt=0.1,
        T_g=125,
        collision_radius=2.5,
        dynamics="double_integrator",
        dynamics_params={"accel_max": 4.0},
        planner=PlannerDefaults(T=10, T_l=5),
        perturbation=Perturbation(position=(1.0, 0.5), speed=1.0),
    )


def _traffic(base: Scenario, name: str, description: str, traffic: Traffic, road: RoadSpec) -> Scenario:
    """``base``'s ambulance alone on ``road``, with ``traffic``'s cars (the planner's update order
    the players' order: the generated cars do not have ``base``'s names)."""
    alone = replace(base, name=name, description=description, road=road, players=(base.player("ambulance"),),
                    planner=replace(base.planner, order=None))
    return alone.with_traffic(traffic)


_AMBULANCE_SPEED = {"name": "speed_limit", "v_max": 15.0}
_CAR_SPEED = {"name": "speed_limit", "v_max": 8.0}

SCENARIOS: dict[str, Scenario] = {
    "highway": _two_way(
        "highway",
        "Two-way road, highway preferences: cars would rather leave their lane than brake.",
        Preference.of("reach_goal", "stay_on_road"),
        Preference.of(*_HIGHWAY_CARS),
    ),
    "city": _two_way(
        "city",
        "Two-way road, city preferences: nobody leaves the road, cars keep their lane before their speed.",
        Preference.of("stay_on_road", "reach_goal"),
        Preference.of(*_CITY_CARS),
        road=_CITY_STREET,
        contingency=(),
    ),
    "overtake": _overtake(
        "overtake",
        "Same-direction two-lane road, the ambulance overtakes two cars (K = 3).",
        Preference.of("reach_goal", _AMBULANCE_SPEED, "comfort"),
        Preference.of(_CAR_SPEED, "reach_goal", "comfort"),
    ),
    "overtake-k2": _overtake(
        "overtake-k2",
        "Same-direction two-lane road, the ambulance overtakes two cars (K = 2).",
        Preference.of("reach_goal", _AMBULANCE_SPEED),
        Preference.of(_CAR_SPEED, "reach_goal"),
    ),
}
SCENARIOS["highway-traffic"] = _traffic(
    SCENARIOS["highway"], "highway-traffic",
    "Two-way road, highway preferences, the ambulance in traffic: 6 cars from the seeded traffic generator, both "
    "directions, on a road of 3.5 m lanes (two cars pass each other without leaving their lanes).",
    Traffic(n_cars=6, seed=0, start=15.0, gap=(15.0, 35.0), speed=(6.0, 10.0), preference=Preference.of(*_HIGHWAY_CARS)),
    RoadSpec(layout="two_way", length=250.0, lane_width=3.5, n_lanes=2, verge=0.5),
)

SCENARIOS["highway-wide"] = _two_way(
    "highway-wide",
    "Two-way road, highway preferences, room to pass: the paper's game (its three players, preferences and start) on "
    "a road of 3.0 m lanes and a 0.5 m verge.",
    Preference.of("reach_goal", "stay_on_road"),
    Preference.of(*_HIGHWAY_CARS),
    road=RoadSpec(layout="two_way", length=250.0, lane_width=3.0, n_lanes=2, verge=0.5),
)
SCENARIOS["highway-dense"] = _traffic(
    SCENARIOS["highway"], "highway-dense",
    "Two-way road, highway preferences, the ambulance in dense traffic: 10 cars from the seeded traffic generator, "
    "both directions, on a road of 3.5 m lanes.",
    Traffic(n_cars=10, seed=0, start=15.0, gap=(15.0, 35.0), speed=(6.0, 10.0),
            preference=Preference.of(*_HIGHWAY_CARS)),  # fits: the cars start at most 175 m down the road
    RoadSpec(layout="two_way", length=250.0, lane_width=3.5, n_lanes=2, verge=0.5),
)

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
