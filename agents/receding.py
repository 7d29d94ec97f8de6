"""Pieces shared by the receding-horizon agents (the IBR planner and the coupled baseline).

- :class:`PlannerPolicy`: the ``Policy`` of one agent of a planner that serves several agents
  (every policy forwards to the one planner, so their plans come from one computation);
- :func:`brake` / :func:`braking_controls`: the last-resort fallback, slowing down as hard as the
  model allows without reversing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["PlannerPolicy", "brake", "braking_controls"]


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


def brake(model: Any, x: np.ndarray) -> np.ndarray:
    """The control ``(m,)`` that slows a vehicle in state ``x`` down as hard as allowed (without
    reversing): for the double integrator the velocity's opposite, capped at ``accel_max``
    [m/s^2]; for the bicycle full deceleration and no steering."""
    if model.name == "double_integrator":
        u = -np.asarray(x[2:4], float) / model.dt
        norm = np.linalg.norm(u)
        if norm > model.accel_max:
            u *= model.accel_max / norm
    else:
        u = np.array([-min(model.accel_max, float(x[3]) / model.dt), 0.0])
    return np.clip(u, model.control_low, model.control_high)


def braking_controls(model: Any, x0: np.ndarray, T: int) -> np.ndarray:
    """``T`` braking controls ``(T, m)`` from the state ``x0``, each from the state the previous
    one reaches."""
    U = np.empty((T, model.control_dim))
    x = np.asarray(x0, float)
    for k in range(T):
        U[k] = brake(model, x)
        x = np.asarray(model.step(x, U[k]), float)
    return U
