"""The learner views as Stable-Baselines3 ``VecEnv`` objects: :func:`sb3_vec_env` (one learner,
:class:`~goop_env.vector.GoopLearnerVecEnv`) and :func:`sb3_shared_vec_env` (shared learners,
:class:`~goop_env.vector.GoopSharedVecEnv`), both of the class :class:`GoopSB3VecEnv`.

Importing this module imports stable-baselines3 (and torch); :mod:`goop_env.vector` loads it on
the first use of one of its names.
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from goop_env.scenarios import Scenario
from goop_env.vector.learners import GoopLearnerVecEnv, GoopSharedVecEnv

__all__ = ["GoopSB3VecEnv", "sb3_vec_env", "sb3_shared_vec_env", "SB3_INFO_KEYS"]

SB3_INFO_KEYS = ("violations", "progress", "outcome", "is_success")
"""The learner's step keys in every per-env info dict of the SB3 ``VecEnv`` views."""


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
    return GoopSB3VecEnv(GoopLearnerVecEnv(scenario, agent, others, num_envs, autoreset_mode="same_step", **kwargs))


def sb3_shared_vec_env(scenario: str | Scenario, agents: Sequence[str], others: Any, num_envs: int = 1,
                       **kwargs: Any):
    """The shared learner view :class:`GoopSharedVecEnv` as a Stable-Baselines3 ``VecEnv`` of
    ``num_envs * len(agents)`` entries (one policy acts for every learner of every game), as
    :func:`sb3_vec_env` (same-step autoreset; per entry its learner's :data:`SB3_INFO_KEYS` every
    step and, when its game ends, ``episode`` with that learner's own return)."""
    return GoopSB3VecEnv(GoopSharedVecEnv(scenario, agents, others, num_envs, autoreset_mode="same_step", **kwargs))


class GoopSB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` over a goop learner view in same-step autoreset (:class:`GoopLearnerVecEnv` or
    :class:`GoopSharedVecEnv`, whose ``step`` gives ``info["final_obs"]`` and ``info["final_info"]``
    for the entries that ended); :func:`sb3_vec_env` states its infos. One class for every view
    (``EvalCallback`` compares the training and the eval env's types)."""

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
