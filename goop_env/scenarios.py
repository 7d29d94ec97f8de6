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
efficiency study, K = 3) and ``overtake-k2`` (K = 2).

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
from goop_env.preferences import Context, Preference
from goop_env.road import Road, RoadSpec

__all__ = [
    "Perturbation",
    "PlannerDefaults",
    "PlayerSpec",
    "Scenario",
    "SCENARIOS",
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


@dataclass(frozen=True)
class PlannerDefaults:
    """The planner settings a scenario's users start from: horizon ``T`` and turn length ``T_l``
    (both in steps, ``1 <= T_l <= T``) and the IBR update ``order`` (the players, each once, in
    the order they best-respond; None: the players' order). The order decides which equilibrium
    IBR over time finds when several exist."""

    T: int = 15
    T_l: int = 5
    order: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        _int("planner.T", self.T, 1)
        _int("planner.T_l", self.T_l, 1)
        if self.T_l > self.T:
            raise ValueError(f"scenario field 'planner.T_l' must be <= planner.T = {self.T}, got {self.T_l!r}")
        if self.order is not None:
            if isinstance(self.order, str) or not all(isinstance(a, str) for a in self.order):
                raise ValueError(f"scenario field 'planner.order' must be a list of player names, got {self.order!r}")
            object.__setattr__(self, "order", tuple(self.order))


@dataclass(frozen=True)
class Perturbation:
    """Half-widths of the uniform Monte Carlo perturbation: ``position`` (dx, dy) [m] and
    ``speed`` [m/s] (added along each player's lane direction)."""

    position: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _pair("perturbation.position", self.position, nonneg=True))
        object.__setattr__(self, "speed", _finite("perturbation.speed", self.speed, nonneg=True))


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

    # -- derived objects -------------------------------------------------------------------

    @property
    def agents(self) -> list[str]:
        return [p.name for p in self.players]

    def player(self, name: str) -> PlayerSpec:
        for p in self.players:
            if p.name == name:
                return p
        raise ValueError(f"unknown agent {name!r}; scenario {self.name!r} has {self.agents}")

    def collision_shape(self, margin: float = 0.0) -> tuple[float, float | None]:
        """The collision ellipse's semi-axes ``(radius, width)`` [m] (``width`` None: a disc),
        both widened by ``margin`` [m] (what a planner keeps beyond the environment's test)."""
        width = None if self.collision_width is None else self.collision_width + margin
        return self.collision_radius + margin, width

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
        half-widths of ``perturbation``; everything else unchanged."""
        px, py, vx, vy = self.varied_starts(self.sample_shifts(rng))
        players = tuple(replace(p, position=(float(px[i]), float(py[i])), velocity=(float(vx[i]), float(vy[i])))
                        for i, p in enumerate(self.players))
        return replace(self, players=players)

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
            },
            "planner": {"T": self.planner.T, "T_l": self.planner.T_l,
                        **({} if self.planner.order is None else {"order": list(self.planner.order)})},
            "perturbation": {"position": list(self.perturbation.position), "speed": self.perturbation.speed},
            # the interface defaults, written only when not the environment's defaults
            **({} if self.observation == "full" else {"observation": self.observation}),
            **({} if self.action == "continuous" else {"action": self.action}),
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
                for p in self.players
            ],
        }

    def to_toml(self) -> str:
        """The scenario as TOML text that :func:`load_scenario` reads back."""
        import tomli_w

        return f"# goop scenario {self.name!r}\n" + tomli_w.dumps(self.to_dict(), multiline_strings=False)


_TOP_KEYS = {"name", "description", "dt", "T_g", "collision_radius", "collision_width", "dynamics", "dynamics_params", "road",
             "planner", "perturbation", "players", "observation", "action"}
_PLAYER_KEYS = {"name", "role", "position", "velocity", "lane", "goal", "preference", "max_speed"}
_REQUIRED_PLAYER_KEYS = _PLAYER_KEYS - {"max_speed"}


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
    road = RoadSpec(**_table("road", data["road"], {"layout", "length", "lane_width", "n_lanes", "verge"}))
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
        kwargs["planner"] = PlannerDefaults(**_table("planner", data["planner"], {"T", "T_l", "order"}))
    if "perturbation" in data:
        pert = _table("perturbation", data["perturbation"], {"position", "speed"})
        if "position" in pert:
            pert["position"] = tuple(pert["position"]) if isinstance(pert["position"], list) else pert["position"]
        kwargs["perturbation"] = Perturbation(**pert)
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

_TWO_WAY = RoadSpec(layout="two_way", length=250.0, lane_width=4.0, n_lanes=2)
_TWO_LANES = RoadSpec(layout="same_direction", length=250.0, lane_width=4.0, n_lanes=2)


def _two_way(name: str, description: str, ambulance: Preference, cars: Preference) -> Scenario:
    """The paper's qualitative road: the ambulance behind ``car_0`` in lane 0 (driving +x),
    ``car_1`` coming the other way in lane 1. ``car_1`` starts 55 m ahead so that it meets the
    ambulance while the ambulance (accelerating towards its goal) overtakes ``car_0``. The
    ambulance's goal, 200 m down the road, is within reach in the game's 8 s only by speeding up
    (at a constant 12 m/s it covers 96 m), so "goal reached" and "time to goal" tell teams apart."""
    return Scenario(
        name=name,
        description=description,
        road=_TWO_WAY,
        players=(
            PlayerSpec("ambulance", "ambulance", (0.0, 0.0), (12.0, 0.0), 0, (200.0, 0.0), ambulance),
            PlayerSpec("car_0", "car", (18.0, 0.0), (8.0, 0.0), 0, (240.0, 0.0), cars),
            PlayerSpec("car_1", "car", (55.0, 4.0), (-8.0, 0.0), 1, (0.0, 4.0), cars),
        ),
        dt=0.1,
        T_g=80,
        collision_radius=2.5,
        dynamics="double_integrator",
        dynamics_params={"accel_max": 4.0},
        planner=PlannerDefaults(T=15, T_l=5),
        perturbation=Perturbation(position=(2.0, 0.25), speed=1.0),
    )


def _overtake(name: str, description: str, ambulance: Preference, cars: Preference) -> Scenario:
    """The efficiency study: the ambulance behind two cars driving side by side in the two
    lanes of a same-direction road."""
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
        T_g=50,
        collision_radius=2.5,
        dynamics="double_integrator",
        dynamics_params={"accel_max": 4.0},
        planner=PlannerDefaults(T=10, T_l=5),
        perturbation=Perturbation(position=(1.0, 0.5), speed=1.0),
    )


_AMBULANCE_SPEED = {"name": "speed_limit", "v_max": 15.0}
_CAR_SPEED = {"name": "speed_limit", "v_max": 8.0}
# the cars of the two-way road cruise: their goal counts as reached anywhere on the road, so
# reach_goal does not drive them to full throttle for the whole game (it stays their last level)
_CRUISING_GOAL = {"name": "reach_goal", "tolerance": 250.0}

SCENARIOS: dict[str, Scenario] = {
    "highway": _two_way(
        "highway",
        "Two-way road, highway preferences: cars would rather leave their lane than brake.",
        Preference.of("reach_goal", "stay_on_road"),
        Preference.of("not_brake", "stay_in_lane", _CRUISING_GOAL),
    ),
    "city": _two_way(
        "city",
        "Two-way road, city preferences: nobody leaves the road, cars keep their lane before their speed.",
        Preference.of("stay_on_road", "reach_goal"),
        Preference.of("stay_in_lane", "not_brake", _CRUISING_GOAL),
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


def get_scenario(name: str) -> Scenario:
    """A built-in scenario by name."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {sorted(SCENARIOS)}")
    return SCENARIOS[name]
