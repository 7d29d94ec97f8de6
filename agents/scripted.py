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

__all__ = ["ScriptedDriver", "DriverConfig", "make_scripted", "BEHAVIOURS", "BatchedScriptedDrivers", "batched_scripted"]

BEHAVIOURS = ("constant", "lane", "yield")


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


class ScriptedDriver:
    """One scripted agent of ``env`` with behaviour ``constant``, ``lane`` or ``yield``."""

    def __init__(self, env: Any, agent: str, behaviour: str = "lane", config: DriverConfig = DriverConfig()):
        if behaviour not in BEHAVIOURS:
            raise ValueError(f"unknown scripted behaviour {behaviour!r} for agent {agent!r}; expected one of {BEHAVIOURS}")
        if agent not in env.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; expected one of {env.possible_agents}")
        self.env, self.agent, self.behaviour, self.config = env, agent, behaviour, config
        self.agents = list(env.possible_agents)
        self.index = self.agents.index(agent)
        self.model = env.model
        self.road = env.road
        self.ambulance = next((p.name for p in env.base_scenario.players if p.role == "ambulance"), None)
        self._target_speed: float | None = None
        self.yielding_steps = 0

    def reset(self, seed: int | None = None) -> None:
        self._target_speed = None
        self.yielding_steps = 0

    def act(self, observation: np.ndarray) -> Any:
        """The action for this step, in the environment's action type (module docstring)."""
        if self.behaviour == "constant":
            return control_as_action(self.env, self.agent, np.zeros(self.model.control_dim))
        x, _ = measured_state(self.env, observation, self.agent, self.agents, self.model.state_dim, self.env.dt)
        me = x[self.index]
        lane = self.env.scenario.player(self.agent).lane
        direction = float(self.road.directions[lane])
        vx, vy = (float(v) for v in self.model.velocity(me))
        speed = direction * vx  # along the lane
        if self._target_speed is None:
            self._target_speed = self.config.target_speed if self.config.target_speed is not None else max(speed, 0.0)
        target_speed = self._target_speed
        meeting = self._meeting(x, me, direction)
        target_offset = _outer_offset(self.road, lane, _keep_side(self.road, self.config, lane)) if meeting else 0.0
        if self.behaviour == "yield" and self._ambulance_close(x, me, lane, direction):
            self.yielding_steps += 1
            target_speed = min(target_speed, self.config.yield_speed)
            target_offset = _outer_offset(self.road, lane, _pull_over(self.road, self.config, lane))
        offset = float(self.road.lateral_offset(me[0], me[1], lane))
        lateral_speed = vy * self.road.left_y(lane)
        c = self.config
        a_long = c.speed_gain * (target_speed - speed)
        if self.behaviour == "yield" and target_speed < self._target_speed:  # yielding: brake gently
            a_long = max(a_long, -c.yield_decel)
        gap, lead_speed = self._leader(x, me, lane, direction)
        if gap is not None:
            desired = self.env.scenario.collision_radius + c.min_gap + c.headway * max(speed, 0.0)
            a_long = min(a_long, c.speed_gain * (gap - desired) + (lead_speed - speed))
        a_lat = c.lateral_gain * (target_offset - offset) - c.lateral_damping * lateral_speed
        u = self.model.control_from_acceleration(me, a_long, a_lat, direction)
        return control_as_action(self.env, self.agent, u)

    def stats(self) -> dict[str, Any]:
        return {"behaviour": self.behaviour, "yielding_steps": self.yielding_steps}

    # -- helpers ----------------------------------------------------------------------------

    def _ambulance_close(self, x: np.ndarray, me: np.ndarray, lane: int, direction: float) -> bool:
        if self.ambulance is None or self.ambulance == self.agent:
            return False
        amb = x[self.agents.index(self.ambulance)]
        ahead = direction * (float(me[0]) - float(amb[0]))  # > 0: the ambulance is behind me
        same_lane = self.road.lane_at(float(amb[0]), float(amb[1])) == lane
        amb_direction = float(self.road.directions[self.env.scenario.player(self.ambulance).lane])
        if amb_direction == direction:
            return same_lane and 0.0 < ahead < self.config.yield_distance
        return same_lane and -self.config.yield_distance < ahead < 0.0  # head-on in my lane

    def _leader(self, x: np.ndarray, me: np.ndarray, lane: int, direction: float) -> tuple[float | None, float]:
        """Gap [m] to the nearest vehicle ahead whose centre is in ``lane`` and its speed along
        the lane [m/s]; ``(None, 0.0)`` when there is none."""
        gap, lead_speed = None, 0.0
        for j, other in enumerate(x):
            if j == self.index or self.road.lane_at(float(other[0]), float(other[1])) != lane:
                continue
            ahead = direction * (float(other[0]) - float(me[0]))
            if ahead > 0 and (gap is None or ahead < gap):
                gap, lead_speed = ahead, direction * float(self.model.velocity(other)[0])
        return gap, lead_speed

    def _meeting(self, x: np.ndarray, me: np.ndarray, direction: float) -> bool:
        """Whether another vehicle within ``meet_distance`` ahead drives towards this one."""
        for j, other in enumerate(x):
            ahead = direction * (float(other[0]) - float(me[0]))
            towards = direction * float(self.model.velocity(other)[0]) < 0.0
            if j != self.index and towards and 0.0 < ahead < self.config.meet_distance:
                return True
        return False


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


