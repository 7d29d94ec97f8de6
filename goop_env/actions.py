"""Action types: how an agent's action of :class:`~goop_env.env.GoopEnv` becomes its control.

``GoopEnv(scenario, action=NAME)`` (or an instance, for options; also the scenario field
``action``) picks one of :data:`ACTION_TYPES`:

- ``"continuous"`` (:class:`ContinuousAction`, the default): the model's control itself, in its
  units, ``Box(control_low, control_high, (m,), float32)``; finite values outside are clipped.
- ``"unit"`` (:class:`UnitAction`): ``Box(-1, 1, (m,), float32)`` mapped affinely to the control
  box (:func:`from_unit_action`); values outside ``[-1, 1]`` are clipped. What a learner's
  squashed policy outputs.
- ``"discrete"`` (:class:`DiscreteMetaAction`): ``Discrete(5)`` meta-actions executed by a
  low-level controller, as highway-env's ``DiscreteMetaAction``.

A type has ``space(env)`` (called once; an instance serves one environment, which copies an
instance it is given), ``reset(env)`` (at every reset), ``controls(env, actions)`` (every
action validated first, a ``ValueError`` naming the agent and the value, then the controls
``(N, m)`` in ``possible_agents`` order, zeros for agents without an action; the environment
clips them to the control box) and ``from_control(env, agent, u)``, the action of this type
for a control ``u`` in control units (what planners and scripted drivers, which compute
controls, emit through the environment's type).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Mapping

import numpy as np
from gymnasium import spaces

from goop_env.observations import make_type

__all__ = ["ACTION_TYPES", "ActionType", "ContinuousAction", "UnitAction", "DiscreteMetaAction", "make_action",
           "from_unit_action", "to_unit_action", "control_as_action", "META_ACTIONS"]


def from_unit_action(a: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Map an action in ``[-1, 1]^m`` (clipped) to control units in ``[low, high]``:
    ``u = low + (a + 1) / 2 * (high - low)``, so ``a = -1`` is ``low``, ``a = +1`` is ``high`` and
    ``a = 0`` their midpoint (zero control for symmetric bounds)."""
    a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
    return low + 0.5 * (a + 1.0) * (high - low)


