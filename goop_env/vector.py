"""The same game batched: B independent copies of :class:`~goop_env.env.GoopEnv` advanced in one
call with array operations, and its learner views.

- :class:`GoopVectorEnv` ``(scenario, num_envs=B, observation=..., action=..., perturb=...)``:
  the PettingZoo-style batched multi-agent view. ``reset`` and ``step`` take and return dicts
  ``agent -> array`` with a leading axis of B games: actions ``(B, m)`` (``(B,)`` meta-actions),
  observations ``(B, *shape)``, rewards ``(B,)``, terminations and truncations ``(B,)``, and
  ``infos[agent]`` a dict of arrays ``(B, ...)`` with the single env's keys (``violations``
  ``(B, K)``, ``violations_padded`` ``(B, K_max)``, ``collision``, ``goal_distance``,
  ``goal_reached``, ``lane``, ``on_road``, ``off_limits``, ``progress``, ``outcome`` (``""``
  but at a game's last step), ``is_success``). Every agent is live in every game
  at every step (games restart on their own, or when reset: the autoreset mode below).
- :class:`GoopLearnerVecEnv`: a Gymnasium ``VectorEnv`` of one learning agent, the others driven
  by a batched policy (``others(game) -> {agent: (B, ...) actions}``, e.g.
  :class:`agents.scripted.BatchedScriptedDrivers`) or by per-game policies (:func:`per_env`,
  the slow path).
- :func:`sb3_vec_env`: the learner view as a Stable-Baselines3 ``VecEnv``
  (``PPO("MlpPolicy", sb3_vec_env(...))`` trains on it directly); its per-env info dicts carry
  the learner's ``violations`` ``(K,)``, ``progress``, ``outcome`` and ``is_success`` every step
  (at a game's last step that step's, what ``EvalCallback`` and ``VecMonitor`` read), and
  ``episode`` / ``terminal_observation`` / ``TimeLimit.truncated`` when the game ends.
  :func:`sb3_shared_vec_env` is the same for :class:`GoopSharedVecEnv`, per learner entry.

The learner views perturb by default (a Monte Carlo variation at every reset,
:data:`~goop_env.wrappers.LEARNER_PERTURB`); :class:`GoopVectorEnv`, like ``GoopEnv``, plays the
exact start unless ``perturb=True``.

Same game, exactly: the dynamics (``model.step`` on component-first arrays ``(n, N, B)``), each
player's clipping (``Context.clip_bounds``), the collision test (``preferences.colliding``), the
drivable area (``Road.within_limits``), the objectives' residuals and per-level violations
(``Preference.stage_violations``), the rewards (``Preference.reward`` and
:func:`~goop_env.outcomes.success_bonus`, :func:`~goop_env.outcomes.crash_penalty`), the goal rule (``preferences.goal_test``), the
observation and action types (their array paths) and the Monte Carlo variations
(``Scenario.sample_shifts`` / ``varied_starts``) are the single env's own definitions, evaluated
on arrays. On the same seeds and actions, B copies of ``GoopEnv`` give equal results (a test).

Seeding: ``reset(seed=s)`` seeds game ``i`` with ``s + i`` (its own generator, as
``GoopEnv.reset(seed=s + i)``); ``seed`` may also be a list of B seeds; later resets (autoreset
or ``reset()``) go on with each game's generator, as ``GoopEnv.reset()`` does.

Autoreset (Gymnasium's ``autoreset_mode``, in ``metadata["autoreset_mode"]``):

- ``"next_step"`` (``AutoresetMode.NEXT_STEP``, Gymnasium's default): a game that terminated or
  truncated is reset by the *next* ``step`` call, whose actions for it are ignored (but still
  validated); that step returns its reset observation and reset infos, reward 0 and
  ``terminated = truncated = False``.
- ``"same_step"`` (``AutoresetMode.SAME_STEP``, what SB3 expects): a game that ends is reset in
  the same call; the observation returned is the reset one, and ``infos[agent]`` adds
  ``final_obs`` ``(B, *shape)`` and ``final_info`` (the step's infos before the reset, dense
  ``(B, ...)`` arrays) with the masks ``_final_obs`` and ``_final_info`` (the games that ended).
- ``"disabled"`` (``AutoresetMode.DISABLED``): nothing restarts on its own; reset the games that
  ended with ``reset(options={"reset_mask": mask})`` (a ``(B,)`` bool array, as Gymnasium's
  ``SyncVectorEnv`` takes it) before the next ``step``, which otherwise raises ``ValueError``
  naming them.

``reset(options={"reset_mask": mask})`` works in every mode: only the games in ``mask`` restart
(with ``seed``, game ``i`` of the mask gets ``seed + i`` or ``seed[i]``); the others keep their
state, observation and infos (their last step's). ``metadata["autoreset_mode"]`` is the
``AutoresetMode``.

Bad input (as in the single env): a missing or unknown agent, a wrong shape, NaN or infinity in
any row, a discrete action out of range raises ``ValueError`` naming the agent (and the env
index of the first bad row) before anything changes.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from goop_env.actions import ActionType, OwnActions, make_action
from goop_env.env import GoopEnv, seeded_rng
from goop_env.observations import ObservationType, make_observation
from goop_env.outcomes import (crash_penalty, episode_outcome, progress, progress_span, remaining, success_bonus,
                               success_rule, top_level_kept)
from goop_env.preferences import colliding, goal_test
from goop_env.scenarios import Scenario
from goop_env.wrappers import LEARNER_PERTURB

__all__ = ["GoopVectorEnv", "GoopLearnerVecEnv", "GoopSharedVecEnv", "per_env", "sb3_vec_env", "sb3_shared_vec_env",
           "BatchedOthers", "OthersBuilder", "SB3_INFO_KEYS"]

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
          "disabled": AutoresetMode.DISABLED}

# the other agents of a learner view: called with the GoopVectorEnv before every step, returns
# {agent: (B, ...) actions} in the game's action type; an optional reset(mask) is called with
# the games (B,) that were reset
BatchedOthers = Callable[["GoopVectorEnv"], Mapping[str, np.ndarray]]


@dataclass(frozen=True)
class OthersBuilder:
    """A learner view's ``others`` built from its batched game: ``build(game) -> BatchedOthers``
    is called once, with the view's :class:`GoopVectorEnv` (e.g. batched scripted drivers, which
    read the game's agents and road: ``agents.base.batched_others_from``). Like every
    ``others``, it is a callable of the game: calling it builds."""

    build: Callable[[GoopVectorEnv], BatchedOthers]

    def __call__(self, game: GoopVectorEnv) -> BatchedOthers:
        return self.build(game)


class GoopVectorEnv:
    """B independent games of ordered preference, stepped together (module docstring).

    Args:
        scenario: a built-in scenario name or a :class:`Scenario`.
        num_envs: the number of games B.
        perturb: sample a Monte Carlo variation at every reset of a game (also
            ``reset(options={"perturb": ...})``); default False, the exact start, as ``GoopEnv``.
        max_cycles: overrides the scenario's game length ``T_g`` [steps].
        observation, action: the observation and action types (as :class:`GoopEnv`).
        autoreset_mode: ``"next_step"`` (default), ``"same_step"`` or ``"disabled"`` (or the
            ``AutoresetMode``).
    """

    def __init__(
        self,
        scenario: str | Scenario = "highway",
        num_envs: int = 1,
        *,
        perturb: bool = False,
        max_cycles: int | None = None,
        observation: str | ObservationType | None = None,
        action: str | ActionType | None = None,
        autoreset_mode: str | AutoresetMode = "next_step",
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        mode = _MODES.get(autoreset_mode, autoreset_mode) if isinstance(autoreset_mode, (str, AutoresetMode)) else None
        if mode not in _MODES.values():
            raise ValueError(f"autoreset_mode must be one of {sorted(_MODES)}, got {autoreset_mode!r}")
        # one single game is the template: its spaces, bounds and per-player arrays are the batch's
        single = GoopEnv(scenario, perturb=perturb, max_cycles=max_cycles, observation=observation, action=action)
        self.single = single
        self.num_envs = B = int(num_envs)
        self.autoreset_mode = mode
        self.metadata = {**single.metadata, "name": "goop_vector_v1", "autoreset_mode": mode}
        self.base_scenario = self.scenario = single.base_scenario
        self.perturb = single.perturb
        for name in ("T_g", "model", "road", "possible_agents", "agent_index", "roles", "goals", "directions",
                     "vehicle_box", "speed_bound", "state_space"):
            setattr(self, name, getattr(single, name))
        self.agents = list(self.possible_agents)
        self.observation_type = make_observation(single.observation_type)
        self.action_type = make_action(single.action_type)
        self._observation_space = self.observation_type.space(self)
        self._action_space = self.action_type.space(self)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        sc, n, N = self.base_scenario, self.model.state_dim, len(self.possible_agents)
        self._n, self._N = n, N
        contexts = sc.contexts(self.model, self.road)
        self._contexts = [contexts[p.name] for p in sc.players]
        self._prefs = [p.preference for p in sc.players]
        self._K_max = max(p.K for p in self._prefs)
        bounds = [c.clip_bounds() for c in self._contexts]
        self._clip_low = np.stack([b[0] for b in bounds], axis=1)[:, :, None]  # (n, N, 1)
        self._clip_high = np.stack([b[1] for b in bounds], axis=1)[:, :, None]
        self._clipped_components = [k for k in range(n) if np.isfinite(self._clip_low[k]).any()
                                    or np.isfinite(self._clip_high[k]).any()]
        self._goal_x = self.goals[:, 0:1]  # (N, 1): the goal lines
        self._direction = self.directions[:, None]
        self._goal_tol = np.array([[p.goal_tolerance] for p in self._prefs])
        self._goal_rule = np.array([[success_rule(p.role) == "goal"] for p in sc.players])  # (N, 1)
        self._top_speeds = [p.max_speed for p in sc.players]
        self._crossed = np.zeros((N, B), dtype=bool)  # the episode's trackers (:mod:`goop_env.outcomes`)
        self._top_kept = np.ones((N, B), dtype=bool)
        self._span = np.zeros((2, N, B))  # the remaining distances [m] at the start and at the ceiling
        self._running = np.full((N, B), "", dtype="<U9")  # the outcome of games that go on (read-only)
        self._running.flags.writeable = False
        self._u_low = self.model.control_low.reshape(-1, 1, 1)
        self._u_high = self.model.control_high.reshape(-1, 1, 1)
        self._start = sc.initial_states(self.model).T[:, :, None]  # (n, N, 1)
        self._rngs = [np.random.default_rng() for _ in range(B)]
        self.X = np.repeat(self._start, B, axis=2)
        self.t = np.zeros(B, dtype=np.int64)
        self._needs_reset = np.zeros(B, dtype=bool)
        self.last_reset = np.zeros(B, dtype=bool)  # the games the last reset/step call reset
        self._episode_perturb = self.perturb
        self._last_infos: dict[str, dict[str, np.ndarray]] | None = None

    # -- the API ------------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        return self.base_scenario.dt

    def observation_space(self, agent: str) -> gym.spaces.Space:
        """The single-game observation space of ``agent`` (the same object for every agent)."""
        self._check_known(agent)
        return self._observation_space

    def action_space(self, agent: str) -> gym.spaces.Space:
        self._check_known(agent)
        return self._action_space

    def reset(self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None):
        """Reset every game, or the games ``options["reset_mask"]``; ``seed``: game ``i`` gets
        ``seed + i`` (or ``seed[i]`` from a list). ``options["perturb"]`` overrides ``perturb``
        from now on."""
        options = dict(options or {})
        mask = self._reset_mask(options.pop("reset_mask")) if "reset_mask" in options else None
        games = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        if seed is not None:
            if np.isscalar(seed):
                seeded_rng(seed)  # the same check as a single game's, before int() could truncate it
                seeds = [int(seed) + i for i in range(self.num_envs)]
            else:
                seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
            rngs = {g: seeded_rng(seeds[g]) for g in np.flatnonzero(games)}  # every seed checked before any is used
            for g, rng in rngs.items():
                self._rngs[g] = rng
        self._episode_perturb = bool(options.get("perturb", self.perturb))
        self._reset_games(games)
        self._needs_reset[games] = False
        self.last_reset = games
        infos = self._infos(self._zeros_violations(), None, None)
        if mask is not None and self._last_infos is not None:
            infos = {a: {k: np.where(_column(mask, v), v, self._last_infos[a][k]) for k, v in info.items()}
                     for a, info in infos.items()}
        self._last_infos = infos
        return self._observations(), infos

    def step(self, actions: Mapping[str, Any]):
        """Step every game (module docstring: autoreset); returns dicts ``agent -> (B, ...)``."""
        if self.autoreset_mode == AutoresetMode.DISABLED and self._needs_reset.any():
            raise ValueError(f"game(s) {np.flatnonzero(self._needs_reset).tolist()} ended (autoreset_mode disabled); "
                             "reset them with reset(options={'reset_mask': mask}) before step()")
        U = self._validated_controls(actions)
        B = self.num_envs
        X = self.model.step(self.X, U)
        for k in self._clipped_components:  # each player's clip_bounds, where they bound anything
            np.minimum(np.maximum(X[k], self._clip_low[k], out=X[k]), self._clip_high[k], out=X[k])
        self.X, self.t = X, self.t + 1
        collided = np.zeros((self._N, B), dtype=bool) | np.array(colliding(
            X.transpose(1, 0, 2), self.base_scenario.collision_radius, self.base_scenario.collision_width))
        off_limits = ~self.road.within_limits(X[1])
        crashed = collided | off_limits
        violations, rewards = [], {}
        for i, a in enumerate(self.possible_agents):
            pref = self._prefs[i]
            v = pref.stage_violations(self._contexts[i], X[:, i, :], U[:, i, :])
            reward = pref.reward(v)
            rewards[a] = reward - crashed[i] * crash_penalty(pref.K, self.T_g)
            violations.append(np.stack(v, axis=1))
            self._top_kept[i] &= top_level_kept(v[0])
        terminated = crashed.any(axis=0)
        truncated = self.t >= self.T_g
        resetting = self._needs_reset if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        extra: dict[str, Any] | None = None
        if resetting is not None and resetting.any():  # NEXT_STEP: these games restart instead
            self._reset_games(resetting)
            for i, a in enumerate(self.possible_agents):
                rewards[a][resetting] = 0.0
                violations[i][resetting] = 0.0
            collided[:, resetting] = off_limits[:, resetting] = False
            terminated, truncated = terminated & ~resetting, truncated & ~resetting
        done = terminated | truncated
        observations = self._observations()
        crossed = self._crossed.copy()
        infos = self._infos(violations, collided, off_limits, done)
        newly = self._crossed & ~crossed & self._goal_rule  # (N, B): the goal lines crossed at this step
        if resetting is not None:
            newly &= ~resetting
        for i, a in enumerate(self.possible_agents):
            if newly[i].any():
                rewards[a] = rewards[a] + newly[i] * success_bonus(self._prefs[i].K, self.T_g)
        self.last_reset = resetting if resetting is not None else np.zeros(B, dtype=bool)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if done.any():
                extra = {"final_obs": observations, "final_info": infos}
                self._reset_games(done)
                observations = self._observations()
                reset_infos = self._infos(self._zeros_violations(), None, None)
                infos = {a: {k: np.where(_column(done, v), reset_infos[a][k], v) for k, v in info.items()}
                         for a, info in infos.items()}
                for a in self.possible_agents:
                    infos[a].update(final_obs=extra["final_obs"][a], _final_obs=done,
                                    final_info=extra["final_info"][a], _final_info=done)
            self.last_reset = done
        else:
            self._needs_reset = done
        self._last_infos = infos
        term = {a: terminated for a in self.possible_agents}
        trunc = {a: truncated for a in self.possible_agents}
        return observations, rewards, term, trunc, infos

    def state(self) -> np.ndarray:
        """Every game's global state, ``(B, N * n + 1)`` ``float32`` (as ``GoopEnv.state``)."""
        s = np.concatenate([self.X.transpose(2, 1, 0).reshape(self.num_envs, -1), (self.t * self.dt)[:, None]], axis=1)
        return np.clip(s.astype(np.float32), self.state_space.low, self.state_space.high)

    def joint_state(self) -> np.ndarray:
        """A copy of the joint states, ``(B, N, n)`` in ``possible_agents`` order."""
        return self.X.transpose(2, 1, 0).copy()

    def close(self) -> None:
        self.single.close()

    # -- helpers ----------------------------------------------------------------------------

    def _reset_mask(self, mask: Any) -> np.ndarray:
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
            raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({self.num_envs},), got {mask!r}")
        if not mask.any():
            raise ValueError("options['reset_mask'] resets no game (all False)")
        return mask.copy()

    def _check_known(self, agent: Any) -> None:
        if agent not in self.agent_index:
            raise ValueError(f"unknown agent {agent!r}; expected one of {self.possible_agents}")

    def _validated_controls(self, actions: Mapping[str, Any]) -> np.ndarray:
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict agent -> (num_envs, ...) array, got {type(actions).__name__}")
        for agent in actions:
            self._check_known(agent)
        missing = [a for a in self.possible_agents if a not in actions]
        if missing:
            raise ValueError(f"missing action(s) for agent(s) {missing}")
        U = self.action_type.controls_batch(self, actions, self.X)
        return np.minimum(np.maximum(U, self._u_low, out=U), self._u_high, out=U)

    def _reset_games(self, mask: np.ndarray) -> None:
        """Start a new episode in the games ``mask`` ``(B,)``: each game's variation drawn from its
        own generator when perturbing (in game order), as ``GoopEnv.reset`` draws it."""
        games = np.flatnonzero(mask)
        if self._episode_perturb:
            sc = self.base_scenario
            shifts = np.array([sc.sample_shifts(self._rngs[g]) for g in games])  # (k, N, 3)
            starts = self.model.state_from_velocity(*sc.varied_starts(shifts))  # (n, k, N)
            self.X[:, :, games] = starts.transpose(0, 2, 1)
        else:
            self.X[:, :, games] = self._start
        self.t[games] = 0
        self.action_type.reset_batch(self, self.X, mask)
        self._crossed[:, games] = False
        self._top_kept[:, games] = True
        distance = goal_test(self.X[0][:, games], self._goal_x, self._direction, self._goal_tol)[0]  # (N, k)
        speed = self.model.speed(self.X[:, :, games])
        for i, top in enumerate(self._top_speeds):
            self._span[:, i, games] = progress_span(self.model, distance[i], speed[i], self._goal_tol[i], self.T_g, top)

    def _observations(self) -> dict[str, np.ndarray]:
        out = self.observation_type.observe_batch(self, self.X, self.t)
        return {a: out[:, i] for i, a in enumerate(self.possible_agents)}

    def _zeros_violations(self) -> list[np.ndarray]:
        return [np.zeros((self.num_envs, p.K)) for p in self._prefs]

    def _infos(self, violations: list[np.ndarray], collided: np.ndarray | None, off_limits: np.ndarray | None,
               ending: np.ndarray | None = None) -> dict[str, dict[str, np.ndarray]]:
        """Every agent's infos ``(B, ...)`` at the current states; None flags: all False
        (``ending``: the games whose episode ends at this step, which decide their outcomes); it
        also marks the goal lines crossed once they are."""
        X, B = self.X, self.num_envs
        distance, reached = goal_test(X[0], self._goal_x, self._direction, self._goal_tol)
        self._crossed |= reached
        lane, on_road = self.road.lane_at(X[0], X[1]), self.road.on_road(X[1])
        no = np.zeros((self._N, B), dtype=bool)
        collided = no if collided is None else collided
        off_limits = no if off_limits is None else off_limits
        gained = progress(remaining(distance, self._goal_tol), self._span[0], self._span[1])
        if ending is None or not ending.any():  # (the common case: no game ends at this step)
            outcome, succeeded = self._running, no
        else:
            success = np.where(self._goal_rule, self._crossed, self._top_kept)
            outcome = np.where(ending, episode_outcome(collided, off_limits, success), "")
            succeeded = outcome == "success"
        infos = {}
        for i, a in enumerate(self.possible_agents):
            v = violations[i]
            padded = v if v.shape[1] == self._K_max else np.concatenate(
                [v, np.zeros((B, self._K_max - v.shape[1]))], axis=1)
            infos[a] = {"violations": v, "violations_padded": padded, "collision": collided[i],
                        "goal_distance": distance[i], "goal_reached": reached[i], "lane": lane[i],
                        "on_road": on_road[i], "off_limits": off_limits[i], "progress": gained[i],
                        "outcome": outcome[i], "is_success": succeeded[i]}
        return infos


