"""The one episode loop that the CLI, the benchmarks and the evaluation all use.

``rollout(env, policies, seed)`` resets the environment and every policy with ``seed``, steps
until every agent is done, and returns a :class:`RolloutRecord`: the joint states, the
actions, the rewards and per-level violations of every agent, collisions, goals reached, the
statistics the policies expose (``stats()``) and, per step, the trajectories they want drawn
(``overlays()``). The record is JSON-serialisable (``to_dict`` / ``save``) and can be read back
(``RolloutRecord.load``) to render a video without re-solving.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from goop_env.files import atomic_write_text

__all__ = ["RolloutRecord", "rollout"]


@dataclass
class RolloutRecord:
    """One episode. Shapes: ``states`` (steps + 1, N, n) in ``agents`` order; ``actions``
    (steps, N, m) as applied (clipped); ``rewards[agent]`` (steps,); ``violations[agent]``
    (steps, K) with level names in ``preferences[agent]``; ``goal_reached[agent]`` whether the
    environment said so at some step (its ``infos``: the one definition) and ``goal_step[agent]``
    the first such step (0: at the reset; None: never), so ``goal_step * dt`` is the time to
    goal [s]; ``outcome[agent]`` the episode's outcome and ``progress[agent]`` its progress
    (0..1), the environment's at the last step (:mod:`goop_env.outcomes`); ``overlays`` one entry
    per step
    (``{"plans": {agent: [[x, y], ...]}, "predictions": {...}}``, possibly empty)."""

    scenario: dict[str, Any]
    agents: list[str]
    policies: dict[str, str]
    seed: int | None
    dt: float
    preferences: dict[str, list[str]]
    states: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: dict[str, list[float]] = field(default_factory=dict)
    violations: dict[str, list[list[float]]] = field(default_factory=dict)
    collision: dict[str, bool] = field(default_factory=dict)
    off_limits: dict[str, bool] = field(default_factory=dict)
    goal_reached: dict[str, bool] = field(default_factory=dict)
    goal_step: dict[str, int | None] = field(default_factory=dict)
    min_goal_distance: dict[str, float] = field(default_factory=dict)
    outcome: dict[str, str] = field(default_factory=dict)
    progress: dict[str, float] = field(default_factory=dict)
    terminated: bool = False
    steps: int = 0
    policy_stats: dict[str, Any] = field(default_factory=dict)
    overlays: list = field(default_factory=list)

    @property
    def states_array(self) -> np.ndarray:
        return np.asarray(self.states, dtype=float)

    @property
    def actions_array(self) -> np.ndarray:
        return np.asarray(self.actions, dtype=float)

    def total_violations(self) -> dict[str, list[float]]:
        """Per agent, the per-level violations summed over the episode."""
        return {a: np.sum(np.asarray(v, dtype=float).reshape(-1, len(self.preferences[a])), axis=0).tolist()
                for a, v in self.violations.items()}

    def to_dict(self) -> dict[str, Any]:
        return _jsonable(asdict(self))

    def save(self, path: str | os.PathLike) -> None:
        """Write the record as JSON (through a temporary file, so no half-written file remains)."""
        atomic_write_text(path, json.dumps(self.to_dict()))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RolloutRecord":
        known = set(cls.__dataclass_fields__)
        missing = {"scenario", "agents", "states"} - set(data)
        if missing:
            raise ValueError(f"not a rollout record: missing field(s) {sorted(missing)}")
        return cls(**{k: v for k, v in data.items() if k in known})

    @classmethod
    def load(cls, path: str | os.PathLike) -> "RolloutRecord":
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"cannot read rollout record {str(path)!r}: {err}") from err
        return cls.from_dict(data)


def rollout(
    env: Any,
    policies: Mapping[str, Any],
    seed: int | None = None,
    *,
    perturb: bool | None = None,
    policy_names: Mapping[str, str] | None = None,
    on_step: Callable[[Any, int], None] | None = None,
    progress: bool = False,
) -> RolloutRecord:
    """Play one episode of ``env`` (a ``GoopEnv``) with ``policies`` ({agent: Policy}).

    ``seed`` seeds the environment's reset and every policy's reset; ``perturb`` samples a Monte
    Carlo variation of the scenario (default: the environment's own setting). ``on_step(env, t)``
    is called after the reset (t = 0) and after every step, with the policies' overlays already
    set on the environment (to render frames). ``progress`` shows a tqdm bar over the steps."""
    missing = [a for a in env.possible_agents if a not in policies]
    if missing:
        raise ValueError(f"no policy for agent(s) {missing}")
    options = {} if perturb is None else {"perturb": bool(perturb)}
    observations, infos = env.reset(seed=seed, options=options)
    for i, (agent, policy) in enumerate(policies.items()):
        policy.reset(None if seed is None else seed + i)
    agents = list(env.possible_agents)
    record = RolloutRecord(
        scenario=env.scenario.to_dict(),
        agents=agents,
        policies={a: (policy_names or {}).get(a, type(p).__name__) for a, p in policies.items()},
        seed=seed,
        dt=float(env.dt),
        preferences={p.name: list(p.preference.names) for p in env.scenario.players},
        rewards={a: [] for a in agents},
        violations={a: [] for a in agents},
        collision={a: False for a in agents},
        off_limits={a: False for a in agents},
        goal_reached={a: bool(infos[a]["goal_reached"]) for a in agents},
        goal_step={a: (0 if infos[a]["goal_reached"] else None) for a in agents},
        min_goal_distance={a: float(infos[a]["goal_distance"]) for a in agents},
    )
    record.states.append(env.joint_state().tolist())
    if on_step is not None:
        on_step(env, 0)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=env.T_g, desc=f"rollout {env.scenario.name}", unit="step")
    while env.agents:
        actions = {a: policies[a].act(observations[a]) for a in env.agents}
        overlays = _collect_overlays(policies)
        record.overlays.append(overlays)
        env.set_overlays(overlays.get("plans"), overlays.get("predictions"))
        observations, rewards, terminations, truncations, infos = env.step(actions)
        record.states.append(env.joint_state().tolist())
        record.actions.append(env.last_actions.tolist())
        for a in agents:
            record.rewards[a].append(float(rewards[a]))
            record.violations[a].append([float(v) for v in infos[a]["violations"]])
            record.collision[a] |= bool(infos[a]["collision"])
            record.off_limits[a] |= bool(infos[a]["off_limits"])
            if infos[a]["goal_reached"] and record.goal_step[a] is None:
                record.goal_step[a] = record.steps + 1
            record.goal_reached[a] |= bool(infos[a]["goal_reached"])
            record.min_goal_distance[a] = min(record.min_goal_distance[a], float(infos[a]["goal_distance"]))
            if infos[a]["outcome"]:
                record.outcome[a] = str(infos[a]["outcome"])
                record.progress[a] = float(infos[a]["progress"])
        record.terminated |= any(terminations.values())
        record.steps += 1
        if on_step is not None:
            on_step(env, record.steps)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    record.policy_stats = {a: _jsonable(p.stats()) for a, p in policies.items() if hasattr(p, "stats")}
    return record


def _collect_overlays(policies: Mapping[str, Any]) -> dict[str, dict[str, list]]:
    """Merge the ``overlays()`` of every policy (a shared planner reports the same ones once)."""
    merged: dict[str, dict[str, list]] = {"plans": {}, "predictions": {}}
    seen: set[int] = set()
    for policy in policies.values():
        if not hasattr(policy, "overlays"):
            continue
        overlays = policy.overlays() or {}
        if id(overlays) in seen:
            continue
        seen.add(id(overlays))
        for key in ("plans", "predictions"):
            for agent, positions in (overlays.get(key) or {}).items():
                merged[key][agent] = np.asarray(positions, dtype=float).reshape(-1, 2).tolist()
    return merged


def _jsonable(value: Any) -> Any:
    kind = type(value)  # the common exact types first (an isinstance against an ABC is slow)
    if kind is dict:
        return {str(k): _jsonable(v) for k, v in value.items()}
    if kind is list or kind is tuple:
        return [_jsonable(v) for v in value]
    if kind is str or kind is int or kind is bool or value is None:
        return value
    if kind is float:
        return value if math.isfinite(value) else (None if math.isnan(value) else (1e308 if value > 0 else -1e308))
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None if np.isnan(value) else (1e308 if value > 0 else -1e308)
    return value