def to_unit_action(u: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Inverse of :func:`from_unit_action`: control units to ``[-1, 1]^m``."""
    return 2.0 * (np.asarray(u, dtype=float) - low) / (high - low) - 1.0


class ActionType:
    """The interface of an action type (see the module docstring)."""

    name: ClassVar[str] = ""

    def space(self, env: Any) -> spaces.Space:
        raise NotImplementedError

    def reset(self, env: Any) -> None:
        """Start an episode (a stateful type resets its state from the environment's)."""

    def controls(self, env: Any, actions: Mapping[str, Any]) -> list[list[float]]:
        raise NotImplementedError

    def from_control(self, env: Any, agent: str, u: Any) -> Any:
        raise NotImplementedError


class ContinuousAction(ActionType):
    """The model's control in its units (module docstring)."""

    name = "continuous"

    def space(self, env: Any) -> spaces.Box:
        model = env.model
        return spaces.Box(model.control_low.astype(np.float32), model.control_high.astype(np.float32),
                          (model.control_dim,), np.float32)

    def controls(self, env: Any, actions: Mapping[str, Any]) -> list[list[float]]:
        m = env.model.control_dim
        us = [[0.0] * m for _ in env.possible_agents]
        index = env.agent_index
        for agent, action in actions.items():
            us[index[agent]] = _box_action(agent, action, m)
        return us

    def from_control(self, env: Any, agent: str, u: Any) -> np.ndarray:
        return np.asarray(u, dtype=float)


class UnitAction(ActionType):
    """``[-1, 1]^m`` mapped affinely to the control box (:func:`from_unit_action`)."""

    name = "unit"

    def space(self, env: Any) -> spaces.Box:
        self._low = np.asarray(env.model.control_low, float)
        self._high = np.asarray(env.model.control_high, float)
        return spaces.Box(-1.0, 1.0, (env.model.control_dim,), np.float32)

    def controls(self, env: Any, actions: Mapping[str, Any]) -> list[list[float]]:
        m = env.model.control_dim
        us = [[0.0] * m for _ in env.possible_agents]
        index = env.agent_index
        for agent, action in actions.items():
            us[index[agent]] = from_unit_action(_box_action(agent, action, m), self._low, self._high).tolist()
        return us

    def from_control(self, env: Any, agent: str, u: Any) -> np.ndarray:
        return np.clip(to_unit_action(u, self._low, self._high), -1.0, 1.0)


META_ACTIONS = ("lane_left", "idle", "lane_right", "faster", "slower")


class DiscreteMetaAction(ActionType):
    """Meta-actions ``Discrete(5)``: 0 lane left, 1 idle, 2 lane right, 3 faster, 4 slower.

    Each agent has a target lane and a target speed [m/s] along its lane's direction of travel,
    reset to its own lane and its initial speed at every reset. ``lane_left``/``lane_right`` move
    the target lane to the adjacent lane on the left/right in the agent's direction of travel
    (unchanged when there is none; on the two-way road the ambulance's left lane is the oncoming
    one); ``faster``/``slower`` change the target speed by ``speed_step`` [m/s], within
    ``[0, V]`` (``V`` the largest speed a vehicle can reach in the game; the player's own top
    speed still clips its state); ``idle`` keeps both. Every step, the low-level controller (a
    P controller on the speed and a critically damped PD controller on the lateral offset)::

        a_forward = speed_gain * (v_target - v_forward)
        a_left = lateral_gain * (y_target - y) - lateral_damping * v_left

    (``y`` to the left in the direction of travel, ``y_target`` the target lane's centre) is turned
    into the model's control by ``model.control_from_acceleration`` (clipped to the control box).
    Defaults: ``speed_step = 2`` m/s, ``speed_gain = 1.5`` 1/s, ``lateral_gain = 2.25`` 1/s^2 and
    ``lateral_damping = 3`` 1/s (natural frequency 1.5 rad/s: a lane change settles in about 3 s).

    ``from_control`` (a planner's control as a meta-action) is lossy: it is the meta-action whose
    controller output from the current state is nearest to ``u`` (each component scaled by the
    control range; ties to ``idle``), so a planner acting through it does not follow its plan
    exactly (it re-plans from the measured state at every decision stage).
    """

    name = "discrete"

    def __init__(self, speed_step: float = 2.0, speed_gain: float = 1.5, lateral_gain: float = 2.25,
                 lateral_damping: float = 3.0):
        for field, value in (("speed_step", speed_step), ("speed_gain", speed_gain), ("lateral_gain", lateral_gain),
                             ("lateral_damping", lateral_damping)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"discrete action {field} must be a positive number, got {value!r}")
        self.speed_step, self.speed_gain = float(speed_step), float(speed_gain)
        self.lateral_gain, self.lateral_damping = float(lateral_gain), float(lateral_damping)

    def space(self, env: Any) -> spaces.Discrete:
        road = env.road
        self._top = env.speed_bound
        self._scale = 1.0 / (np.asarray(env.model.control_high, float) - np.asarray(env.model.control_low, float))
        # per lane, the adjacent lanes above and below it in y (-1: none); an agent's left is above
        # when it drives +x, below when it drives -x (whatever the target lane's own direction)
        by_y = [int(i) for i in np.argsort(road.centres_y)]
        self._neighbours = []
        for lane in range(road.n_lanes):
            k = by_y.index(lane)
            self._neighbours.append((by_y[k + 1] if k + 1 < len(by_y) else -1, by_y[k - 1] if k > 0 else -1))
        self._directions = [float(d) for d in env.directions]
        return spaces.Discrete(len(META_ACTIONS))

    def reset(self, env: Any) -> None:
        self._lane = [p.lane for p in env.scenario.players]
        self._speed = [min(max(self._forward(env, i)[0], 0.0), self._top) for i in range(len(self._lane))]

    def controls(self, env: Any, actions: Mapping[str, Any]) -> list[list[float]]:
        parsed = {agent: self._parse(agent, action) for agent, action in actions.items()}  # all checked first
        m = env.model.control_dim
        us = [[0.0] * m for _ in env.possible_agents]
        for agent, a in parsed.items():
            i = env.agent_index[agent]
            self._lane[i], self._speed[i] = self._targets(i, a)
            us[i] = self._control(env, i, self._lane[i], self._speed[i]).tolist()
        return us

    def from_control(self, env: Any, agent: str, u: Any) -> np.int64:
        i = env.agent_index[agent]
        u = np.asarray(u, dtype=float)
        best, best_cost = 1, math.inf
        for a in (1, 0, 2, 3, 4):
            lane, speed = self._targets(i, a)
            cost = float(np.sum(((self._control(env, i, lane, speed) - u) * self._scale) ** 2))
            if cost < best_cost:
                best, best_cost = a, cost
        return np.int64(best)

    # -- helpers ----------------------------------------------------------------------------

    def _parse(self, agent: str, action: Any) -> int:
        value = action
        if isinstance(action, np.ndarray) and action.size == 1:
            value = action.reshape(()).item()
        elif isinstance(action, np.generic):
            value = action.item()
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(META_ACTIONS):
            raise ValueError(f"discrete action for agent {agent!r} must be an integer in 0..{len(META_ACTIONS) - 1} "
                             f"({', '.join(f'{k} {n}' for k, n in enumerate(META_ACTIONS))}), got {action!r}")
        return value

    def _targets(self, i: int, a: int) -> tuple[int, float]:
        lane, speed = self._lane[i], self._speed[i]
        if a in (0, 2):
            left = self._directions[i] > 0
            neighbour = self._neighbours[lane][0 if (a == 0) == left else 1]
            lane = lane if neighbour < 0 else neighbour
        elif a == 3:
            speed = min(speed + self.speed_step, self._top)
        elif a == 4:
            speed = max(speed - self.speed_step, 0.0)
        return lane, speed

    def _forward(self, env: Any, i: int) -> tuple[float, float, float]:
        """Agent ``i``'s velocity forward and to the left in its lane's direction of travel, and
        its lateral position ``y`` measured to that left (``direction * py``)."""
        d = env.directions[i]
        x = env.x[i]
        vx, vy = env.model.velocity(x)
        return d * float(vx), d * float(vy), d * float(env.model.position(x)[1])

    def _control(self, env: Any, i: int, lane: int, speed: float) -> np.ndarray:
        d = float(env.directions[i])
        v_forward, v_left, y_left = self._forward(env, i)
        a_forward = self.speed_gain * (speed - v_forward)
        a_left = self.lateral_gain * (d * env.road.lane_centre(lane) - y_left) - self.lateral_damping * v_left
        return env.model.control_from_acceleration(env.x[i], a_forward, a_left, d)


def control_as_action(env: Any, agent: str, u: Any) -> Any:
    """The control ``u`` [control units] of ``agent`` as an action of ``env``'s action type
    (``env.action_type.from_control``); ``u`` itself when ``env`` has no action type (None, or an
    environment without types). What policies that compute controls (planners, scripted
    drivers) return."""
    action_type = getattr(env, "action_type", None)
    return u if action_type is None else action_type.from_control(env, agent, u)


ACTION_TYPES: dict[str, type[ActionType]] = {
    "continuous": ContinuousAction,
    "unit": UnitAction,
    "discrete": DiscreteMetaAction,
}


def make_action(spec: str | ActionType) -> ActionType:
    """An action type from its name (default options) or a copy of an instance."""
    return make_type(spec, ACTION_TYPES, ActionType, "action")


def _box_action(agent: str, action: Any, m: int) -> list[float]:
    """A Box action as a list of ``m`` finite floats, or a ``ValueError`` naming the agent."""
    if type(action) is np.ndarray and action.shape == (m,) and action.dtype.kind == "f":
        a = action.tolist()
    else:
        try:
            arr = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"action for agent {agent!r} must be numeric, got {action!r}") from None
        if arr.shape != (m,):
            raise ValueError(f"action for agent {agent!r} must have shape ({m},), got shape {arr.shape}: {action!r}")
        a = arr.tolist()
    for v in a:
        if not math.isfinite(v):
            raise ValueError(f"action for agent {agent!r} must be finite, got {a!r}")
    return a
