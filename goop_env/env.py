"""The PettingZoo parallel environment of a game of ordered preference on the road:
:class:`GoopEnv` (its docstring states the spaces, the step, the reward and the termination),
the constructors PettingZoo expects (:func:`parallel_env`, :func:`env`, :func:`raw_env`),
:func:`joint_state`, which decodes a ``full`` observation, and :func:`measured_state`, what a
policy of this game of complete information measures."""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec
from pettingzoo.utils.conversions import parallel_to_aec_wrapper

from goop_env.actions import ActionType, ContinuousAction, make_action
from goop_env.observations import ObservationType, make_observation
from goop_env.referee import Referee, Trackers
from goop_env.scenarios import Scenario, get_scenario

__all__ = ["GoopEnv", "env", "parallel_env", "raw_env", "joint_state", "measured_state",
           "seeded_rng"]


def seeded_rng(seed: Any) -> np.random.Generator:
    """The episode generator of a reset ``seed`` (a non-negative integer); any other value is a
    ``ValueError`` naming it (numpy's own message does not)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"a reset seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(int(seed))


class GoopEnv(ParallelEnv):
    """A game of ordered preference as a PettingZoo ``ParallelEnv``.

    ``GoopEnv(scenario)`` plays one :class:`~goop_env.scenarios.Scenario`: every agent (the
    scenario's players, e.g. ``ambulance``, ``car_0``, ``car_1``) drives one vehicle with the
    scenario's dynamics model.

    Spaces (identical for every agent, so parameter sharing needs no padding; ``float32`` Boxes
    with finite bounds, or ``Discrete``):

    - **action**: the ``action`` type (:mod:`goop_env.actions`): ``"continuous"`` (default) the
      model's control ``Box(control_low, control_high, (m,))`` (for the double integrator
      ``(ax, ay)`` [m/s^2] each in ``[-accel_max, accel_max]``; for the kinematic bicycle
      ``(accel [m/s^2], steer [rad])``; finite actions outside the box are clipped), ``"unit"``
      ``Box(-1, 1, (m,))`` mapped affinely to it, ``"discrete"`` ``Discrete(5)`` meta-actions
      (lane left, idle, lane right, faster, slower) executed by a low-level controller.
    - **observation**: the ``observation`` type (:mod:`goop_env.observations`): ``"full"``
      (default) ``(N * (n + 1) + 3,)``: for every vehicle, ego first and then the others in
      ``possible_agents`` order, its state (``n`` values, see the model) and a role flag (1.0 for
      the ambulance, 0.0 for a car); then the ego goal ``(gx, gy)`` [m] and the time [s] (the game
      is one of complete information: :func:`joint_state` decodes it); ``"kinematics"`` the
      ego-relative kinematics of the nearest vehicles, normalised; ``"occupancy"`` an
      ego-centred occupancy grid.
    - Bounds: :attr:`vehicle_box` bounds every vehicle's state at every step of an episode (the
      states reachable within the game length from any initial state of the Monte Carlo
      variations, clipped as the step clips them, the lateral position within the drivable area
      and one step); the observation bounds are derived from it, so an observation of an episode
      is always inside its space. Observations are clipped into the box as a last safety net (a
      state set by hand). :attr:`speed_bound` [m/s] is the largest speed in it.
    - **state** (:meth:`state`, ``state_space``): every vehicle's state and the time, ``float32``;
      :meth:`joint_state` is the exact joint state (``float64``), what planners read.

    Step: controls are clipped, all vehicles advance one step ``dt`` with the model, each state is
    clipped to its player's bounds (no reversing, the player's top speed ``max_speed``; see
    :meth:`~goop_env.preferences.Context.clip_bounds`), and each agent gets, in ``infos[agent]``:

    - ``violations``: the per-level violation of the step (``numpy`` array of length K, level 1
      first), the squared hinge of the objective's residuals at the new state and applied control
      (see :mod:`goop_env.preferences`); ``violations_padded``: the same, padded with zeros to
      the scenario's largest K (a fixed shape for libraries that stack agents; a level the
      player does not have is never violated);
    - ``collision``: whether another vehicle's centre is inside its collision ellipse
      (``collision_radius`` along the road, ``collision_width`` across it; a disc by default);
    - ``goal_distance`` [m] (left to drive along the road to the goal line ``x = gx``; 0 once
      crossed), ``goal_reached`` (the line crossed, within the ``reach_goal`` tolerance),
      ``lane`` (nearest lane), ``on_road``, ``off_limits`` (its centre left the drivable area:
      the road and its verges, see :mod:`goop_env.road`);
    - ``progress`` (0..1, the distance gained towards the goal line over what the agent alone at
      its limits gains in the game), ``outcome`` (``""`` while the episode runs; at its last step
      one of ``success``, ``collision``, ``off_road``, ``timeout``) and ``is_success`` (the
      outcome is ``success``; what Gymnasium and SB3 read): :mod:`goop_env.outcomes` states
      each agent's success rule.

    Reward (:mod:`goop_env.outcomes` states it and why): ``Preference.reward(violations)``, i.e.
    ``-sum_k 2^(K-k) h_k / (h_k + c_k)`` with ``h_k = sqrt(v_k)`` the violation in the objective's
    unit and ``c_k`` its scale (in ``(-(2^K - 1), 0]``); the ambulance gets ``+2^K * T_g`` at the
    step it crosses its goal line (:func:`~goop_env.outcomes.success_bonus`), an agent that crashes
    (a collision, or its centre beyond the drivable area) ``-2^(K+1) * T_g``
    (:func:`~goop_env.outcomes.crash_penalty`). So a pass returns more than stopping short, which
    returns more than a crash, whatever happens in between. Everything in ``infos`` is
    deterministic.

    Version history (the registered IDs, ``goop/Highway-v1``, ...; :mod:`goop_env`):

    - **v1**: the Result 1 game (kinematic bicycles on a two-way road of 2.2 m lanes for
      ``highway`` and ``city``) with reachable goals: a goal is a line across the road, the games
      last long enough for the ambulance alone to cross it with 3 s to spare (``highway`` and
      ``city`` 18 s, ``overtake`` 12.5 s), every agent's episode has one outcome, the ambulance
      gets ``2^K * T_g`` for crossing its goal line and a crash costs ``2^(K+1) * T_g``.
    - **v0**: the double integrator on 4 m lanes, 8 s, goals as points within 1 m, a crash
      costing ``2^K * (T_g - t + 1)``. (From commit e1638eb to the v1 change the Result 1 game
      was served under v0 too.)

    Termination: a crash (a collision, or a vehicle's centre beyond the drivable area, the hard
    limit of the road and its verges) terminates every agent. Truncation: the game length ``T_g`` [steps]
    (the scenario's, or ``max_cycles``) truncates every agent. Either ends the episode
    (``agents`` becomes empty).

    Bad input (a wrong action shape, NaN or infinite values, a discrete action out of range, an
    action for an unknown or finished agent, a missing action) raises ``ValueError`` naming the agent and the value, before anything
    changes: the environment stays usable.

    Args:
        scenario: a built-in scenario name or a :class:`Scenario`.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
        perturb: sample a Monte Carlo variation of the initial states at every ``reset`` from the
            seeded generator (also ``reset(options={"perturb": True})``). Default False: the
            scenario's exact start (the paper's scenarios as stated); the learner views
            (:mod:`goop_env.wrappers`, :mod:`goop_env.vector`) default to True.
        max_cycles: overrides the scenario's game length ``T_g`` [steps].
        observation: the observation type, a name or an instance (None: the scenario's field,
            ``"full"`` by default).
        action: the action type, a name or an instance (None: the scenario's field,
            ``"continuous"`` by default).
    """

    metadata = {"name": "goop_v1", "render_modes": ["human", "rgb_array"], "render_fps": 10, "is_parallelizable": True}

    def __init__(
        self,
        scenario: str | Scenario = "highway",
        render_mode: str | None = None,
        perturb: bool = False,
        max_cycles: int | None = None,
        observation: str | ObservationType | None = None,
        action: str | ActionType | None = None,
    ):
        self.base_scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
        if not isinstance(self.base_scenario, Scenario):
            raise ValueError(f"scenario must be a name or a Scenario, got {scenario!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if max_cycles is not None and (isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1):
            raise ValueError(f"max_cycles must be a positive integer, got {max_cycles!r}")
        self.render_mode = render_mode
        self.perturb = bool(perturb)
        self.T_g = max_cycles or self.base_scenario.T_g
        self.metadata = {**GoopEnv.metadata, "render_fps": max(1, round(1.0 / self.base_scenario.dt))}
        self.model = self.base_scenario.make_model()
        self.road = self.base_scenario.make_road()
        self.possible_agents = self.base_scenario.agents
        self.agents: list[str] = []
        self.agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        self._index = self.agent_index
        n, m, N = self.model.state_dim, self.model.control_dim, len(self.possible_agents)
        self._m, self._N = m, N
        players = self.base_scenario.players
        self.roles = np.array([1.0 if p.role == "ambulance" else 0.0 for p in players])
        self.goals = np.array([p.goal for p in players], dtype=float)
        self.directions = np.array([float(self.road.directions[p.lane]) for p in players])
        self.vehicle_box = _vehicle_box(self.base_scenario, self.model, self.road, self.T_g)
        self.speed_bound = self.model.speed_bound(*self.vehicle_box)
        self.scenario = self.base_scenario  # the episode's scenario (a variation when perturbing), set by reset
        self.observation_type = make_observation(observation or self.base_scenario.observation)
        self.action_type = make_action(action or self.base_scenario.action)
        self._observation_space = self.observation_type.space(self)
        self._action_space = self.action_type.space(self)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        v_low, v_high = self.vehicle_box
        self._state_low = np.append(np.tile(v_low, N), 0.0).astype(np.float32)
        self._state_high = np.append(np.tile(v_high, N), self.T_g * self.base_scenario.dt).astype(np.float32)
        self.state_space = spaces.Box(self._state_low, self._state_high, dtype=np.float32)
        # the rules of the step after the dynamics, shared with the batched env (goop_env.referee)
        self._referee = referee = Referee(self.base_scenario, self.model, self.road, self.T_g)
        # per player, the components its clip_bounds bound: (index, low, high), the step's fast path
        self._clips = []
        for ctx in referee.contexts:
            low, high = ctx.clip_bounds()
            self._clips.append([(k, float(low[k]), float(high[k])) for k in range(n)
                                if np.isfinite(low[k]) or np.isfinite(high[k])])
        self._vehicle_step = self.model._numeric_step  # model.step on lists of floats
        self._no_flags = [False] * N  # no collision, no vehicle off limits (a reset)
        self._low_list, self._high_list = self.model.control_low.tolist(), self.model.control_high.tolist()
        self._continuous = type(self.action_type) is ContinuousAction  # _validated_actions' fast path
        self._zero_control = [0.0] * m  # (never mutated: a shared row)
        self._rng = np.random.default_rng()
        self._renderer = None
        self.overlays: dict[str, dict[str, np.ndarray]] = {}
        self.x = self.scenario.initial_states(self.model)
        self.t = 0
        # an episode's start: (scenario, initial states, the trackers' start and ceiling), set by reset
        self._start: tuple[Any, ...] = (None,)

    # -- PettingZoo API ----------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        self._check_known(agent)
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        self._check_known(agent)
        return self._action_space

    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None):
        if seed is not None:
            self._rng = seeded_rng(seed)
        options = dict(options or {})  # other keys are ignored, as PettingZoo's API test expects
        perturb = bool(options.get("perturb", self.perturb))
        self.scenario = self.base_scenario.sample(self._rng) if perturb else self.base_scenario
        if self.scenario is not self._start[0]:  # a variation: its own start (the exact start: the last one)
            x = self.scenario.initial_states(self.model)
            spans = [self._referee.span(i, x_i) for i, x_i in enumerate(x)]
            self._start = (self.scenario, x, [float(s) for s, _ in spans], [float(c) for _, c in spans])
        _, x, start, ceiling = self._start
        self.x = x.copy()
        self.t = 0
        self.agents = list(self.possible_agents)
        self.overlays = {}
        self._applied, self._last_actions = [[0.0] * self._m] * self._N, None
        self.action_type.reset(self)
        self._trackers = Trackers(crossed=[False] * self._N, kept=[True] * self._N, start=start.copy(),
                                  ceiling=ceiling.copy())
        referee = self._referee
        zeros = [[0.0] * K for K in referee.K]
        infos = referee.report(self.x.tolist(), zeros, self._no_flags, self._no_flags, False, self._trackers)
        self._last_infos = infos
        return self._observations(), dict(zip(self.agents, infos))

    def step(self, actions: Mapping[str, Any]):
        """One step of every live agent (class docstring). The dynamics run per vehicle on lists of
        floats (for a few vehicles faster than arrays); everything after them is
        :class:`~goop_env.referee.Referee`'s, the batched env's rules too."""
        us = self._validated_actions(actions)
        step, rows = self._vehicle_step, self.x.tolist()
        xs = [step(rows[i], us[i]) for i in range(self._N)]  # python floats: fast for N small
        for x, clips in zip(xs, self._clips):  # each player's clip_bounds (top speed, no reversing)
            for k, lo, hi in clips:
                x[k] = lo if x[k] < lo else hi if x[k] > hi else x[k]
        self.x = np.array(xs)
        self._applied, self._last_actions = us, None
        self.t += 1
        referee, trackers, agents = self._referee, self._trackers, self.agents  # (every agent is live)
        collided, off_limits, violations, rewards = referee.judge(xs, us, trackers)
        crash = any(collided) or any(off_limits)  # a collision, or a centre beyond the drivable area
        truncate = self.t >= self.T_g
        infos = referee.report(xs, violations, collided, off_limits, crash or truncate, trackers, rewards)
        observations = self.observation_type.observe_all(self)  # (self._observations())
        terminations = dict.fromkeys(agents, crash)
        truncations = dict.fromkeys(agents, truncate)
        self._last_infos = infos
        rewards, infos = dict(zip(agents, rewards)), dict(zip(agents, infos))
        if crash or truncate:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state (``float32``, in :attr:`state_space`): every vehicle's state in
        ``possible_agents`` order, then the time [s]; shape ``(N * n + 1,)``. The exact joint
        state (``float64``) is :meth:`joint_state`."""
        s = np.append(self.x.ravel(), self.t * self.scenario.dt).astype(np.float32)
        return np.clip(s, self._state_low, self._state_high)

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from goop_env.rendering import Renderer

            self._renderer = Renderer(self)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- extras -----------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        return self.scenario.dt

    def joint_state(self) -> np.ndarray:
        """A copy of the joint state, shape ``(N, n)`` in ``possible_agents`` order."""
        return self.x.copy()

    @property
    def last_actions(self) -> np.ndarray:
        """The controls applied at the last step, clipped to the control box, ``(N, m)`` in
        ``possible_agents`` order (zeros after a reset)."""
        if self._last_actions is None:  # (built when read: many steps are never asked)
            self._last_actions = np.array(self._applied)
        return self._last_actions

    @property
    def last_violations(self) -> dict[str, np.ndarray]:
        """Every agent's ``violations`` info of the last step (zeros after a reset)."""
        return {a: info["violations"] for a, info in zip(self.possible_agents, self._last_infos)}

    def set_overlays(
        self,
        plans: Mapping[str, np.ndarray] | None = None,
        predictions: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        """Trajectories to draw on the next frames: ``plans[agent]`` (solid) and
        ``predictions[agent]`` (dashed), each an array of positions of shape ``(T, 2)`` [m]."""
        self.overlays = {
            "plans": {a: np.asarray(p, dtype=float) for a, p in (plans or {}).items()},
            "predictions": {a: np.asarray(p, dtype=float) for a, p in (predictions or {}).items()},
        }

    # -- helpers ----------------------------------------------------------------------------

    def _check_known(self, agent: Any) -> None:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; expected one of {self.possible_agents}")

    def _validated_actions(self, actions: Mapping[str, Any]) -> list[list[float]]:
        """The clipped controls ``(N, m)`` (lists of floats, zeros for agents without an action) of
        ``actions``, every agent and action validated first (a ``ValueError``)."""
        live = self.agents
        if self._continuous and type(actions) is dict and len(actions) == len(live):
            # the fast path: the continuous type's controls are the actions; float arrays of shape (m,)
            # for every live agent (as many distinct keys as live agents, each live)
            us = [self._zero_control] * self._N
            low, high, index, shape, isfinite = self._low_list, self._high_list, self._index, (self._m,), math.isfinite
            for agent, action in actions.items():
                if agent not in live or type(action) is not np.ndarray or action.shape != shape \
                        or action.dtype.kind != "f":
                    break  # anything else: the general path
                u = action.tolist()
                if not isfinite(sum(u)):  # a value that is not finite (or a sum beyond): the general path decides
                    break
                us[index[agent]] = [hi if v > hi else lo if v < lo else v for v, lo, hi in zip(u, low, high)]
            else:
                return us
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        for agent in actions:
            self._check_known(agent)
            if agent not in self.agents:
                raise ValueError(f"agent {agent!r} is done (episode over); call reset() before stepping it")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"missing action(s) for live agent(s) {missing}")
        us = self.action_type.controls(self, actions)
        low, high = self._low_list, self._high_list
        return [[hi if v > hi else lo if v < lo else v for v, lo, hi in zip(u, low, high)] for u in us]

    def _observations(self) -> dict[str, np.ndarray]:
        return self.observation_type.observe_all(self)


