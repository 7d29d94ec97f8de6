"""The same game batched: B independent copies of :class:`~goop_env.env.GoopEnv` advanced in one
call with array operations, and its learner views. The modules: :mod:`goop_env.vector.game` (the
batched game), :mod:`goop_env.vector.learners` (the Gymnasium learner views) and
:mod:`goop_env.vector.sb3` (the Stable-Baselines3 ``VecEnv``; stable-baselines3 is imported on the
first use of one of its names here).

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

Same game, exactly: the dynamics (``model.step`` on component-first arrays ``(n, N, B)``) and each
player's clipping (``Context.clip_bounds``) are the single env's definitions on arrays; the rest of
the step (collisions, the drivable area, violations, rewards, the goal rule, outcomes and infos) is
the single env's own :class:`~goop_env.referee.Referee`, evaluated on arrays ``(B,)``; the
observation and action types run their array paths and the Monte Carlo variations are
``Scenario.sample_shifts`` / ``varied_starts``. On the same seeds and actions, B copies of
``GoopEnv`` give equal results (a test).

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

from typing import TYPE_CHECKING, Any

from goop_env.vector.game import GoopVectorEnv
from goop_env.vector.learners import BatchedOthers, GoopLearnerVecEnv, GoopSharedVecEnv, OthersBuilder, per_env

if TYPE_CHECKING:  # (at run time __getattr__ imports them, and stable-baselines3 with them, on first use)
    from goop_env.vector.sb3 import SB3_INFO_KEYS, sb3_shared_vec_env, sb3_vec_env

__all__ = ["GoopVectorEnv", "GoopLearnerVecEnv", "GoopSharedVecEnv", "per_env", "sb3_vec_env", "sb3_shared_vec_env",
           "BatchedOthers", "OthersBuilder", "SB3_INFO_KEYS"]

_SB3_NAMES = ("sb3_vec_env", "sb3_shared_vec_env", "SB3_INFO_KEYS")  # goop_env.vector.sb3's, loaded on first use


def __getattr__(name: str) -> Any:
    if name in _SB3_NAMES:
        from goop_env.vector import sb3

        return getattr(sb3, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
