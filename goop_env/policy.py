"""The ``Policy`` protocol: what the episode loop and the learner views need of anything that
chooses an agent's actions (scripted drivers, planners, learned policies all satisfy it).

A policy drives one agent of one environment::

    policy.reset(seed)              # at the start of every episode
    action = policy.act(obs)        # every step: obs is that agent's observation

Optional hooks (the rollout loop records / draws them when present):

- ``stats() -> dict``: JSON-serialisable statistics of the episode so far (planner timings ...);
- ``overlays() -> dict``: ``{"plans": {agent: (T, 2) positions}, "predictions": {...}}`` to draw.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy"]


@runtime_checkable
class Policy(Protocol):
    """Chooses the controls of one agent from its observations."""

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (``seed`` seeds any randomness of the policy)."""

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The control for this step, shape ``(m,)``, from the agent's observation."""
