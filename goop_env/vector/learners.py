"""The learner views of the batched game (:mod:`goop_env.vector` states what they are):
:class:`GoopLearnerVecEnv` (one agent learns, the others follow ``others``), :class:`GoopSharedVecEnv`
(several agents learn with one shared policy) and :class:`per_env`, the other agents as per-game
policies (the slow path)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from goop_env.actions import ActionType, OwnActions
from goop_env.env import GoopEnv
from goop_env.observations import ObservationType
from goop_env.scenarios import Scenario
from goop_env.vector.game import GoopVectorEnv
from goop_env.wrappers import LEARNER_PERTURB

__all__ = ["GoopLearnerVecEnv", "GoopSharedVecEnv", "per_env", "BatchedOthers", "OthersBuilder"]

# the other agents of a learner view: called with the GoopVectorEnv before every step, returns
# {agent: (B, ...) actions} in the game's action type; an optional reset(mask) is called with
# the games (B,) that were reset
BatchedOthers = Callable[[GoopVectorEnv], Mapping[str, np.ndarray]]


@dataclass(frozen=True)
class OthersBuilder:
    """A learner view's ``others`` built from its batched game: ``build(game) -> BatchedOthers``
    is called once, with the view's :class:`GoopVectorEnv` (e.g. batched scripted drivers, which
    read the game's agents and road: ``agents.base.batched_others_from``). Like every
    ``others``, it is a callable of the game: calling it builds."""

    build: Callable[[GoopVectorEnv], BatchedOthers]

    def __call__(self, game: GoopVectorEnv) -> BatchedOthers:
        return self.build(game)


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
    """One agent of B batched games learns; the others follow ``others`` (:mod:`goop_env.vector`).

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