def joint_state(obs: np.ndarray, agent: str, agents: list[str], state_dim: int) -> np.ndarray:
    """Decode an observation of ``agent`` into the joint state, shape ``(N, state_dim)`` in
    ``agents`` order (the environment's ``possible_agents``)."""
    N = len(agents)
    obs = np.asarray(obs, dtype=float)
    if obs.shape != (N * (state_dim + 1) + 3,):
        raise ValueError(f"observation of agent {agent!r} has shape {obs.shape}, expected ({N * (state_dim + 1) + 3},)")
    vehicles = obs[: N * (state_dim + 1)].reshape(N, state_dim + 1)[:, :state_dim]
    i = agents.index(agent)
    order = [i] + [j for j in range(N) if j != i]
    out = np.empty_like(vehicles)
    out[order] = vehicles
    return out


def measured_state(env: Any, observation: np.ndarray, agent: str, agents: list[str], state_dim: int, dt: float
                   ) -> tuple[np.ndarray, int]:
    """What a policy of a game of complete information measures: the joint state ``(N, n)`` and
    the step ``t``. Read exactly from ``env`` (its ``joint_state()`` and ``t``) when the policy
    has the environment it acts in, whatever the observation type; else decoded from a ``full``
    observation of ``agent`` (:func:`joint_state`, ``float32`` precision; the time is its last
    entry)."""
    if env is not None and hasattr(env, "joint_state"):
        return env.joint_state(), int(env.t)
    x = joint_state(observation, agent, agents, state_dim)
    return x, int(round(float(np.asarray(observation)[-1]) / dt))


