"""Episode outcomes: what success is for each agent, the one outcome of its episode, and its
progress. The single and the batched environment report them through these functions, on floats
or on arrays of B games.

Success, by role (:data:`SUCCESS_RULES`):

- the **ambulance** (``"goal"``): it crosses its goal line (``reach_goal``'s tolerance included,
  :func:`~goop_env.preferences.goal_test`) within the game and does not crash;
- a **car** (``"top_level"``): it does not crash and keeps its top preference level throughout:
  the level's violation never exceeds :data:`TOP_LEVEL_TOLERANCE` in the objective's own unit
  (m/s^2 of braking for ``not_brake``, metres outside the lane for ``stay_in_lane``, ...).

The **outcome** of an agent's episode is exactly one of :data:`OUTCOMES`, decided when the episode
ends, in this order: ``collision`` (its centre inside another vehicle's collision ellipse at the
last step), ``off_road`` (its centre beyond the drivable area, the hard limit), ``success`` (its
rule above holds), ``timeout`` (the episode ended, at the game length or by another vehicle's
crash, before it succeeded).

**The reward** agrees with the outcomes. An agent with K preference levels gets at every step
``Preference.reward``, ``-sum_k 2^(K-k) h_k / (h_k + c_k)`` in ``(-(2^K - 1), 0]`` (the levels'
violations, level 1 weighted most); an agent whose rule is ``goal`` gets :func:`success_bonus`,
``2^K T_g``, at the step it crosses its goal line; an agent that crashes gets
:func:`crash_penalty`, ``-2^(K+1) T_g``, at that step. So for the ambulance every episode it
succeeds in returns more than ``T_g``, every episode it neither succeeds in nor crashes in returns
between ``-(2^K - 1) T_g`` and 0, and every episode it crashes in returns less than ``-2^K T_g``:
a pass beats stopping short, which beats a crash, whatever the steps in between. For a car every
episode without a crash returns more than every episode with one.

**Progress** (0..1) is the distance an agent gained towards its goal line over what it alone would
gain at its limits (full throttle, no steering, its top speed) from the same start in the same
game length: 1 when it is already past the line at the start.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["OUTCOMES", "SUCCESS_RULES", "TOP_LEVEL_TOLERANCE", "episode_outcome", "step_outcome", "success_rule",
           "remaining", "progress", "progress_span", "top_level_kept", "success_bonus", "crash_penalty"]

OUTCOMES = ("success", "collision", "off_road", "timeout")
"""An agent's episode ends in exactly one of these (module docstring)."""

SUCCESS_RULES = {"ambulance": "goal", "car": "top_level"}
"""Success by role: ``goal`` (cross the goal line, no crash), ``top_level`` (no crash, the top
preference level kept throughout)."""

TOP_LEVEL_TOLERANCE = 0.05
"""The largest violation of a car's top level, in the objective's unit, that still keeps it."""

_TOP_LEVEL_VIOLATION = TOP_LEVEL_TOLERANCE**2  # in the violation's unit (the squared hinge)


def success_rule(role: str) -> str:
    """The success rule (:data:`SUCCESS_RULES`) of a player of ``role``."""
    if role not in SUCCESS_RULES:
        raise ValueError(f"no success rule for role {role!r}; expected one of {sorted(SUCCESS_RULES)}")
    return SUCCESS_RULES[role]


def top_level_kept(violation: Any) -> Any:
    """Whether a step's level-1 violation (the squared hinge, a float or an array) keeps the level."""
    return violation <= _TOP_LEVEL_VIOLATION


# the outcomes by index, and "" (a step at which the episode goes on) after them
_OUTCOME_NAMES = np.array(OUTCOMES + ("",))
_OUTCOME_INDEX, _RUNNING = {name: i for i, name in enumerate(OUTCOMES)}, len(OUTCOMES)


def episode_outcome(collision: Any, off_road: Any, success: Any) -> Any:
    """The outcome (:data:`OUTCOMES`) of an episode that ended: a ``str`` for bools, an array of
    them for arrays (the first that applies of collision, off-road, success, timeout)."""
    if isinstance(collision, (bool, np.bool_)) and isinstance(off_road, (bool, np.bool_)) \
            and isinstance(success, (bool, np.bool_)):
        return "collision" if collision else "off_road" if off_road else "success" if success else "timeout"
    out = _OUTCOME_NAMES[_outcome_index(collision, off_road, success)]
    return str(out) if out.ndim == 0 else out


def step_outcome(ending: Any, collision: Any, off_road: Any, success: Any) -> Any:
    """An agent's outcome at a step: ``""`` while the episode runs, at its last step (``ending``)
    :func:`episode_outcome`. Bools, or arrays ``(B,)`` of B games."""
    if type(ending) is bool:
        return episode_outcome(collision, off_road, success) if ending else ""
    if not ending.any():
        return np.full(ending.shape, "", dtype=_OUTCOME_NAMES.dtype)
    return _OUTCOME_NAMES[np.where(ending, _outcome_index(collision, off_road, success), _RUNNING)]


def _outcome_index(collision: Any, off_road: Any, success: Any) -> np.ndarray:
    """The index in :data:`OUTCOMES` of :func:`episode_outcome` (arrays)."""
    index = _OUTCOME_INDEX
    return np.where(collision, index["collision"], np.where(off_road, index["off_road"],
                                                            np.where(success, index["success"], index["timeout"])))


def remaining(distance: Any, tolerance: Any) -> Any:
    """What is left to drive [m] beyond the goal's ``tolerance`` from the goal-line ``distance``
    of :func:`~goop_env.preferences.goal_test` (0: reached)."""
    return np.maximum(np.asarray(distance, dtype=float) - tolerance, 0.0) if not isinstance(distance, float) \
        else max(distance - tolerance, 0.0)


def progress_span(model: Any, distance: Any, speed: Any, tolerance: Any, steps: int,
                  top_speed: float | None) -> tuple[Any, Any]:
    """The remaining distances [m] that :func:`progress` compares with: at the start (from the
    goal-line ``distance`` [m]) and at the end of the ride at the limits from ``speed`` [m/s] for
    ``steps`` steps (``model.full_throttle_travel``, at most ``top_speed``). Floats or arrays."""
    travel = model.full_throttle_travel(speed, steps, top_speed)
    return remaining(distance, tolerance), remaining(np.maximum(distance - travel, 0.0), tolerance)


def progress(now: Any, start: Any, ceiling: Any) -> Any:
    """Progress in [0, 1] from the remaining distances [m] ``now``, at the ``start`` and at the end
    of the ride at the limits (``ceiling``); 1 where the start leaves nothing to gain."""
    if isinstance(now, float) and isinstance(start, float):  # one agent of one game: the env's step
        gain = start - ceiling
        return 1.0 if gain <= 0.0 else min(max((start - now) / gain, 0.0), 1.0)
    gain = np.asarray(start, dtype=float) - ceiling
    safe = np.where(gain > 0.0, gain, 1.0)
    return np.clip(np.where(gain > 0.0, (np.asarray(start, dtype=float) - now) / safe, 1.0), 0.0, 1.0)


def success_bonus(K: int, T_g: int) -> float:
    """What an agent of rule ``goal`` with K levels gets at the step it crosses its goal line:
    ``2^K * T_g``, more than a whole game of ``T_g`` steps can cost (module docstring)."""
    return float(1 << K) * T_g


def crash_penalty(K: int, T_g: int) -> float:
    """What a crash costs an agent with K levels on top of the step's reward: ``2^(K+1) * T_g``,
    the success bonus and a whole game of steps together (module docstring)."""
    return float(2 << K) * T_g