def _column(mask: np.ndarray, value: np.ndarray) -> np.ndarray:
    """``mask`` ``(B,)`` shaped to broadcast against ``value`` ``(B, ...)``."""
    return mask.reshape((-1,) + (1,) * (np.ndim(value) - 1))


class per_env:
    """The slow path for a learner view's other agents: per-game policies. ``build(game)``
    returns ``{agent: Policy}`` for one :class:`GoopEnv` (e.g. ``agents.base.others_from(...)``);
    it is called for B mirror games, whose joint state and time follow the batched game's before
    every step (the policies read them, as in the single env), and each policy acts on its game's
    observation."""

    def __init__(self, build: Callable[[GoopEnv], Mapping[str, Any]]):
        self.build = build
        self._games: list[GoopEnv] = []
        self._policies: list[dict[str, Any]] = []

    def __call__(self, game: GoopVectorEnv) -> dict[str, np.ndarray]:
        if not self._games:
            self._setup(game)
        observations = game.observation_type.observe_batch(game, game.X, game.t)
        actions: dict[str, list[Any]] = {}
        for g, (mirror, policies) in enumerate(zip(self._games, self._policies)):
            mirror.x, mirror.t = game.X[:, :, g].T.copy(), int(game.t[g])
            _mirror_action_state(game, mirror, g)
            for agent, policy in policies.items():
                actions.setdefault(agent, []).append(policy.act(observations[g, game.agent_index[agent]]))
        return {a: np.asarray(v) for a, v in actions.items()}

    def reset(self, mask: np.ndarray, seeds: np.ndarray | None = None) -> None:
        for g in np.flatnonzero(mask):
            for policy in self._policies[g].values() if self._policies else ():
                policy.reset(None if seeds is None else int(seeds[g]))

    def _setup(self, game: GoopVectorEnv) -> None:
        for _ in range(game.num_envs):
            mirror = GoopEnv(game.base_scenario, max_cycles=game.T_g, observation=game.observation_type,
                             action=game.action_type)
            mirror.reset()
            self._games.append(mirror)
            self._policies.append(dict(self.build(mirror)))
        for policies in self._policies:
            for policy in policies.values():
                policy.reset(None)


