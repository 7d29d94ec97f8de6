"""Scripted drivers: constant velocity, lane keeping at a target speed, and a yielding driver.

Policy names (kind ``scripted``): ``scripted:constant``, ``scripted:lane`` (the default for a bare
``scripted``) and ``scripted:yield``. They work with either dynamics model: the desired
longitudinal acceleration and lateral correction are turned into the model's controls.

The game is one of complete information: a driver reads the exact joint state from the
environment it was built with (``env.joint_state()``), whatever the observation type, and
returns its control in the environment's action type (``env.action_type.from_control``: the
control itself for continuous actions, mapped to ``[-1, 1]`` for unit actions, the nearest
meta-action for discrete ones).

- ``constant``: zero control (the double integrator keeps its velocity; the bicycle its speed
  and heading).
- ``lane``: keeps the centre of its own lane (PD on the lateral offset) at ``target_speed``
  [m/s] (default: its initial speed), and slows down behind a vehicle ahead in its lane to keep
  a gap (centre to centre) of ``collision_radius + min_gap + headway * speed`` [m], the scenario's
  collision radius along the road plus a clearance; accelerations are clipped to the model's bounds.
  When a vehicle comes towards it within ``meet_distance`` [m] ahead, it keeps to the outer side
  of its lane (``lane_margin`` [m] inside the lane's outer edge) until it has passed: on a narrow
  two-way road two cars at their lane centres would touch.
- ``overtake``: drives like ``lane`` at its top speed (``target_speed``, else the player's
  ``max_speed``, else its initial speed) and passes a slower vehicle ahead in its lane within
  ``pass_distance`` [m] in the adjacent lane on its left (the oncoming lane of a two-way road), on
  that lane's outer side (``lane_margin`` inside its edge), when the lane is clear: every vehicle
  coming the other way in it has gone by (``gone_by`` [m] behind the overtaker) or is far enough
  ahead not to reach its collision radius within ``pass_time`` [s], and no slower vehicle of its
  own direction is there within ``pass_distance``. Behind the vehicle it is about to pass it keeps
  ``pass_gap`` + ``pass_headway`` * speed beyond the collision radius, then pulls out to a metre
  beyond it. It keeps to the passing lane (lateral gain ``pass_lateral_gain``) until the vehicles
  it passes are ``return_gap`` beyond the collision radius behind it, then returns to its lane.
  Once it has started a pass it does not abort it.
- ``yield``: drives like ``lane`` until the ambulance is behind it within ``yield_distance``
  [m] in the same lane (or coming at it head-on in its lane), then pulls over towards the road
  edge (``edge_offset`` [m] from the lane centre, but at most to ``edge_margin`` [m] inside the
  drivable area's hard limit) and slows down to ``yield_speed`` [m/s], braking at most
  ``yield_decel`` [m/s^2] for the ambulance's sake, until the ambulance has passed.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from goop_env.actions import control_as_action
from goop_env.env import measured_state
from goop_env.vector import OthersBuilder

from agents.base import parse_assignments

__all__ = ["ScriptedDriver", "ScriptedLaw", "DriverConfig", "make_scripted", "BEHAVIOURS", "BatchedScriptedDrivers", "batched_scripted",
           "scripted_behaviour"]

BEHAVIOURS = ("constant", "lane", "yield", "overtake")


@dataclass(frozen=True)
class DriverConfig:
    """Gains and thresholds of the scripted drivers (SI units)."""

    target_speed: float | None = None  # [m/s]; None: the initial speed
    speed_gain: float = 1.0  # [1/s]
    lateral_gain: float = 1.0  # [1/s^2]
    lateral_damping: float = 2.0  # [1/s]
    yield_distance: float = 30.0  # [m]
    yield_speed: float = 4.0  # [m/s]
    yield_decel: float = 1.0  # [m/s^2] at most, slowing down to yield_speed (gently: the ambulance is behind)
    edge_offset: float = 2.6  # [m] from the lane centre towards the road edge (onto the shoulder)
    edge_margin: float = 0.3  # [m] the yielding driver keeps inside the drivable area's hard limit
    meet_distance: float = 40.0  # [m] ahead, a vehicle coming towards the driver makes it keep to its outer side
    lane_margin: float = 0.3  # [m] inside the lane's outer edge, where a driver keeps when meeting another
    min_gap: float = 3.5  # [m] kept to the vehicle ahead in the lane beyond the collision radius, plus ``headway`` * speed
    headway: float = 1.0  # [s]
    pass_distance: float = 30.0  # [m] ahead, a slower vehicle in its lane that ``overtake`` passes
    pass_time: float = 6.0  # [s] the time a pass must have before an oncoming vehicle arrives
    gone_by: float = 2.0  # [m] behind the overtaker's centre, an oncoming vehicle has gone by
    return_gap: float = 8.0  # [m] beyond the collision radius behind it, a passed vehicle lets it return
    pass_lateral_gain: float = 3.0  # [1/s^2] towards the passing lane (critically damped)
    pass_gap: float = 1.0  # [m] ``overtake``'s min_gap behind the vehicle it is about to pass
    pass_headway: float = 0.5  # [s] and its headway


class ScriptedLaw:
    """The control law of the scripted driver of ``agent`` in ``game`` (a
    :class:`~goop_env.env.GoopEnv` or a :class:`~goop_env.vector.GoopVectorEnv`; module
    docstring), written once for one game and for B games at once. It reads the vehicles' states
    ``X[j][i]`` (vehicle ``j``, component ``i``): of one game as floats (``x.tolist()`` of the
    joint state ``(N, n)``: what :class:`ScriptedDriver` drives by), then every per-game value is
    a float; of B games as an array ``(N, n, B)`` (:class:`BatchedScriptedDrivers`), then every
    per-game value is an array ``(B,)``."""

    def __init__(self, game: Any, agent: str, behaviour: str = "lane", config: DriverConfig = DriverConfig()):
        if behaviour not in BEHAVIOURS:
            raise ValueError(f"unknown scripted behaviour {behaviour!r} for agent {agent!r}; expected one of {BEHAVIOURS}")
        agents = list(game.possible_agents)
        if agent not in agents:
            raise ValueError(f"unknown agent {agent!r}; expected one of {agents}")
        self.game, self.agent, self.behaviour, self.config = game, agent, behaviour, config
        self.model, self.road = game.model, game.road
        self.index = agents.index(agent)
        players = {p.name: p for p in game.base_scenario.players}
        self.lane = players[agent].lane
        self.direction = float(self.road.directions[self.lane])
        ambulance = next((p.name for p in game.base_scenario.players if p.role == "ambulance"), None)
        self.ambulance = None if ambulance in (None, agent) else agents.index(ambulance)  # its index, if not me
        self._ambulance_direction = None if self.ambulance is None else float(
            self.road.directions[players[ambulance].lane])
        road, lane = self.road, self.lane
        self._meeting_offset = _outer_offset(road, lane, _keep_side(road, config, lane))  # [m] lateral
        self._yielding_offset = _outer_offset(road, lane, _pull_over(road, config, lane))  # [m] lateral
        self.top_speed = players[agent].max_speed  # [m/s] or None
        self.passing_lane = _left_lane(road, lane) if behaviour == "overtake" else None
        self._passing_offset = None  # [m] lateral, in my lane's coordinate: the passing lane's outer side
        if self.passing_lane is not None:
            p = self.passing_lane
            y = road.lane_centre(p) + _outer_offset(road, p, _keep_side(road, config, p)) * road.left_y(p)
            self._passing_offset = (y - road.lane_centre(lane)) * road.left_y(lane)

    def __call__(self, X: Any, target: Any) -> tuple[np.ndarray, Any, Any]:
        """The controls (``(m,)`` of one game, ``(m, B)`` of B games) from the vehicles' states
        ``X`` (class docstring), whether the driver yields and the target speed [m/s] per game.
        ``target``: the target speed so far, NaN in a game that has none yet (it is then
        ``target_speed``, else the speed now)."""
        if self.behaviour == "constant":
            return np.zeros((self.model.control_dim, *np.shape(X)[2:])), False, target
        c, lane, direction = self.config, self.lane, self.direction
        me = X[self.index]
        vx, vy = self.model.velocity(me)
        speed = direction * vx  # along the lane
        start = c.target_speed if c.target_speed is not None else _max(speed, 0.0)
        if self.behaviour == "overtake" and c.target_speed is None and self.top_speed is not None:
            start = self.top_speed
        target = _where(np.isnan(target), start, target)
        meeting = False
        velocity, lane_at = self.model.velocity, self.road.lane_at
        others = []  # (ahead [m], speed along my direction [m/s], lane) of every other vehicle
        for j, other in enumerate(X):
            if j == self.index:
                continue
            ahead = direction * (other[0] - me[0])
            along = direction * velocity(other)[0]  # < 0: it comes towards me
            others.append((ahead, along, lane_at(other[0], other[1])))
            meeting = meeting | ((0.0 < ahead) & (ahead < c.meet_distance) & (along < 0.0))
        gap, lead_speed = _nearest_ahead(others, lane)  # [m] to the nearest vehicle ahead in my lane, its speed
        yielding = self._yielding(X, me)
        target_offset = _where(yielding, self._yielding_offset, _where(meeting, self._meeting_offset, 0.0))
        target_speed = _where(yielding, _min(target, c.yield_speed), target)
        offset = self.road.lateral_offset(me[0], me[1], lane)
        lateral_speed = vy * self.road.left_y(lane)
        lateral_gain, lateral_damping = c.lateral_gain, c.lateral_damping
        radius = self.game.scenario.collision_radius
        if self.passing_lane is not None:
            in_passing_lane = lane_at(me[0], me[1]) == self.passing_lane
            passing = self._passing(speed, target, gap, lead_speed, others, in_passing_lane)
            target_offset = _where(passing, self._passing_offset, target_offset)
            # in the passing lane the gap is to the nearest vehicle ahead there going my way
            p_gap, p_speed = _nearest_ahead(others, self.passing_lane, same_direction=True)
            gap, lead_speed = _where(in_passing_lane, p_gap, gap), _where(in_passing_lane, p_speed, lead_speed)
            lateral_gain = _where(passing, c.pass_lateral_gain, lateral_gain)
            lateral_damping = _where(passing, 2.0 * np.sqrt(c.pass_lateral_gain), lateral_damping)
        a_long = c.speed_gain * (target_speed - speed)
        a_long = _where(target_speed < target, _max(a_long, -c.yield_decel), a_long)  # yielding: brake gently
        desired = radius + c.min_gap + c.headway * _max(speed, 0.0)
        if self.passing_lane is not None:  # pulling out: close up to the radius and a metre, no headway
            desired = _where(passing, radius + 1.0, radius + c.pass_gap + c.pass_headway * _max(speed, 0.0))
        a_long = _where(gap < np.inf, _min(a_long, c.speed_gain * (gap - desired) + (lead_speed - speed)), a_long)
        a_lat = lateral_gain * (target_offset - offset) - lateral_damping * lateral_speed
        return self.model.control_from_acceleration(me, a_long, a_lat, direction), yielding, target

    def _passing(self, speed: Any, target: Any, gap: Any, lead_speed: Any, others: list,
                 in_passing_lane: Any) -> Any:
        """Per game: ``overtake`` heads for (or keeps to) the passing lane (module docstring).
        ``others``: (ahead [m], speed along my direction [m/s], lane) of every other vehicle;
        ``in_passing_lane``: whether its centre is in the passing lane now."""
        c = self.config
        radius = self.game.scenario.collision_radius
        gone_by, passed = -c.gone_by, -(radius + c.return_gap)  # [m] ahead (< 0: behind me)
        wants = (gap < c.pass_distance) & (lead_speed < target - 0.5)
        clear, beside = True, False
        for ahead, along, at in others:
            oncoming = (at == self.passing_lane) & (along < 0.0)
            closing = _max(speed, 0.0) - along  # [m/s] > 0 when oncoming
            clear = clear & np.logical_not(oncoming & (ahead > gone_by) & (ahead < closing * c.pass_time + radius))
            slower = (at == self.passing_lane) & (along >= 0.0) & (along < target - 0.5)
            clear = clear & np.logical_not(slower & (ahead > gone_by) & (ahead < c.pass_distance))
            # a vehicle of my lane not yet gone by: keep passing it
            beside = beside | ((at == self.lane) & (ahead > passed) & (ahead < c.pass_distance) & (along < target - 0.5))
        return (wants & clear & np.logical_not(in_passing_lane)) | (in_passing_lane & beside)

    def _yielding(self, X: Any, me: Any) -> Any:
        """Per game: a yielding driver with the ambulance behind it within ``yield_distance`` in
        its lane, or coming at it head-on in its lane within that distance."""
        if self.behaviour != "yield" or self.ambulance is None:
            return False
        amb = X[self.ambulance]
        ahead = self.direction * (me[0] - amb[0])  # > 0: the ambulance is behind me
        same_lane = self.road.lane_at(amb[0], amb[1]) == self.lane
        if self._ambulance_direction == self.direction:
            return same_lane & (0.0 < ahead) & (ahead < self.config.yield_distance)
        return same_lane & (-self.config.yield_distance < ahead) & (ahead < 0.0)


class ScriptedDriver:
    """One scripted agent of ``env`` with behaviour ``constant``, ``lane`` or ``yield``: its
    :class:`ScriptedLaw` on one game."""

    def __init__(self, env: Any, agent: str, behaviour: str = "lane", config: DriverConfig = DriverConfig()):
        self.law = ScriptedLaw(env, agent, behaviour, config)
        self.env, self.agent, self.behaviour, self.config = env, agent, behaviour, config
        self.agents = list(env.possible_agents)
        self._target = np.nan  # [m/s] the target speed, NaN until the first step
        self.yielding_steps = 0

    def reset(self, seed: int | None = None) -> None:
        self._target = np.nan
        self.yielding_steps = 0

    def act(self, observation: np.ndarray) -> Any:
        """The action for this step, in the environment's action type (module docstring)."""
        model = self.env.model
        x, _ = measured_state(self.env, observation, self.agent, self.agents, model.state_dim, self.env.dt)
        u, yielding, self._target = self.law(x.tolist(), self._target)
        self.yielding_steps += int(yielding)
        return control_as_action(self.env, self.agent, u)

    def stats(self) -> dict[str, Any]:
        return {"behaviour": self.behaviour, "yielding_steps": self.yielding_steps}


