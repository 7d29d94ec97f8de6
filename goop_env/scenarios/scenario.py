"""The :class:`Scenario`: a whole game, its checks across fields, the objects it builds (model,
road, contexts, initial states) and its Monte Carlo variations (:meth:`Scenario.sample`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from goop_env.actions import ACTION_TYPES
from goop_env.dynamics import MODELS, Model, make_model
from goop_env.observations import OBSERVATION_TYPES
from goop_env.preferences import Context, colliding
from goop_env.road import Road, RoadSpec
from goop_env.scenarios.schema import CONTINGENCY, Perturbation, PlannerDefaults, PlayerSpec, _finite, _int
from goop_env.scenarios.traffic import Traffic

__all__ = ["Scenario", "game_differences"]

# the fields of Scenario.to_dict() that are not the game a policy plays: its description, and the
# settings a planner starts from (horizon, order, contingency, hypotheses)
NOT_THE_GAME = ("description", "planner")


def game_differences(recorded: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """The fields (sorted) in which two scenarios' ``to_dict()`` differ as games: every field but
    :data:`NOT_THE_GAME` (a model trained on ``recorded`` learned another game where this is not
    empty)."""
    return sorted(k for k in set(recorded) | set(current) if k not in NOT_THE_GAME and recorded.get(k) != current.get(k))

@dataclass(frozen=True)
class Scenario:
    """A game of ordered preference on the road (see :mod:`goop_env.scenarios`)."""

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
                           else {"contingency": list(self.planner.contingency)}),
                        **({} if self.planner.hypotheses == ("keep",)
                           else {"hypotheses": list(self.planner.hypotheses)}),
                        **({} if self.planner.T_mixed is None else {"T_mixed": self.planner.T_mixed})},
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
