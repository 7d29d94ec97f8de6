"""The batched game: :class:`GoopVectorEnv`, B independent copies of
:class:`~goop_env.env.GoopEnv` advanced in one call with array operations
(:mod:`goop_env.vector` states its API, autoreset modes and seeding, and why it is the same game:
after the dynamics, the step is the single env's :class:`~goop_env.referee.Referee` on arrays)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from goop_env.actions import ActionType, make_action
from goop_env.env import GoopEnv, seeded_rng
from goop_env.observations import ObservationType, make_observation
from goop_env.referee import Referee, Trackers
from goop_env.scenarios import Scenario

__all__ = ["GoopVectorEnv"]

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
          "disabled": AutoresetMode.DISABLED}


class GoopVectorEnv:
    """B independent games of ordered preference, stepped together (:mod:`goop_env.vector`).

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
        self._N = N
        # the rules of the step after the dynamics, the single env's (goop_env.referee)
        self._referee = Referee(sc, self.model, self.road, self.T_g)
        bounds = [ctx.clip_bounds() for ctx in self._referee.contexts]
        self._clip_low = np.stack([b[0] for b in bounds], axis=1)[:, :, None]  # (n, N, 1)
        self._clip_high = np.stack([b[1] for b in bounds], axis=1)[:, :, None]
        self._clipped_components = [k for k in range(n) if np.isfinite(self._clip_low[k]).any()
                                    or np.isfinite(self._clip_high[k]).any()]
        # the episode's trackers, (N, B) each (goop_env.outcomes)
        self._trackers = Trackers(crossed=np.zeros((N, B), dtype=bool), kept=np.ones((N, B), dtype=bool),
                                  start=np.zeros((N, B)), ceiling=np.zeros((N, B)))
        self._u_low = self.model.control_low.reshape(-1, 1, 1)
        self._u_high = self.model.control_high.reshape(-1, 1, 1)
        self._start = sc.initial_states(self.model).T[:, :, None]  # (n, N, 1)
        self._start_spans = [self._referee.span(i, self._start[:, i, :]) for i in range(N)]  # (the exact start's)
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
        infos = self._reset_infos()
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
        B, N, referee = self.num_envs, self._N, self._referee
        X = self.model.step(self.X, U)
        for k in self._clipped_components:  # each player's clip_bounds, where they bound anything
            np.minimum(np.maximum(X[k], self._clip_low[k], out=X[k]), self._clip_high[k], out=X[k])
        self.X, self.t = X, self.t + 1
        xs = X.transpose(1, 0, 2)  # per agent (n, B)
        collided, off_limits, violations, rewards = referee.judge(xs, U.transpose(1, 0, 2), self._trackers)
        collided = np.zeros((N, B), dtype=bool) | np.array(collided)  # (N, B) (a vehicle alone collides with none)
        off_limits = np.array(off_limits)
        terminated = (collided | off_limits).any(axis=0)
        truncated = self.t >= self.T_g
        resetting = self._needs_reset if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        extra: dict[str, Any] | None = None
        if resetting is not None and resetting.any():  # NEXT_STEP: these games restart instead
            self._reset_games(resetting)
            for i in range(N):
                rewards[i][resetting] = 0.0
                for level in violations[i]:
                    level[resetting] = 0.0
            collided[:, resetting] = off_limits[:, resetting] = False
            terminated, truncated = terminated & ~resetting, truncated & ~resetting
        done = terminated | truncated
        observations = self._observations()
        infos = dict(zip(self.possible_agents,
                         referee.report(xs, violations, collided, off_limits, done, self._trackers, rewards, resetting)))
        rewards = dict(zip(self.possible_agents, rewards))
        self.last_reset = resetting if resetting is not None else np.zeros(B, dtype=bool)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if done.any():
                extra = {"final_obs": observations, "final_info": infos}
                self._reset_games(done)
                observations = self._observations()
                reset_infos = self._reset_infos()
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
            spans = [self._referee.span(i, self.X[:, i, games]) for i in range(self._N)]
        else:
            self.X[:, :, games] = self._start
            spans = self._start_spans
        self.t[games] = 0
        self.action_type.reset_batch(self, self.X, mask)
        trackers = self._trackers
        trackers.crossed[:, games] = False
        trackers.kept[:, games] = True
        for i, (start, ceiling) in enumerate(spans):
            trackers.start[i, games], trackers.ceiling[i, games] = start, ceiling

    def _observations(self) -> dict[str, np.ndarray]:
        out = self.observation_type.observe_batch(self, self.X, self.t)
        return {a: out[:, i] for i, a in enumerate(self.possible_agents)}

    def _reset_infos(self) -> dict[str, dict[str, np.ndarray]]:
        """Every agent's infos ``(B, ...)`` as at a reset (no violation, collision or outcome) at the
        current states; it marks the goal lines crossed."""
        N, B = self._N, self.num_envs
        zeros = [[np.zeros(B) for _ in range(K)] for K in self._referee.K]
        no = np.zeros((N, B), dtype=bool)
        infos = self._referee.report(self.X.transpose(1, 0, 2), zeros, no, no.copy(), np.zeros(B, dtype=bool),
                                     self._trackers)
        return dict(zip(self.possible_agents, infos))


def _column(mask: np.ndarray, value: np.ndarray) -> np.ndarray:
    """``mask`` ``(B,)`` shaped to broadcast against ``value`` ``(B, ...)``."""
    return mask.reshape((-1,) + (1,) * (np.ndim(value) - 1))