def make_scripted(env: Any, agents: list[str], option: str | None = None, **options: Any) -> dict[str, ScriptedDriver]:
    """Policy kind ``scripted``: ``option`` is the behaviour (default ``lane``); keyword options
    are :class:`DriverConfig` fields."""
    config = DriverConfig(**options)  # an unknown field is a TypeError naming it
    return {a: ScriptedDriver(env, a, option or "lane", config) for a in agents}


make_scripted.options = frozenset(f.name for f in fields(DriverConfig))


class BatchedScriptedDrivers:
    """The scripted drivers of ``agents`` in the B games of a
    :class:`~goop_env.vector.GoopVectorEnv` at once: each agent's :class:`ScriptedLaw` (same
    behaviours, same :class:`DriverConfig` as :class:`ScriptedDriver`) on arrays ``(B,)``.

    ``drivers(game)`` returns ``{agent: (B, ...) actions}`` in the game's action type from its
    joint states ``game.X``; ``reset(mask)`` starts a new episode in the games ``mask`` (the
    target speed is then taken again from the next state, as a reset :class:`ScriptedDriver`
    does). What :class:`~goop_env.vector.GoopLearnerVecEnv` takes as ``others``. ``behaviour``
    is one behaviour for every agent or one per agent."""

    def __init__(self, game: Any, agents: list[str], behaviour: str | list[str] = "lane",
                 config: DriverConfig = DriverConfig()):
        behaviours = [behaviour] * len(agents) if isinstance(behaviour, str) else list(behaviour)
        if len(behaviours) != len(agents):
            raise ValueError(f"{len(behaviours)} scripted behaviours for {len(agents)} agents {agents}")
        self.laws = [ScriptedLaw(game, agent, b, config) for agent, b in zip(agents, behaviours)]
        self.game, self.agents, self.behaviours, self.config = game, list(agents), behaviours, config
        self._target = np.full((len(agents), game.num_envs), np.nan)
        self.yielding_steps = np.zeros((len(agents), game.num_envs), dtype=int)

    def reset(self, mask: np.ndarray | None = None) -> None:
        mask = slice(None) if mask is None else mask
        self._target[:, mask] = np.nan
        self.yielding_steps[:, mask] = 0

    def __call__(self, game: Any) -> dict[str, Any]:
        vehicles, controls = game.X.transpose(1, 0, 2), []  # (N, n, B)
        for k, law in enumerate(self.laws):
            u, yielding, self._target[k] = law(vehicles, self._target[k])
            self.yielding_steps[k] += yielding
            controls.append(u)
        return game.action_type.from_control_batch(game, game.X, self.agents, np.stack(controls, axis=1))