def _mirror_action_state(game: GoopVectorEnv, mirror: GoopEnv, g: int) -> None:
    """A stateful action type's state (the meta-actions' targets) of game ``g`` into its mirror."""
    lane = getattr(game.action_type, "_lane", None)
    if lane is not None:
        mirror.action_type._lane, mirror.action_type._speed = lane[:, g:g + 1].copy(), game.action_type._speed[:, g:g + 1].copy()


class GoopLearnerVecEnv(VectorEnv):
    """One agent of B batched games learns; the others follow ``others`` (module docstring).

    A Gymnasium ``VectorEnv``: ``step(actions)`` with actions ``(B, m)`` (``(B,)`` for
    meta-actions) returns observations ``(B, *shape)``, rewards, terminations and truncations
    ``(B,)`` and the learner's infos (a dict of arrays ``(B, ...)``). Spaces, reward, termination
    and the optional progress shaping are :class:`~goop_env.wrappers.SingleAgentEnv`'s (unit
    actions by default).

    Args:
        scenario, num_envs, perturb, max_cycles, observation, action, autoreset_mode: as
            :class:`GoopVectorEnv`, but ``action`` default ``"unit"`` and ``perturb`` default
            :data:`~goop_env.wrappers.LEARNER_PERTURB` (true: a Monte Carlo variation at every
            reset of a game, as every learner view; False: the exact start).
        agent: the learner's agent id.
        others: ``others(game) -> {agent: (B, ...) actions}`` for every other agent (optionally
            with ``reset(mask)``; :class:`per_env` for per-game policies), or an
            :class:`OthersBuilder` building one from the :class:`GoopVectorEnv`.
        progress_shaping, shaping_gamma, learner_action, goal_bonus: as
            :class:`~goop_env.wrappers.SingleAgentEnv`.
    """

    def __init__(
        self,
        scenario: str | Scenario,
        agent: str,
        others: BatchedOthers | OthersBuilder,
        num_envs: int = 1,
        *,
        perturb: bool = LEARNER_PERTURB,
        max_cycles: int | None = None,
        observation: str | ObservationType | None = None,
        action: str | ActionType = "unit",
        autoreset_mode: str | AutoresetMode = "next_step",
        progress_shaping: float = 0.0,
        shaping_gamma: float = 1.0,
        learner_action: str | ActionType | None = None,
        goal_bonus: float = 0.0,
    ):
        from goop_env.wrappers import check_training_reward

        check_training_reward(progress_shaping, shaping_gamma, goal_bonus)
        self.goal_bonus = float(goal_bonus)
        self.game = GoopVectorEnv(scenario, num_envs, perturb=perturb, max_cycles=max_cycles, observation=observation,
                                  action=action, autoreset_mode=autoreset_mode)
        if agent not in self.game.possible_agents:
            raise ValueError(f"unknown learner agent {agent!r}; expected one of {self.game.possible_agents}")
        self.agent, self._learner = agent, self.game.agent_index[agent]
        self.other_agents = [a for a in self.game.possible_agents if a != agent]
        self.others = _built_others(others, self.game)
        self.progress_shaping, self.shaping_gamma = float(progress_shaping), float(shaping_gamma)
        self.num_envs = self.game.num_envs
        self.metadata = {"autoreset_mode": self.game.autoreset_mode, "render_fps": self.game.metadata["render_fps"]}
        self.single_observation_space = self.game.observation_space(agent)
        # the learner's own action type, when it is not the game's (goop_env.actions.OwnActions)
        self.own_actions = None if learner_action is None else OwnActions(learner_action, self.game)
        self.single_action_space = self.game.action_space(agent) if self.own_actions is None else self.own_actions.space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.low, self.high = self.game.model.control_low, self.game.model.control_high
        self._distance = np.zeros(self.num_envs)

    def reset(self, *, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None):
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(np.ravel(seed)[0]))
        observations, infos = self.game.reset(seed=seed, options=options)
        _reset_others(self.others, self.game.last_reset)  # every game, or the reset_mask's
        if self.own_actions is not None:
            self.own_actions.reset(self.game, self.game.X, self.game.last_reset)
        info = infos[self.agent]
        self._distance = info["goal_distance"].copy()
        paid = getattr(self, "_bonus_paid", None)  # (a reset_mask restarts only some games)
        self._bonus_paid = np.zeros(self.num_envs, dtype=bool) if paid is None else paid & ~self.game.last_reset
        return observations[self.agent], info

    def step(self, actions: Any):
        joint = _others_actions(self.others, self.game, self.other_agents, f"learner {self.agent!r}")
        joint[self.agent] = actions if self.own_actions is None else \
            self.own_actions.to_game(self.game, self.agent, actions, self.game.X)
        observations, rewards, terminations, truncations, infos = self.game.step(joint)
        info = infos[self.agent]
        reward = rewards[self.agent]
        # the games that restarted at this step in next-step autoreset (their step is the reset: no training terms)
        restarted = self.game.last_reset if self.game.autoreset_mode == AutoresetMode.NEXT_STEP else None
        if self.progress_shaping > 0.0:
            stepped = info.get("final_info", info)["goal_distance"]  # the step's distance (before a same-step reset)
            shaped = reward + self.progress_shaping * (self._distance - self.shaping_gamma * stepped)
            reward = shaped if restarted is None else np.where(restarted, 0.0, shaped)
            info = {**info, "env_reward": rewards[self.agent]}
            self._distance = info["goal_distance"].copy()
        if self.goal_bonus > 0.0:
            stepped = info.get("final_info", info)["goal_reached"]  # the step's (before a same-step reset)
            pay = stepped & ~self._bonus_paid if restarted is None else stepped & ~self._bonus_paid & ~restarted
            reward = reward + self.goal_bonus * pay
            self._bonus_paid = (self._bonus_paid | pay) & ~self.game.last_reset
            info = {**info, "env_reward": rewards[self.agent]}
        _reset_others(self.others, self.game.last_reset)
        if self.own_actions is not None and self.game.last_reset.any():
            self.own_actions.reset(self.game, self.game.X, self.game.last_reset)
        return observations[self.agent], reward, terminations[self.agent], truncations[self.agent], info

    def close(self, **kwargs: Any) -> None:
        self.game.close()