def make_scripted(env: Any, agents: list[str], option: str | None = None, **options: Any) -> dict[str, ScriptedDriver]:
    """Policy kind ``scripted``: ``option`` is the behaviour (default ``lane``); keyword options
    are :class:`DriverConfig` fields."""
    config = DriverConfig(**options)  # an unknown field is a TypeError naming it
    return {a: ScriptedDriver(env, a, option or "lane", config) for a in agents}


make_scripted.options = frozenset(f.name for f in fields(DriverConfig))


class BatchedScriptedDrivers:
    """The scripted drivers of ``agents`` in the B games of a
    :class:`~goop_env.vector.GoopVectorEnv` at once: :class:`ScriptedDriver`'s control law
    (same behaviours, same :class:`DriverConfig`) on arrays ``(B,)``, one per agent.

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
        for agent, b in zip(agents, behaviours):
            ScriptedDriver(game, agent, b, config)  # the same checks
        self.game, self.agents, self.behaviours, self.config = game, list(agents), behaviours, config
        self.model, self.road = game.model, game.road
        players = {p.name: p for p in game.base_scenario.players}
        self.index = [game.agent_index[a] for a in agents]
        self.lanes = [players[a].lane for a in agents]
        self.ambulance = next((game.agent_index[p.name] for p in game.base_scenario.players if p.role == "ambulance"),
                              None)
        self._amb_direction = None if self.ambulance is None else float(
            self.road.directions[game.base_scenario.players[self.ambulance].lane])
        self._target = np.full((len(agents), game.num_envs), np.nan)
        self.yielding_steps = np.zeros((len(agents), game.num_envs), dtype=int)

    def reset(self, mask: np.ndarray | None = None) -> None:
        mask = slice(None) if mask is None else mask
        self._target[:, mask] = np.nan
        self.yielding_steps[:, mask] = 0

    def __call__(self, game: Any) -> dict[str, Any]:
        X = game.X
        U = np.stack([np.zeros((self.model.control_dim, game.num_envs)) if b == "constant" else self._control(X, k)
                      for k, b in enumerate(self.behaviours)], axis=1)
        return game.action_type.from_control_batch(game, X, self.agents, U)

    # -- helpers ----------------------------------------------------------------------------

    def _control(self, X: np.ndarray, k: int) -> np.ndarray:
        """Agent ``k``'s controls ``(m, B)``: :meth:`ScriptedDriver.act`'s law."""
        c, i, lane = self.config, self.index[k], self.lanes[k]
        direction = float(self.road.directions[lane])
        me = X[:, i, :]
        vx, vy = self.model.velocity(me)
        speed = direction * vx
        unset = np.isnan(self._target[k])
        if unset.any():
            start = np.full_like(speed, c.target_speed) if c.target_speed is not None else np.maximum(speed, 0.0)
            self._target[k] = np.where(unset, start, self._target[k])
        target_speed = self._target[k]
        side = _outer_offset(self.road, lane, _keep_side(self.road, c, lane))
        target_offset = np.where(self._meeting(X, me, direction, i), side, 0.0)
        if self.behaviours[k] == "yield":
            close = self._ambulance_close(X, me, lane, direction, i)
            self.yielding_steps[k] += close
            target_speed = np.where(close, np.minimum(target_speed, c.yield_speed), target_speed)
            pull = _outer_offset(self.road, lane, _pull_over(self.road, c, lane))
            target_offset = np.where(close, pull, target_offset)
        offset = self.road.lateral_offset(me[0], me[1], lane)
        lateral_speed = vy * self.road.left_y(lane)
        a_long = c.speed_gain * (target_speed - speed)
        if self.behaviours[k] == "yield":  # yielding: brake gently
            a_long = np.where(target_speed < self._target[k], np.maximum(a_long, -c.yield_decel), a_long)
        gap, lead_speed = self._leader(X, me, lane, direction, i)
        desired = self.game.scenario.collision_radius + c.min_gap + c.headway * np.maximum(speed, 0.0)
        a_long = np.where(np.isfinite(gap), np.minimum(a_long, c.speed_gain * (gap - desired) + (lead_speed - speed)),
                          a_long)
        a_lat = c.lateral_gain * (target_offset - offset) - c.lateral_damping * lateral_speed
        return self.model.control_from_acceleration(me, a_long, a_lat, direction)

    def _ambulance_close(self, X: np.ndarray, me: np.ndarray, lane: int, direction: float, i: int) -> np.ndarray:
        if self.ambulance is None or self.ambulance == i:
            return np.zeros(X.shape[2], dtype=bool)
        amb = X[:, self.ambulance, :]
        ahead = direction * (me[0] - amb[0])
        same_lane = self.road.lane_at(amb[0], amb[1]) == lane
        if self._amb_direction == direction:
            return same_lane & (0.0 < ahead) & (ahead < self.config.yield_distance)
        return same_lane & (-self.config.yield_distance < ahead) & (ahead < 0.0)

    def _meeting(self, X: np.ndarray, me: np.ndarray, direction: float, i: int) -> np.ndarray:
        """Per game, :meth:`ScriptedDriver._meeting`."""
        out = np.zeros(X.shape[2], dtype=bool)
        for j in range(X.shape[1]):
            ahead = direction * (X[:, j, :][0] - me[0])
            towards = direction * self.model.velocity(X[:, j, :])[0] < 0.0
            out |= (j != i) & towards & (0.0 < ahead) & (ahead < self.config.meet_distance)
        return out

    def _leader(self, X: np.ndarray, me: np.ndarray, lane: int, direction: float, i: int
                ) -> tuple[np.ndarray, np.ndarray]:
        """Per game, the gap [m] to the nearest vehicle ahead in ``lane`` (inf: none) and its
        speed along the lane (0.0: none); ties to the first in agent order, as the single driver."""
        gap, lead_speed = np.full(X.shape[2], np.inf), np.zeros(X.shape[2])
        for j in range(X.shape[1]):
            if j == i:
                continue
            other = X[:, j, :]
            ahead = direction * (other[0] - me[0])
            nearer = (self.road.lane_at(other[0], other[1]) == lane) & (ahead > 0) & (ahead < gap)
            gap = np.where(nearer, ahead, gap)
            lead_speed = np.where(nearer, direction * self.model.velocity(other)[0], lead_speed)
        return gap, lead_speed


def batched_scripted(learner: str, assignments: str | None = None, **options: Any) -> Any:
    """A builder ``game -> BatchedScriptedDrivers`` of every agent but ``learner``:
    ``assignments`` gives each its behaviour, as a bare behaviour for all (``"yield"``, default
    ``lane``) or as policy assignments of kind ``scripted`` (``"all=scripted:yield"``,
    ``"car_0=scripted:yield,car_1=scripted:lane"``, :func:`agents.base.parse_assignments`);
    ``options`` are :class:`DriverConfig` fields. What
    :class:`~goop_env.vector.GoopLearnerVecEnv` takes as ``others``."""
    from agents.base import parse_assignments

    config = DriverConfig(**options)
    text = assignments or "lane"
    if "=" not in text:
        text = f"all=scripted:{text}"

    def build(game: Any) -> BatchedScriptedDrivers:
        agents = [a for a in game.possible_agents if a != learner]
        policies = parse_assignments(text, agents)
        behaviours = []
        for agent in agents:
            kind, _, behaviour = policies[agent].partition(":")
            if kind != "scripted":
                raise ValueError(f"policy {policies[agent]!r} for agent {agent!r} is not scripted; batched drivers are")
            behaviours.append(behaviour or "lane")
        return BatchedScriptedDrivers(game, agents, behaviours, config)

    build.batched_builder = True
    return build