def scripted_behaviour(policy: str) -> str | None:
    """The behaviour a policy name of kind ``scripted`` asks for (``"scripted:yield"`` ->
    ``"yield"``, a bare ``"scripted"`` -> ``"lane"``), None for a policy of another kind. The
    behaviour is not checked here (:class:`ScriptedLaw` does)."""
    kind, _, behaviour = policy.partition(":")
    return (behaviour or "lane") if kind == "scripted" else None


def batched_scripted(learner: str, assignments: str | None = None, **options: Any) -> OthersBuilder:
    """The builder of the :class:`BatchedScriptedDrivers` of every agent but ``learner`` (the
    batched builder of policy kind ``scripted``, :class:`agents.base.PolicyKind`):
    ``assignments`` gives each its behaviour, as a bare behaviour for all (``"yield"``, default
    ``lane``) or as policy assignments of kind ``scripted`` (``"all=scripted:yield"``,
    ``"car_0=scripted:yield,car_1=scripted:lane"``, :func:`agents.base.parse_assignments`);
    ``options`` are :class:`DriverConfig` fields. What
    :class:`~goop_env.vector.GoopLearnerVecEnv` takes as ``others``."""
    config = DriverConfig(**options)
    text = assignments or "lane"
    if "=" not in text:
        text = f"all=scripted:{text}"

    def build(game: Any) -> BatchedScriptedDrivers:
        agents = [a for a in game.possible_agents if a != learner]
        policies = parse_assignments(text, agents)
        behaviours = []
        for agent in agents:
            behaviour = scripted_behaviour(policies[agent])
            if behaviour is None:
                raise ValueError(f"policy {policies[agent]!r} for agent {agent!r} is not scripted; batched drivers are")
            behaviours.append(behaviour)
        return BatchedScriptedDrivers(game, agents, behaviours, config)

    return OthersBuilder(build)