def sb3_vec_env(scenario: str | Scenario, agent: str, others: Any, num_envs: int = 1, **kwargs: Any):
    """The learner view as a Stable-Baselines3 ``VecEnv`` (same-step autoreset, as SB3 expects):
    ``infos`` is a list of B dicts, one per game, each with the learner's step keys
    :data:`SB3_INFO_KEYS`: ``violations`` (its own ``(K,)`` array), ``progress`` (``float``, 0..1),
    ``outcome`` (``str``, ``""`` but at the game's last step) and ``is_success`` (``bool``), at a
    game's last step those of that step (before the same-step reset), so SB3's ``EvalCallback``
    and ``VecMonitor(info_keywords=("is_success", "outcome", "progress"))`` read them. The games
    that ended also carry ``terminal_observation``, ``TimeLimit.truncated`` and ``episode``
    (return ``r``, length ``l`` and wall time ``t`` since construction, as SB3's ``Monitor``
    records them; the reward as given to the learner, shaping included). ``kwargs`` go to
    :class:`GoopLearnerVecEnv` (which perturbs by default: ``perturb=False`` for the exact
    start)."""
    return _sb3_wrap(GoopLearnerVecEnv(scenario, agent, others, num_envs, autoreset_mode="same_step", **kwargs))


SB3_INFO_KEYS = ("violations", "progress", "outcome", "is_success")
"""The learner's step keys in every per-env info dict of the SB3 ``VecEnv`` views."""


