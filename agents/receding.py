"""The receding-horizon pieces both planners (lexicographic IBR and the coupled baseline) share.

Light on purpose (numpy only): the CLI reads :data:`SOLVERS` and :data:`PADDINGS` from here
without loading CasADi.

- :data:`SOLVERS`, :data:`PADDINGS`: the NLP solvers a planner's problems can use and the ways a
  shifted plan is padded;
- :func:`shift_and_pad`: the previous stage's controls shifted by the steps since and padded;
- :func:`braking_controls`: the last-resort fallback, slowing down as hard as the model allows;
- :class:`PlannerPolicy`: the ``Policy`` of one agent of a planner that serves several agents.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SOLVERS", "PADDINGS", "shift_and_pad", "braking_controls", "PlannerPolicy"]

SOLVERS = ("fatrop", "ipopt", "sqp")  # CasADi nlpsol plugins (sqp = sqpmethod)
PADDINGS = ("null", "repeat")  # pad a shifted plan with the null action or its last action


def shift_and_pad(U: np.ndarray, shift: int, padding: str, null_action: np.ndarray | None = None) -> np.ndarray:
    """Controls ``U`` ``(T, m)`` shifted by ``shift`` steps (``U[shift:]``) and padded back to
    ``T`` rows with the null action (``padding="null"``; zeros unless ``null_action`` is given)
    or the last action ``U[-1]`` (``padding="repeat"``)."""
    U = np.asarray(U, float)
    if U.ndim != 2 or U.shape[0] < 1:
        raise ValueError(f"controls to shift must have shape (T, m) with T >= 1, got {U.shape}")
    if padding not in PADDINGS:
        raise ValueError(f"padding must be one of {PADDINGS}, got {padding!r}")
    if not (isinstance(shift, (int, np.integer)) and shift >= 0):
        raise ValueError(f"shift must be a non-negative integer, got {shift!r}")
    T, m = U.shape
    pad_row = U[-1] if padding == "repeat" else (np.zeros(m) if null_action is None else np.asarray(null_action, float))
    kept = U[min(shift, T):]
    return np.vstack([kept, np.tile(pad_row, (T - kept.shape[0], 1))])


def braking_controls(model: Any, x0: np.ndarray, T: int) -> np.ndarray:
    """``T`` braking controls ``(T, m)`` from the state ``x0`` (``model.braking_control`` of the
    state each previous one reaches)."""
    U = np.empty((T, model.control_dim))
    x = np.asarray(x0, float)
    for k in range(T):
        U[k] = model.braking_control(x)
        x = model.clip_state(np.asarray(model.step(x, U[k]), float))
    return U


class PlannerPolicy:
    """The ``Policy`` of one controlled agent; all of a planner's policies share its plans.

    ``planner`` provides ``reset(seed)``, ``act(agent, observation)``, ``stats()`` and
    ``overlays()``."""

    def __init__(self, planner: Any, agent: str):
        self.planner, self.agent = planner, agent

    def reset(self, seed: int | None = None) -> None:
        self.planner.reset(seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        return self.planner.act(self.agent, observation)

    def stats(self) -> dict[str, Any]:
        return self.planner.stats()

    def overlays(self) -> dict[str, dict[str, list]]:
        return self.planner.overlays()
