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

The batched environment (:mod:`goop_env.vector`) uses each type's array path on B games at once,
with the joint states ``X`` ``(n, N, B)`` (component-first): ``controls_batch(env, actions, X)``
(``actions[agent]`` of shape ``(B, m)``, or ``(B,)`` meta-actions; every row validated first, a
``ValueError`` naming the env index and the agent; the controls ``(m, N, B)``),
``reset_batch(env, X, mask)`` and ``from_control_batch(env, X, agents, U)``. The discrete type's
single-game methods are its batch of one.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Mapping

import numpy as np
from gymnasium import spaces

from goop_env.observations import make_type

__all__ = ["ACTION_TYPES", "ActionType", "ContinuousAction", "UnitAction", "DiscreteMetaAction", "make_action",
           "from_unit_action", "to_unit_action", "control_as_action", "META_ACTIONS", "OwnActions"]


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

    def reset_batch(self, env: Any, X: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Start an episode in the games ``mask`` ``(B,)`` (None: all) of the joint states ``X``."""

    def controls_batch(self, env: Any, actions: Mapping[str, Any], X: np.ndarray) -> np.ndarray:
        """The controls ``(m, N, B)`` (zeros for agents without an action) of B games' actions
        ``{agent: (B, m)}``, every row validated first (module docstring)."""
        m, B = env.model.control_dim, X.shape[2]
        U = np.zeros((m, len(env.possible_agents), B))
        checked = {agent: _box_actions(agent, action, B, m) for agent, action in actions.items()}
        for agent, a in checked.items():
            U[:, env.agent_index[agent], :] = self._to_control(a).T
        return U

    def from_control_batch(self, env: Any, X: np.ndarray, agents: list[str], U: np.ndarray) -> dict[str, np.ndarray]:
        """``{agent: (B, m) actions}`` of this type for the controls ``U`` ``(m, len(agents), B)``."""
        return {a: np.asarray(self.from_control(env, a, U[:, k, :].T)) for k, a in enumerate(agents)}

    def _to_control(self, a: np.ndarray) -> np.ndarray:
        return a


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
            us[index[agent]] = self._to_control(_box_action(agent, action, m)).tolist()
        return us

    def from_control(self, env: Any, agent: str, u: Any) -> np.ndarray:
        return np.clip(to_unit_action(u, self._low, self._high), -1.0, 1.0)

    def _to_control(self, a: Any) -> np.ndarray:
        return from_unit_action(a, self._low, self._high)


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
        self._neighbour_table = np.array(self._neighbours, dtype=int).reshape(-1, 2)
        self._home_lanes = np.array([p.lane for p in env.base_scenario.players], dtype=int)
        return spaces.Discrete(len(META_ACTIONS))

    def reset(self, env: Any) -> None:
        self.reset_batch(env, env.x.T[:, :, None])

    def controls(self, env: Any, actions: Mapping[str, Any]) -> list[list[float]]:
        parsed = {agent: self._parse(agent, action) for agent, action in actions.items()}  # all checked first
        meta = np.full((len(env.possible_agents), 1), -1)
        for agent, a in parsed.items():
            meta[env.agent_index[agent], 0] = a
        return self._apply(env, env.x.T[:, :, None], meta)[:, :, 0].T.tolist()

    def from_control(self, env: Any, agent: str, u: Any) -> np.int64:
        U = np.asarray(u, dtype=float).reshape(-1, 1, 1)
        return np.int64(self.from_control_batch(env, env.x.T[:, :, None], [agent], U)[agent][0])

    # -- the array path (B games; the single game is B = 1) ----------------------------------

    def reset_batch(self, env: Any, X: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Every agent's target lane back to its own and its target speed to its speed, in the
        games ``mask``."""
        N, B = X.shape[1:]
        if mask is None or getattr(self, "_lane", np.empty((0, 0))).shape != (N, B):
            self._lane, self._speed = np.zeros((N, B), dtype=int), np.zeros((N, B))
            mask = np.ones(B, dtype=bool)
        v_forward, _, _ = self._forward(env, X[:, :, mask])
        self._lane[:, mask] = self._home_lanes[:, None]
        self._speed[:, mask] = np.minimum(np.maximum(v_forward, 0.0), self._top)

    def controls_batch(self, env: Any, actions: Mapping[str, Any], X: np.ndarray) -> np.ndarray:
        B = X.shape[2]
        parsed = {agent: self._parse_rows(agent, action, B) for agent, action in actions.items()}  # all checked first
        meta = np.full((len(env.possible_agents), B), -1)
        for agent, a in parsed.items():
            meta[env.agent_index[agent]] = a
        return self._apply(env, X, meta)

    def from_control_batch(self, env: Any, X: np.ndarray, agents: list[str], U: np.ndarray) -> dict[str, np.ndarray]:
        """The meta-action whose controller output is nearest to each control (class docstring)."""
        rows = [env.agent_index[a] for a in agents]
        sub = X[:, rows, :]
        lane, speed = self._lane[rows], self._speed[rows]
        left = (np.asarray(self._directions)[rows] > 0)[:, None]
        scale = self._scale.reshape(-1, 1, 1)
        best, best_cost = np.ones(lane.shape, dtype=np.int64), np.full(lane.shape, np.inf)
        for a in (1, 0, 2, 3, 4):
            t_lane, t_speed = self._targets(lane, speed, left, np.full(lane.shape, a))
            cost = np.sum(((self._control(env, sub, rows, t_lane, t_speed) - U) * scale) ** 2, axis=0)
            better = cost < best_cost
            best, best_cost = np.where(better, a, best), np.where(better, cost, best_cost)
        return {agent: best[k] for k, agent in enumerate(agents)}

    # -- helpers ----------------------------------------------------------------------------

    def _apply(self, env: Any, X: np.ndarray, meta: np.ndarray) -> np.ndarray:
        """Update the targets of the agents with a meta-action (``meta`` ``(N, B)``, -1: none)
        and return the controls ``(m, N, B)`` (zeros where there is none)."""
        acting = meta >= 0
        left = (np.asarray(self._directions) > 0)[:, None]
        lane, speed = self._targets(self._lane, self._speed, left, meta)
        self._lane, self._speed = np.where(acting, lane, self._lane), np.where(acting, speed, self._speed)
        U = self._control(env, X, list(range(X.shape[1])), self._lane, self._speed)
        return np.where(acting, U, 0.0)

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

    def _parse_rows(self, agent: str, action: Any, B: int) -> np.ndarray:
        """B meta-actions ``(B,)`` (or ``(B, 1)``) of integers in range, or a ``ValueError``
        naming the first bad row's env index and the agent."""
        try:
            arr = np.asarray(action)
        except (TypeError, ValueError):
            raise ValueError(f"discrete actions for agent {agent!r} must be integers, got {action!r}") from None
        if arr.shape == (B, 1):
            arr = arr[:, 0]
        if arr.shape != (B,):
            raise ValueError(f"discrete actions for agent {agent!r} must have shape ({B},), got shape {arr.shape}")
        if arr.dtype.kind not in "iuf":
            raise ValueError(f"discrete actions for agent {agent!r} must be integers, got dtype {arr.dtype}")
        ok = (arr >= 0) & (arr < len(META_ACTIONS)) & (arr == np.floor(arr)) if arr.dtype.kind == "f" else \
            (arr >= 0) & (arr < len(META_ACTIONS))
        if not ok.all():
            i = int(np.argmin(ok))
            raise ValueError(f"discrete action for agent {agent!r} in env {i} must be an integer in "
                             f"0..{len(META_ACTIONS) - 1}, got {arr[i]!r}")
        return arr.astype(int)

    def _targets(self, lane: np.ndarray, speed: np.ndarray, left: np.ndarray, a: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The targets after meta-actions ``a`` from ``lane``, ``speed`` (arrays of one shape;
        ``left``: whether each agent's left is +y, broadcast to it)."""
        side = np.where((a == 0) == left, 0, 1)  # 0: the neighbour above in y, 1: below
        neighbour = self._neighbour_table[lane, side]
        lane = np.where(((a == 0) | (a == 2)) & (neighbour >= 0), neighbour, lane)
        speed = np.where(a == 3, np.minimum(speed + self.speed_step, self._top),
                         np.where(a == 4, np.maximum(speed - self.speed_step, 0.0), speed))
        return lane, speed

    def _forward(self, env: Any, X: np.ndarray, rows: list[int] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The agents' (``rows``, default all) velocity forward and to the left in their lane's
        direction of travel, and their lateral position ``y`` measured to that left
        (``direction * py``), each ``(len(rows), B)``, from their states ``X`` ``(n, len(rows), B)``."""
        d = (env.directions if rows is None else env.directions[rows])[:, None]
        vx, vy = env.model.velocity(X)
        return d * vx, d * vy, d * env.model.position(X)[1]

    def _control(self, env: Any, X: np.ndarray, rows: list[int], lane: np.ndarray, speed: np.ndarray) -> np.ndarray:
        d = env.directions[rows][:, None]
        v_forward, v_left, y_left = self._forward(env, X, rows)
        a_forward = self.speed_gain * (speed - v_forward)
        a_left = self.lateral_gain * (d * env.road.centres_y[lane] - y_left) - self.lateral_damping * v_left
        return env.model.control_from_acceleration(X, a_forward, a_left, d)


def control_as_action(env: Any, agent: str, u: Any) -> Any:
    """The control ``u`` [control units] of ``agent`` as an action of ``env``'s action type
    (``env.action_type.from_control``); ``u`` itself when ``env`` has no action type (None, or an
    environment without types). What policies that compute controls (planners, scripted
    drivers) return."""
    action_type = getattr(env, "action_type", None)
    return u if action_type is None else action_type.from_control(env, agent, u)


class OwnActions:
    """One agent acting in its own action type inside a game of another type: e.g. a learner on
    the discrete meta-actions in a game whose other agents (scripted drivers, planners) act in
    control units, so that they drive exactly as they do in any game.

    ``OwnActions(spec, env)`` prepares the type ``spec`` for ``env`` (its :attr:`space` is the
    agent's action space); :meth:`reset` starts an episode in the games ``mask`` of the joint
    states ``X`` ``(n, N, B)`` (a stateful type, such as the meta-actions' target lane and
    speed, resets there); :meth:`to_game` turns B actions of the own type into B actions of the
    game's type (``env.action_type``): the own type's controls (validated as that type
    validates), then the game type's action for them (``from_control_batch``; exact for the
    continuous and unit types). The single game is the batch of one (``X = env.x.T[:, :, None]``)."""

    def __init__(self, spec: str | ActionType, env: Any):
        self.type = make_action(spec)
        self.space = self.type.space(env)

    def reset(self, env: Any, X: np.ndarray, mask: np.ndarray | None = None) -> None:
        self.type.reset_batch(env, X, mask)

    def to_game(self, env: Any, agent: str, actions: Any, X: np.ndarray) -> Any:
        i = env.agent_index[agent]
        U = self.type.controls_batch(env, {agent: actions}, X)[:, i: i + 1, :]
        return env.action_type.from_control_batch(env, X, [agent], U)[agent]


ACTION_TYPES: dict[str, type[ActionType]] = {
    "continuous": ContinuousAction,
    "unit": UnitAction,
    "discrete": DiscreteMetaAction,
}


def make_action(spec: str | ActionType) -> ActionType:
    """An action type from its name (default options) or a copy of an instance."""
    return make_type(spec, ACTION_TYPES, ActionType, "action")


def _box_actions(agent: str, action: Any, B: int, m: int) -> np.ndarray:
    """B Box actions ``(B, m)`` of finite floats, or a ``ValueError`` naming the agent and the
    first bad row's env index."""
    try:
        arr = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"actions for agent {agent!r} must be numeric, got {action!r}") from None
    if arr.shape != (B, m):
        raise ValueError(f"actions for agent {agent!r} must have shape ({B}, {m}), got shape {arr.shape}")
    if not np.isfinite(arr.sum()):  # a NaN or an infinity somewhere (or an overflowing sum): find the row
        finite = np.isfinite(arr).all(axis=1)
        if finite.all():
            return arr
        i = int(np.argmin(finite))
        raise ValueError(f"action for agent {agent!r} in env {i} must be finite, got {arr[i].tolist()!r}")
    return arr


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