def _sb3_wrap(learner: Any) -> Any:
    """SB3's ``VecEnv`` over a learner view in same-step autoreset (:class:`GoopLearnerVecEnv` or
    :class:`GoopSharedVecEnv`: ``step`` gives ``info["final_obs"]`` and ``info["final_info"]``
    for the entries that ended)."""
    return _sb3_class()(learner)


@functools.cache
def _sb3_class() -> type:
    """The SB3 ``VecEnv`` class of the learner views, built once (SB3 imported on first use), so
    that every view is of one type (``EvalCallback`` compares the training and eval env's)."""
    from stable_baselines3.common.vec_env import VecEnv

    class GoopSB3VecEnv(VecEnv):
        """SB3's ``VecEnv`` over a goop learner view (see :func:`sb3_vec_env`)."""

        def __init__(self, learner: Any) -> None:
            self.learner = learner
            super().__init__(learner.num_envs, learner.single_observation_space, learner.single_action_space)
            self._seed: int | None = None
            self._actions: Any = None
            self._returns, self._lengths = np.zeros(self.num_envs), np.zeros(self.num_envs, dtype=int)
            self._start = time.time()

        def reset(self):
            observations, _ = self.learner.reset(seed=self._seed)
            self._seed = None
            self._returns[:], self._lengths[:] = 0.0, 0
            return observations.copy()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self):
            observations, rewards, terminations, truncations, info = self.learner.step(self._actions)
            self._returns += rewards
            self._lengths += 1
            dones = terminations | truncations
            # the learner's step keys per env (a copy of violations: its rows are not the env's arrays)
            infos: list[dict[str, Any]] = [
                {"violations": v, "progress": p, "outcome": o, "is_success": s} for v, p, o, s in
                zip(info["violations"].copy(), info["progress"].tolist(), info["outcome"].tolist(),
                    info["is_success"].tolist())]
            elapsed = round(time.time() - self._start, 6)
            final = info.get("final_info")
            for g in np.flatnonzero(dones):  # a game that ended: its last step's keys (before the reset)
                infos[g] = {"violations": final["violations"][g].copy(), "progress": float(final["progress"][g]),
                            "outcome": str(final["outcome"][g]), "is_success": bool(final["is_success"][g]),
                            "terminal_observation": info["final_obs"][g].copy(),
                            "TimeLimit.truncated": bool(truncations[g] and not terminations[g]),
                            "episode": {"r": float(self._returns[g]), "l": int(self._lengths[g]), "t": elapsed}}
            self._returns[dones], self._lengths[dones] = 0.0, 0
            return observations.copy(), rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            self.learner.close()

        def seed(self, seed: int | None = None) -> list[int | None]:
            self._seed = seed
            return [None if seed is None else seed + i for i in range(self.num_envs)]

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self.learner, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self.learner, attr_name, value)

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
            return [getattr(self.learner, method_name)(*args, **kwargs)] * len(self._indices(indices))

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            from stable_baselines3.common.monitor import Monitor

            return [wrapper_class is Monitor] * len(self._indices(indices))  # it records episodes as Monitor does

        def _indices(self, indices: Any) -> list[int]:
            if indices is None:
                return list(range(self.num_envs))
            return [indices] if isinstance(indices, int) else list(indices)

    return GoopSB3VecEnv