def parallel_env(scenario: str | Scenario = "highway", **kwargs: Any) -> GoopEnv:
    """The parallel environment (same as ``GoopEnv``)."""
    return GoopEnv(scenario, **kwargs)


def raw_env(scenario: str | Scenario = "highway", **kwargs: Any):
    """The AEC view of the parallel environment, without wrappers."""
    return parallel_to_aec_wrapper(GoopEnv(scenario, **kwargs))


def env(scenario: str | Scenario = "highway", **kwargs: Any):
    """The AEC environment (PettingZoo's conversion, with its order-enforcing wrapper)."""
    return parallel_to_aec(GoopEnv(scenario, **kwargs))


def _vehicle_box(scenario: Scenario, model: Any, road: Any, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``(low, high)``, each ``(n,)`` and finite, of every vehicle's state at every step of
    an episode of ``steps`` steps: from every player's initial states (any Monte Carlo
    variation) the states reachable in ``steps`` steps under any controls, clipped as the step
    clips them (``model.reachable_box``); the lateral position further to the drivable area
    widened by one step, since a vehicle that leaves it ends the episode. The union over the
    players (one box for every vehicle, so every agent has the same observation space)."""
    starts = scenario.initial_state_box(model)
    contexts = scenario.contexts(model, road)
    lows, highs = [], []
    for p, start_low, start_high in zip(scenario.players, *starts):
        bounds = contexts[p.name].clip_bounds()
        low, high = model.reachable_box(start_low, start_high, steps, bounds)
        # within an episode every state but the last is in the drivable area: one step beyond it
        inside_low, inside_high = low.copy(), high.copy()
        inside_low[1] = max(low[1], min(road.limit_low, start_low[1]))
        inside_high[1] = min(high[1], max(road.limit_high, start_high[1]))
        step_low, step_high = model.reachable_box(inside_low, inside_high, 1, bounds)
        low[1], high[1] = max(low[1], step_low[1]), min(high[1], step_high[1])
        lows.append(low)
        highs.append(high)
    return np.min(lows, axis=0), np.max(highs, axis=0)