def _nearest_ahead(others: list, lane: int, same_direction: bool = False) -> tuple[Any, Any]:
    """The gap [m] to the nearest of ``others`` (ahead [m], speed along my direction [m/s], lane)
    ahead of me in ``lane`` (with ``same_direction``: only those driving my way) and its speed;
    ``inf`` and 0 where there is none. Ties: the first."""
    gap, speed = np.inf, 0.0
    for ahead, along, at in others:
        nearer = (0.0 < ahead) & (ahead < gap) & (at == lane)
        if same_direction:
            nearer = nearer & (along > 0.0)
        gap, speed = _where(nearer, ahead, gap), _where(nearer, along, speed)
    return gap, speed


def _left_lane(road: Any, lane: int) -> int | None:
    """The lane next to ``lane`` on its left in its direction of travel (either direction), or None."""
    centre = road.lane_centre(lane) + road.left_y(lane) * float(road.widths[lane])
    nearest = int(np.argmin(np.abs(road.centres_y - centre)))
    return nearest if nearest != lane and abs(road.lane_centre(nearest) - centre) < 0.5 * float(road.widths[lane]) else None


def _keep_side(road: Any, config: DriverConfig, lane: int) -> float:
    """How far [m] from ``lane``'s centre a driver keeps when meeting another: ``lane_margin``
    inside the lane's edge (0 when the lane is narrower than twice the margin)."""
    return max(float(road.widths[lane]) / 2 - config.lane_margin, 0.0)