class GoopSharedVecEnv(VectorEnv):
    """Several agents of B batched games learn with one shared policy (parameter sharing); the
    others follow ``others``, as in :class:`GoopLearnerVecEnv`.

    A Gymnasium ``VectorEnv`` of ``E = B * L`` entries for the ``L`` learners ``agents``: entry
    ``g * L + j`` is learner ``agents[j]`` of game ``g``. ``step(actions)`` takes ``(E, m)``
    actions (``(E,)`` meta-actions) and returns each entry's own observation (its own point of
    view: with ``kinematics`` or ``occupancy`` the ego frame of its lane, so cars driving either
    way look alike), its own environment reward (the game's, no shaping), the game's terminations
    and truncations repeated for its learners, and infos as dicts of ``(E, ...)`` arrays (in
    same-step autoreset ``final_obs`` and ``final_info`` for the entries whose game ended). The
    learners need identical observation and action spaces (every goop type gives them).

    Args:
        scenario, num_envs, perturb, max_cycles, observation, action, autoreset_mode: as
            :class:`GoopLearnerVecEnv` (``num_envs`` counts games, B).
        agents: the learning agents (at least one, all different).
        others: the other agents' actions, as :class:`GoopLearnerVecEnv`'s ``others`` (e.g.
            :class:`per_env` for a planner per game); None when ``agents`` are all the agents.
    """

    def __init__(
        self,
        scenario: str | Scenario,
        agents: Sequence[str],
        others: BatchedOthers | OthersBuilder | None,
        num_envs: int = 1,
        *,
        perturb: bool = LEARNER_PERTURB,
        max_cycles: int | None = None,
        observation: str | ObservationType | None = None,
        action: str | ActionType = "unit",
        autoreset_mode: str | AutoresetMode = "next_step",
    ):
        self.game = GoopVectorEnv(scenario, num_envs, perturb=perturb, max_cycles=max_cycles, observation=observation,
                                  action=action, autoreset_mode=autoreset_mode)
        agents = list(agents) if not isinstance(agents, str) else [agents]
        unknown = [a for a in agents if a not in self.game.possible_agents]
        if not agents or unknown or len(set(agents)) != len(agents):
            raise ValueError(f"learner agents must be distinct agents of {self.game.possible_agents}, got {agents!r}")
        self.agents = agents
        self.other_agents = [a for a in self.game.possible_agents if a not in agents]
        if others is None and self.other_agents:
            raise ValueError(f"no policy for the other agent(s) {self.other_agents}")
        self.others = _built_others(others, self.game)
        self.games, self.learners = self.game.num_envs, len(agents)
        self.num_envs = self.games * self.learners
        self.metadata = {"autoreset_mode": self.game.autoreset_mode, "render_fps": self.game.metadata["render_fps"]}
        self.single_observation_space = self.game.observation_space(agents[0])
        self.single_action_space = self.game.action_space(agents[0])
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.low, self.high = self.game.model.control_low, self.game.model.control_high

    def entries(self, per_game: np.ndarray) -> np.ndarray:
        """A per-game array ``(B, ...)`` repeated for each game's learners ``(E, ...)``."""
        return np.repeat(per_game, self.learners, axis=0)

    def reset(self, *, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None):
        """As :meth:`GoopVectorEnv.reset` (``seed``: game ``i`` gets ``seed + i``; a
        ``reset_mask`` is per game, ``(B,)``)."""
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(np.ravel(seed)[0]))
        observations, infos = self.game.reset(seed=seed, options=options)
        _reset_others(self.others, self.game.last_reset)
        return self._stack(observations), self._stack(infos)

    def step(self, actions: Any):
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must have a leading axis of {self.num_envs} entries "
                             f"({self.games} games x {self.learners} learners), got shape {actions.shape}")
        joint = _others_actions(self.others, self.game, self.other_agents, f"learners {self.agents}")
        per_game = actions.reshape((self.games, self.learners) + actions.shape[1:])
        for j, agent in enumerate(self.agents):
            joint[agent] = per_game[:, j]
        observations, rewards, terminations, truncations, infos = self.game.step(joint)
        _reset_others(self.others, self.game.last_reset)
        return (self._stack(observations), self._stack(rewards), self.entries(terminations[self.agents[0]]),
                self.entries(truncations[self.agents[0]]), self._stack(infos))

    def close(self, **kwargs: Any) -> None:
        self.game.close()

    def _stack(self, per_agent: Mapping[str, Any]) -> Any:
        """``{agent: (B, ...)}`` of the learners as ``(E, ...)`` entries (game-major); a dict of
        such dicts (the infos) key by key."""
        first = per_agent[self.agents[0]]
        if isinstance(first, Mapping):
            return {k: self._stack({a: per_agent[a][k] for a in self.agents}) for k in first}
        stacked = np.stack([np.asarray(per_agent[a]) for a in self.agents], axis=1)  # (B, L, ...)
        return stacked.reshape((self.num_envs,) + stacked.shape[2:])


