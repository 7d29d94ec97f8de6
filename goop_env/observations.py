"""Observation types: what an agent of :class:`~goop_env.env.GoopEnv` observes.

``GoopEnv(scenario, observation=NAME)`` (or an instance, for options; also the scenario field
``observation``) picks one of :data:`OBSERVATION_TYPES`:

- ``"full"`` (:class:`FullObservation`, the default): the exact joint state, ego first, with role
  flags, the ego goal and the time, in metres and seconds, unscaled. What planners decode
  (:func:`goop_env.env.joint_state`).
- ``"kinematics"`` (:class:`KinematicsObservation`): highway-env's idea, ego-relative and
  normalised to about ``[-1, 1]``: the ego's own lateral position, velocity, goal and the time,
  then ``n_slots`` slots for the nearest other vehicles (presence flag, role, relative position
  and velocity), zero-padded, so that the number of vehicles may vary.
- ``"occupancy"`` (:class:`OccupancyObservation`): an ego-centred grid of fixed-size cells,
  channels first, with presence, velocity, ambulance, drivable area and goal channels.

Every type gives one ``float32`` ``Box`` with finite bounds, the same object for every agent.
The bounds come from the game (:attr:`GoopEnv.vehicle_box`: what any vehicle's state can reach
within the game length from any initial state of the scenario's Monte Carlo variations, and the
drivable area whose leaving ends the episode), so that an observation of an episode is always
inside; as a last safety net (e.g. a state set by hand) observations are clipped into the box.

The ego frame (``kinematics`` and ``occupancy``) is the world frame rotated by the direction of
the ego's lane: "forward" is the lane's direction of travel (+x for a lane driving +x, -x for
one driving -x) and "left" is to the left of it. So a car driving -x sees the road as a car
driving +x does, and one shared policy can drive both.

A type is an object with ``space(env)`` (called once by the environment, which may prepare
arrays for itself there: an instance serves one environment; the environment copies an
instance it is given) and ``observe(env, agent)``; ``observe_all(env)`` gives every live agent's
observation at once (the environment's step uses it). The computation is one:
``observe_batch(env, X, t)``, every agent's observation in B games at once, from the joint
states ``X`` ``(n, N, B)`` (component-first, as the models step them) and the steps ``t``
``(B,)``, with the environment's per-player arrays (``env.goals`` ``(N, 2)``, ``env.roles``
``(N,)``, ``env.directions`` ``(N,)``); it returns ``(B, N, *shape)`` ``float32``. The single
environment is the case B = 1 (``observe_all``), the batched one (:mod:`goop_env.vector`) any B.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

__all__ = ["OBSERVATION_TYPES", "ObservationType", "FullObservation", "KinematicsObservation",
           "OccupancyObservation", "make_observation", "make_type"]


class ObservationType:
    """The interface of an observation type (see the module docstring)."""

    name: ClassVar[str] = ""

    def space(self, env: Any) -> spaces.Box:
        """The observation space of every agent of ``env`` (prepares the type for ``env``)."""
        raise NotImplementedError

    def observe(self, env: Any, agent: str) -> np.ndarray:
        """The observation of ``agent`` at the environment's current state."""
        return self.observe_all(env, [agent])[agent]

    def observe_all(self, env: Any, agents: list[str] | None = None) -> dict[str, np.ndarray]:
        """``{agent: observation}`` for ``agents`` (default: the live agents ``env.agents``): the
        batch of one game (:meth:`observe_batch`)."""
        out = self.observe_batch(env, env.x.T[:, :, None], np.array([env.t]))[0]
        index = env.agent_index
        return {a: out[index[a]] for a in (env.agents if agents is None else agents)}

    def observe_batch(self, env: Any, X: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Every agent's observation in B games: ``X`` the joint states ``(n, N, B)``, ``t`` the
        steps ``(B,)``; returns ``(B, N, *shape)`` ``float32`` (agents in ``possible_agents``
        order)."""
        raise NotImplementedError

    def _clipped(self, values: np.ndarray) -> np.ndarray:
        """``values`` (``float32``, laid out as the type's ``_low``/``_high``) clipped into the
        bounds in place: the last safety net (module docstring; a test turns it off to hold that
        it never acts within an episode)."""
        return values.clip(self._low, self._high, out=values)  # (one call: cheaper than minimum and maximum)


class FullObservation(ObservationType):
    """The joint state, exact up to ``float32``: shape ``(N * (n + 1) + 3,)``.

    For every vehicle, ego first and then the others in ``possible_agents`` order, its state
    (``n`` values, see the model) and a role flag (1.0 for the ambulance, 0.0 for a car); then
    the ego goal ``(gx, gy)`` [m] and the time [s]. Bounds: each vehicle's state in
    ``env.vehicle_box``, the role in ``[0, 1]``, the goal within the players' goals and the
    vehicles' positions, the time in ``[0, T_g * dt]``."""

    name = "full"

    def space(self, env: Any) -> spaces.Box:
        N, n = len(env.possible_agents), env.model.state_dim
        n1 = n + 1
        v_low, v_high = env.vehicle_box
        goals = env.goals
        # one buffer, a column per game, of the rows [vehicles (N * (n + 1)), goals (N * 2), time], and
        # per agent the rows that lay it out as that agent's observation (ego first); goals within the positions' bounds (never a zero-width interval, which normalisers divide by)
        goal_low = np.minimum(goals.min(axis=0), env.model.position(v_low))
        goal_high = np.maximum(goals.max(axis=0), env.model.position(v_high))
        low = np.concatenate([np.tile(np.append(v_low, 0.0), N), np.tile(goal_low, N), [0.0]]).astype(np.float32)
        high = np.concatenate([np.tile(np.append(v_high, 1.0), N), np.tile(goal_high, N), [env.T_g * env.dt]]
                              ).astype(np.float32)
        self._low, self._high = low[:, None], high[:, None]  # (the buffer's rows: _clipped)
        self._N, self._n, self._roles, self._goals = N, n, np.asarray(env.roles), goals.ravel()
        self._buffers: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # per B, the buffer and its states view
        # per agent, the indices of the buffer's rows that lay it out as that agent's observation (ego first)
        self._layout = np.array([
            np.concatenate([np.arange(j * n1, (j + 1) * n1) for j in [i] + [j for j in range(N) if j != i]]
                           + [N * n1 + 2 * i + np.arange(2), [N * n1 + 2 * N]])
            for i in range(N)
        ])
        self._rows = self._layout.ravel()
        layout = self._layout[0]  # the same bounds for every agent
        return spaces.Box(low[layout], high[layout], dtype=np.float32)

    def observe_batch(self, env: Any, X: np.ndarray, t: np.ndarray) -> np.ndarray:
        rows = self._filled(X.transpose(1, 0, 2), t * env.dt).take(self._rows, axis=0)  # (N * size, B)
        return rows.reshape(self._N, -1, X.shape[2]).transpose(2, 0, 1)

    def observe_all(self, env: Any, agents: list[str] | None = None) -> dict[str, np.ndarray]:
        # the batch of one game, without its batch axis
        out = self._filled(env.x[:, :, None], env.t * env.dt).take(self._rows).reshape(self._N, -1)
        agents = env.agents if agents is None else agents
        if agents == env.possible_agents:  # (every agent alive: the rows in order)
            return dict(zip(agents, out))
        index = env.agent_index
        return {a: out[index[a]] for a in agents}

    def _filled(self, states: np.ndarray, time: Any) -> np.ndarray:
        """The buffer ``(N * (n + 1) + 2 * N + 1, B)``, one column per game (the layout of the
        space's bounds: the vehicles' states and roles, the goals, the time), with the vehicles'
        states ``states`` ``(N, n, B)`` and the times ``time`` [s] (``(B,)``), clipped into the
        bounds (:meth:`_clipped`)."""
        B = states.shape[2]
        buffers = self._buffers.get(B)
        if buffers is None:
            N, n = self._N, self._n
            columns = np.zeros((N * (n + 1) + 2 * N + 1, B), dtype=np.float32)
            vehicles = columns[: N * (n + 1)].reshape(N, n + 1, B)
            vehicles[:, -1] = self._roles[:, None]
            columns[N * (n + 1): -1] = self._goals[:, None]
            buffers = self._buffers[B] = (columns, vehicles[:, :n])
        columns, vehicles = buffers
        vehicles[...] = states
        columns[-1] = time
        return self._clipped(columns)  # (goals and roles are inside their bounds: clipping keeps them)


class KinematicsObservation(ObservationType):
    """Ego-relative kinematics of the nearest vehicles, normalised: shape ``(7 + 6 * n_slots,)``.

    In the ego frame (module docstring), with the scales ``L`` = the road length [m], ``W`` = the
    width of the drivable area [m], ``V`` = the largest speed any vehicle can reach in the game
    [m/s] (from ``env.vehicle_box``) and the game length ``T_g`` [steps]:

    - ego (7 values): role (1 ambulance, 0 car); lateral position ``(y - y_c) / (W / 2)`` with
      ``y_c`` the centre of the drivable area, to the left positive (``[-1, 1]`` on the drivable
      area); velocity forward and to the left ``/ V``; the goal relative to the ego, forward
      ``/ L`` and to the left ``/ W``; the time ``2 t / T_g - 1``;
    - ``n_slots`` slots (6 values each), the other vehicles nearest first (Euclidean distance
      between centres, ties in ``possible_agents`` order): presence (1; an empty slot is all
      zeros), role, relative position forward ``/ L`` and to the left ``/ W``, relative velocity
      forward and to the left ``/ (2 V)``.

    The bounds are what these features can reach (a little beyond ``[-1, 1]`` where vehicles can
    drive past the road's ends or its edges before the episode ends).

    Args:
        n_slots: the number of other-vehicle slots (default 5; vehicles beyond it are not seen).
    """

    name = "kinematics"
    EGO, SLOT = 7, 6

    def __init__(self, n_slots: int = 5):
        if isinstance(n_slots, bool) or not isinstance(n_slots, (int, np.integer)) or n_slots < 1:
            raise ValueError(f"kinematics observation n_slots must be a positive integer, got {n_slots!r}")
        self.n_slots = int(n_slots)

    def space(self, env: Any) -> spaces.Box:
        road, model = env.road, env.model
        low, high = env.vehicle_box
        self._L = float(road.length)
        self._W = float(road.limit_high - road.limit_low)
        self._yc = 0.5 * float(road.limit_low + road.limit_high)
        self._V = env.speed_bound
        self._T = float(env.T_g)
        (pxl, pyl), (pxh, pyh) = model.position(low), model.position(high)
        goals = env.goals
        span_x, span_y = (float(pxh - pxl) / self._L, float(pyh - pyl) / self._W)
        goal_x = max(abs(goals[:, 0].max() - pxl), abs(goals[:, 0].min() - pxh)) / self._L
        goal_y = max(abs(goals[:, 1].max() - pyl), abs(goals[:, 1].min() - pyh)) / self._W
        lateral = max(abs(pyl - self._yc), abs(pyh - self._yc)) / (self._W / 2)
        ego = [1.0, lateral, 1.0, 1.0, goal_x, goal_y, 1.0]
        slot = [1.0, 1.0, span_x, span_y, 1.0, 1.0]
        bound = np.array(ego + slot * self.n_slots, dtype=np.float32)
        self._high = bound
        self._low = -bound
        self._low[0] = 0.0
        self._low[self.EGO::self.SLOT] = 0.0  # presence
        self._low[self.EGO + 1::self.SLOT] = 0.0  # role
        return spaces.Box(self._low.copy(), self._high.copy(), dtype=np.float32)

    def observe_batch(self, env: Any, X: np.ndarray, t: np.ndarray) -> np.ndarray:
        pos, vel, d, rel = _ego_frame(env, X)
        B, N = pos.shape[:2]
        out = np.zeros((B, N, self.EGO + self.SLOT * self.n_slots))
        out[..., 0] = env.roles
        out[..., 1] = d[:, 0] * (pos[..., 1] - self._yc) / (self._W / 2)
        out[..., 2:4] = d * vel / self._V
        out[..., 4:6] = d * (env.goals - pos) / [self._L, self._W]
        out[..., 6] = (2.0 * t / self._T - 1.0)[:, None]
        k = min(self.n_slots, N - 1)
        if k > 0:
            rel_v = (vel[:, None, :, :] - vel[:, :, None, :]) * d[:, :, None]
            distance = np.hypot(rel[..., 0], rel[..., 1])
            distance[:, np.arange(N), np.arange(N)] = np.inf  # not oneself
            nearest = np.argsort(distance, axis=-1, kind="stable")[..., :k]  # (B, N, k)
            games, rows = np.arange(B)[:, None, None], np.arange(N)[None, :, None]
            slots = out[..., self.EGO: self.EGO + self.SLOT * k].reshape(B, N, k, self.SLOT)
            slots[..., 0] = 1.0
            slots[..., 1] = env.roles[nearest]
            slots[..., 2:4] = rel[games, rows, nearest] / [self._L, self._W]
            slots[..., 4:6] = rel_v[games, rows, nearest] / (2.0 * self._V)
        return self._clipped(out.astype(np.float32))


class OccupancyObservation(ObservationType):
    """An ego-centred occupancy grid, channels first: shape ``(6, H, W)``, values in ``[-1, 1]``.

    Cells of ``cell = (forward, left)`` metres cover ``x_range`` [m] forward and ``y_range`` [m]
    to the left of the ego's centre, in the ego frame (module docstring): ``W`` columns along
    ``x_range`` (column 0 the furthest behind), ``H`` rows along ``y_range`` (row 0 the furthest
    to the right). Channels:

    0. presence: 1 in the cell of every vehicle's centre (the ego's included), else 0;
    1. velocity forward, 2. velocity to the left: that vehicle's velocity in the ego frame
       ``/ V`` (``V`` the largest speed any vehicle can reach in the game), else 0 (one vehicle
       per cell: a later one in ``possible_agents`` order overwrites);
    3. ambulance: 1 in the cell of the ambulance;
    4. drivable: 1 in the cells whose centre lies in the drivable area (road and verges);
    5. goal: 1 in the cell of the ego's goal, or, when the goal is off the grid, in the border
       cell nearest to it (a compass).

    Args:
        x_range: the forward extent ``(behind, ahead)`` [m] (default ``(-30, 50)``).
        y_range: the lateral extent ``(right, left)`` [m] (default ``(-12, 12)``).
        cell: the cell size ``(forward, left)`` [m] (default ``(5, 2)``); each extent must be a
            whole number of cells.
    """

    name = "occupancy"
    CHANNELS = ("presence", "vx", "vy", "ambulance", "drivable", "goal")

    def __init__(self, x_range: tuple[float, float] = (-30.0, 50.0), y_range: tuple[float, float] = (-12.0, 12.0),
                 cell: tuple[float, float] = (5.0, 2.0)):
        self.x_range, self.y_range, self.cell = (tuple(float(v) for v in r) for r in (x_range, y_range, cell))
        shape = []
        for (lo, hi), size, what in zip((self.x_range, self.y_range), self.cell, ("x_range", "y_range")):
            count = (hi - lo) / size if size > 0 else 0.0
            if not (np.isfinite(count) and count >= 1 and abs(count - round(count)) < 1e-9):
                raise ValueError(f"occupancy observation {what} {(lo, hi)!r} must be a positive whole number of "
                                 f"cells of {size!r} m (cell {self.cell!r})")
            shape.append(int(round(count)))
        self.W, self.H = shape

    def space(self, env: Any) -> spaces.Box:
        self._V = env.speed_bound
        self._lane_left = (self.y_range[0] + (np.arange(self.H) + 0.5) * self.cell[1])  # cell centres, to the left
        self._low, self._high = np.float32(-1.0), np.float32(1.0)
        shape = (len(self.CHANNELS), self.H, self.W)
        return spaces.Box(-1.0, 1.0, shape, dtype=np.float32)

    def observe_batch(self, env: Any, X: np.ndarray, t: np.ndarray) -> np.ndarray:
        pos, vel, d, rel = _ego_frame(env, X)
        B, N = pos.shape[:2]
        grid = np.zeros((B, N, len(self.CHANNELS), self.H, self.W), dtype=np.float32)
        col = np.floor((rel[..., 0] - self.x_range[0]) / self.cell[0]).astype(int)
        row = np.floor((rel[..., 1] - self.y_range[0]) / self.cell[1]).astype(int)
        inside = (col >= 0) & (col < self.W) & (row >= 0) & (row < self.H)
        game, ego, other = np.nonzero(inside)  # C order: a later vehicle overwrites an earlier one
        r, c = row[game, ego, other], col[game, ego, other]
        grid[game, ego, 0, r, c] = 1.0
        grid[game, ego, 1, r, c] = d[ego, 0] * vel[game, other, 0] / self._V
        grid[game, ego, 2, r, c] = d[ego, 0] * vel[game, other, 1] / self._V
        grid[game, ego, 3, r, c] = env.roles[other]
        world_y = pos[..., 1:2] + d * self._lane_left  # (B, ego, H): each row's centre in world y
        drivable = env.road.within_limits(world_y)
        grid[:, :, 4] = drivable[..., None]
        goal = (env.goals - pos) * d
        g_col = np.clip(np.floor((goal[..., 0] - self.x_range[0]) / self.cell[0]), 0, self.W - 1).astype(int)
        g_row = np.clip(np.floor((goal[..., 1] - self.y_range[0]) / self.cell[1]), 0, self.H - 1).astype(int)
        grid[np.arange(B)[:, None], np.arange(N), 5, g_row, g_col] = 1.0
        self._clipped(grid[:, :, 1:3])
        return grid


OBSERVATION_TYPES: dict[str, type[ObservationType]] = {
    "full": FullObservation,
    "kinematics": KinematicsObservation,
    "occupancy": OccupancyObservation,
}


def make_observation(spec: str | ObservationType) -> ObservationType:
    """An observation type from its name (default options) or a copy of an instance."""
    return make_type(spec, OBSERVATION_TYPES, ObservationType, "observation")


def make_type(spec: Any, registry: dict[str, type], base: type, what: str) -> Any:
    """An interface type (observation or action) from its name in ``registry`` (default
    options) or a copy of an instance of ``base`` (an instance serves one environment)."""
    if isinstance(spec, base):
        return copy.deepcopy(spec)
    if not isinstance(spec, str) or spec not in registry:
        raise ValueError(f"unknown {what} type {spec!r}; expected one of {sorted(registry)} or a {base.__name__}")
    return registry[spec]()


def _ego_frame(env: Any, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """From the joint states ``X`` ``(n, N, B)`` of B games: every vehicle's position
    ``(B, N, 2)`` and velocity ``(B, N, 2)`` [world frame], the lane directions ``(N, 1)`` that
    rotate the world into each ego's frame, and the positions relative to each ego in its frame
    ``(B, ego, vehicle, 2)``."""
    px, py = env.model.position(X)
    vx, vy = env.model.velocity(X)
    pos, vel = np.stack([px.T, py.T], axis=-1), np.stack([vx.T, vy.T], axis=-1)
    d = env.directions[:, None]
    rel = (pos[:, None, :, :] - pos[:, :, None, :]) * d[:, :, None]
    return pos, vel, d, rel