def _pull_over(road: Any, config: DriverConfig, lane: int) -> float:
    """How far [m] from ``lane``'s centre the yielding driver pulls over: ``edge_offset``, at
    most ``edge_margin`` inside the hard limit on the lane's road-edge side."""
    low, high = road.lateral_limits()
    centre = road.lane_centre(lane)
    room = centre - low if _edge_side(road, lane) < 0 else high - centre
    return max(min(config.edge_offset, room - config.edge_margin), 0.0)


def _edge_side(road: Any, lane: int) -> float:
    """-1 if ``lane``'s nearest road edge is at lower y, +1 if at higher y."""
    centre = road.lane_centre(lane)
    return -1.0 if centre - road.y_min <= road.y_max - centre else 1.0


def _outer_offset(road: Any, lane: int, distance: float) -> float:
    """Target lateral offset (in ``lane``'s lateral coordinate) of ``distance`` metres from the
    lane centre towards the nearest road edge."""
    return _edge_side(road, lane) * distance * road.left_y(lane)


def _where(condition: Any, a: Any, b: Any) -> Any:
    """``a`` where ``condition`` holds, else ``b``: per game on arrays, else a float's choice."""
    return np.where(condition, a, b) if isinstance(condition, np.ndarray) else (a if condition else b)


def _min(a: Any, b: Any) -> Any:
    return np.minimum(a, b) if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) else min(a, b)


def _max(a: Any, b: Any) -> Any:
    return np.maximum(a, b) if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) else max(a, b)