def sb3_shared_vec_env(scenario: str | Scenario, agents: Sequence[str], others: Any, num_envs: int = 1,
                       **kwargs: Any):
    """The shared learner view :class:`GoopSharedVecEnv` as a Stable-Baselines3 ``VecEnv`` of
    ``num_envs * len(agents)`` entries (one policy acts for every learner of every game), as
    :func:`sb3_vec_env` (same-step autoreset; per entry its learner's :data:`SB3_INFO_KEYS` every
    step and, when its game ends, ``episode`` with that learner's own return)."""
    return _sb3_wrap(GoopSharedVecEnv(scenario, agents, others, num_envs, autoreset_mode="same_step", **kwargs))


def _built_others(others: Any, game: GoopVectorEnv) -> Any:
    """A learner view's ``others``: as given, or built from the batched ``game`` when it is an
    :class:`OthersBuilder`."""
    return others.build(game) if isinstance(others, OthersBuilder) else others


def _others_actions(others: Any, game: GoopVectorEnv, other_agents: Sequence[str], learners: str) -> dict[str, Any]:
    """The other agents' actions ``{agent: (B, ...)}`` for this step (none when ``others`` is
    None); ``ValueError`` naming ``learners`` when ``others`` acts for an agent that is not one of
    ``other_agents``."""
    joint = dict(others(game)) if others is not None else {}
    unknown = sorted(set(joint) - set(other_agents))
    if unknown:
        raise ValueError(f"others gave actions for {unknown}, which are not other agents of {learners}")
    return joint


def _reset_others(others: Any, mask: np.ndarray) -> None:
    """Reset ``others`` (if it has ``reset(mask)``) for the games ``mask`` ``(B,)`` that restarted."""
    reset = getattr(others, "reset", None)
    if reset is not None and mask.any():
        reset(mask)
