"""The one runner of evaluation episodes: ``goop evaluate``, the evaluations during and after
``goop train``, ``goop distill``'s collection and ``goop train-shared``'s final evaluation all play
their episodes here and get the same typed result per episode; writing files is the caller's.

    for episode in play(env, policies, seeds=range(10_000, 10_050), perturb=True):
        episode.outcome["ambulance"], episode.progress["ambulance"], episode.crashed

Each episode is one :func:`goop_env.rollout.rollout`; its outcomes and progress are the
environment's (``infos`` at the last step, :mod:`goop_env.outcomes`), so every caller counts them
the same way.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Mapping

__all__ = ["Episode", "play", "variation_id"]


@dataclass(frozen=True)
class Episode:
    """One played episode: its ``seed`` and ``steps``; per agent its ``outcome`` (one of
    :data:`goop_env.outcomes.OUTCOMES`), ``progress`` (0..1), ``return_`` (the environment's reward
    summed), ``violations`` (per level, summed over the episode, level 1 first), ``time_to_goal``
    [s] (None: not reached) and ``closest`` [m] (its smallest distance to its goal line); the
    ``variation`` fingerprint of the initial joint state (equal for every team on one seed),
    ``decide_ms`` (wall time [ms] of the policies' ``act`` calls per step: mean and max),
    ``fallbacks`` (planner stages that fell back), ``wall_time`` [s], and the ``record`` itself
    (:class:`goop_env.rollout.RolloutRecord`)."""

    seed: int | None
    steps: int
    outcome: Mapping[str, str]
    progress: Mapping[str, float]
    return_: Mapping[str, float]
    violations: Mapping[str, list[float]]
    time_to_goal: Mapping[str, float | None]
    closest: Mapping[str, float]
    variation: str
    decide_ms: tuple[float, float]
    fallbacks: int
    wall_time: float
    record: Any

    @property
    def crashed(self) -> bool:
        """Whether a vehicle crashed (a collision, or a centre beyond the hard limit)."""
        return any(o in ("collision", "off_road") for o in self.outcome.values())

    @property
    def collision(self) -> bool:
        return any(o == "collision" for o in self.outcome.values())

    @property
    def off_road(self) -> bool:
        """A vehicle's centre beyond the hard limit (and in no collision)."""
        return any(o == "off_road" for o in self.outcome.values())


def play(env: Any, policies: Mapping[str, Any] | Callable[[int], Mapping[str, Any]], seeds: Iterable[int], *,
         perturb: bool | None = None, names: Mapping[str, str] | None = None, progress: str | None = None
         ) -> Iterator[Episode]:
    """Play one episode of ``env`` (a :class:`~goop_env.env.GoopEnv`) per seed, yielding each as
    it ends. ``policies``: ``{agent: Policy}``, or a function of the seed giving them (a different
    team per episode); ``perturb`` as :func:`~goop_env.rollout.rollout`; ``names`` the policies'
    names in the record; ``progress``: a tqdm bar with this label."""
    from goop_env.rollout import rollout

    seeds = list(seeds)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seeds), desc=progress, unit="episode", dynamic_ncols=True)
    for seed in seeds:
        team = policies(seed) if callable(policies) else policies
        labels = names or {a: type(p).__name__ for a, p in team.items()}
        clock = _Clock()
        timed = {a: _Timed(p, clock) for a, p in team.items()}
        start = time.perf_counter()
        record = rollout(env, timed, seed=seed, perturb=perturb, policy_names=labels, on_step=clock.on_step)
        yield _episode(record, clock, time.perf_counter() - start)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()


def variation_id(initial_states: Any) -> str:
    """A short fingerprint of an initial joint state (equal across teams on the same seed)."""
    text = json.dumps([[round(float(v), 9) for v in row] for row in initial_states])
    return hashlib.sha1(text.encode()).hexdigest()[:10]


# -- helpers --------------------------------------------------------------------------------


def _episode(record: Any, clock: "_Clock", wall: float) -> Episode:
    steps = clock.steps or [0.0]
    return Episode(
        seed=record.seed, steps=record.steps, outcome=dict(record.outcome), progress=dict(record.progress),
        return_={a: float(sum(r)) for a, r in record.rewards.items()}, violations=record.total_violations(),
        time_to_goal={a: None if s is None else s * record.dt for a, s in record.goal_step.items()},
        closest={a: float(d) for a, d in record.min_goal_distance.items()}, variation=variation_id(record.states[0]),
        decide_ms=(1e3 * sum(steps) / len(steps), 1e3 * max(steps)), fallbacks=_fallbacks(record.policy_stats),
        wall_time=wall, record=record)


class _Clock:
    """Wall time of a team's ``act`` calls, summed per environment step [s]."""

    def __init__(self) -> None:
        self.current, self.steps = 0.0, []

    def on_step(self, env: Any, t: int) -> None:
        if t > 0:
            self.steps.append(self.current)
        self.current = 0.0


class _Timed:
    """A policy whose ``act`` time goes to a :class:`_Clock`; everything else is the policy's."""

    def __init__(self, policy: Any, clock: _Clock):
        self._policy, self._clock = policy, clock

    def reset(self, seed: int | None = None) -> None:
        self._policy.reset(seed)

    def act(self, observation: Any) -> Any:
        start = time.perf_counter()
        action = self._policy.act(observation)
        self._clock.current += time.perf_counter() - start
        return action

    def __getattr__(self, name: str) -> Any:  # stats(), overlays(), ... when the policy has them
        return getattr(self._policy, name)


def _fallbacks(policy_stats: Mapping[str, Any]) -> int:
    """Planner stages of the episode with a fallback (one however many of its players fell back),
    counting a planner shared by several agents once."""
    seen, total = set(), 0
    for stats in policy_stats.values():
        if not isinstance(stats, Mapping) or "stages" not in stats:
            continue
        text = json.dumps(stats, sort_keys=True, default=str)
        if text in seen:
            continue
        seen.add(text)
        total += sum(1 for stage in stats["stages"] if stage.get("fallbacks"))
    return total
