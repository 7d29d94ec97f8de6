"""The rules of a step after the dynamics, written once for the single environment
(:class:`~goop_env.env.GoopEnv`) and the batched one (:class:`~goop_env.vector.GoopVectorEnv`):
from the states the vehicles reached and the controls they applied, each agent's collision and
drivable area, its per-level violations and reward, the episode's trackers (goal line crossed, top
level kept) and the agent's info dict.

Every rule is written for one agent and evaluated on that agent's values: Python floats and bools
for one game (the single env: for a few vehicles the fastest), arrays ``(B,)`` for B games (the
batched env, whose states are component-first: an agent's state is ``(n, B)``). The expressions are
the same for both but in the few places where Python's scalars and numpy's arrays need different
operations (``not`` and ``~``), which :func:`_negated` and :func:`_any` decide. The environments
keep apart what their layouts make different: the dynamics (``model.step`` per vehicle on lists of
floats, or once on ``(n, N, B)`` arrays), the control and state clipping on those layouts, and the
episode bookkeeping (the batched env's autoreset masks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from goop_env.dynamics import Model
from goop_env.outcomes import (crash_penalty, progress, progress_span, remaining, step_outcome, success_bonus,
                               success_rule, top_level_kept)
from goop_env.preferences import colliding, goal_test
from goop_env.road import Road

__all__ = ["Referee", "Trackers"]


@dataclass
class Trackers:
    """An episode's per-agent trackers, one row per agent in ``possible_agents`` order: a list of
    floats or bools for one game, an array ``(N, B)`` for B games. ``crossed``: the goal line
    crossed; ``kept``: the top preference level kept so far; ``start`` and ``ceiling`` [m]: the
    remaining distances at the start and at the end of the ride at the limits
    (:func:`~goop_env.outcomes.progress_span`)."""

    crossed: Any
    kept: Any
    start: Any
    ceiling: Any


class Referee:
    """The rules of a step of a scenario's game (module docstring).

    Args:
        scenario: the game's :class:`~goop_env.scenarios.Scenario` (its players, their preferences,
            lanes, goals and top speeds, the collision shape); its Monte Carlo variations change only
            the initial states, so one referee serves them all.
        model, road: the game's dynamics model and road.
        T_g: the game length [steps].
    """

    def __init__(self, scenario: Any, model: Model, road: Road, T_g: int):
        players = scenario.players
        contexts = scenario.contexts(model, road)
        self.model, self.road, self.T_g = model, road, T_g
        self.collision_shape = (scenario.collision_radius, scenario.collision_width)
        self.contexts = [contexts[p.name] for p in players]
        self.preferences = [p.preference for p in players]
        self.K = [pref.K for pref in self.preferences]
        self.K_max = max(self.K)
        goal_rule = [success_rule(p.role) == "goal" for p in players]
        # per agent, what judge reads: (preference, context, crash penalty)
        self._judged = [(pref, ctx, crash_penalty(pref.K, T_g)) for pref, ctx in zip(self.preferences, self.contexts)]
        # per agent, what report reads: (goal line x [m], lane direction, goal tolerance [m], the success bonus
        # when its rule is "goal" (else None), K)
        self._reported = [(p.goal[0], ctx.direction, p.preference.goal_tolerance,
                           success_bonus(K, T_g) if goal else None, K)
                          for p, ctx, K, goal in zip(players, self.contexts, self.K, goal_rule)]
        self._pads = [self.K_max - K for K in self.K]  # violations_padded's zeros
        self._top_speed = [p.max_speed for p in players]

    def span(self, i: int, x: Any) -> tuple[Any, Any]:
        """Agent ``i``'s remaining distances [m] ``(start, ceiling)`` from its initial state ``x``
        (``(n,)``, or ``(n, B)`` for B games): what :attr:`Trackers.start` and
        :attr:`Trackers.ceiling` hold."""
        goal_x, direction, tolerance = self._reported[i][:3]
        distance = goal_test(x[0], goal_x, direction, tolerance)[0]
        return progress_span(self.model, distance, self.model.speed(x), tolerance, self.T_g, self._top_speed[i])

    def judge(self, xs: Sequence[Any], us: Sequence[Any], trackers: Trackers
              ) -> tuple[list[Any], list[Any], list[list[Any]], list[Any]]:
        """The step's judgement of the states ``xs`` reached under the controls ``us`` (per agent
        ``(n,)`` and ``(m,)``, lists of floats, or ``(n, B)`` and ``(m, B)``):
        ``(collided, off_limits, violations, rewards)``, per agent two bools (B games: arrays
        ``(B,)``), the list of its K level violations and its reward (the crash penalty included);
        it updates ``trackers.kept``."""
        collided = colliding(xs, *self.collision_shape)
        within = self.road.within_limits
        off_limits = _negated([within(x[1]) for x in xs])  # the centre left the drivable area
        violations, rewards, kept = [], [], trackers.kept
        for i, (pref, ctx, penalty) in enumerate(self._judged):
            v = pref.stage_violations(ctx, xs[i], us[i])
            violations.append(v)
            rewards.append(pref.reward(v) - (collided[i] | off_limits[i]) * penalty)
            kept[i] = kept[i] & top_level_kept(v[0])
        return collided, off_limits, violations, rewards

    def report(self, xs: Sequence[Any], violations: Sequence[list[Any]], collided: Sequence[Any],
               off_limits: Sequence[Any], ending: Any, trackers: Trackers, rewards: list[Any] | None = None,
               restarted: Any = None) -> list[dict[str, Any]]:
        """Every agent's info at the states ``xs`` (as :meth:`judge`'s, with its ``violations``,
        ``collided`` and ``off_limits``; ``ending``: the episode ends at this step, which decides
        its outcome). It marks the goal lines crossed in ``trackers`` and, given ``rewards``, adds
        the success bonus to the reward of an agent that crossed its line at this step (not in the
        games ``restarted`` ``(B,)``, whose step is a reset)."""
        infos = []
        crossed, kept, start, ceiling = trackers.crossed, trackers.kept, trackers.start, trackers.ceiling
        lane_at, on_road = self.road.lane_at, self.road.on_road
        padded_rows = _padded(violations, self._pads)
        K_max = self.K_max
        for i, (goal_x, direction, tolerance, bonus, K) in enumerate(self._reported):
            x = xs[i]
            px, py = x[0], x[1]
            distance, reached = goal_test(px, goal_x, direction, tolerance)
            before = crossed[i]
            now = before | reached
            if bonus is not None and rewards is not None:
                newly = now != before if restarted is None else (now != before) & ~restarted
                if _any(newly):
                    rewards[i] = rewards[i] + newly * bonus
            crossed[i] = now  # (after newly: a row of an array is a view)
            outcome = step_outcome(ending, collided[i], off_limits[i], now if bonus is not None else kept[i])
            padded = padded_rows[i]
            infos.append({
                "violations": padded[..., :K] if K < K_max else padded,
                "violations_padded": padded,
                "collision": collided[i],
                "goal_distance": distance,
                "goal_reached": reached,
                "lane": lane_at(px, py),
                "on_road": on_road(py),
                "off_limits": off_limits[i],
                "progress": progress(remaining(distance, tolerance), start[i], ceiling[i]),
                "outcome": outcome,
                "is_success": outcome == "success",
            })
        return infos


def _negated(flags: list[Any]) -> list[Any]:
    """Every flag negated: ``not`` for bools, ``~`` for bool arrays."""
    return [not f for f in flags] if type(flags[0]) is bool else [~f for f in flags]


def _any(flag: Any) -> bool:
    """Whether a bool, or any entry of a bool array, is true."""
    return flag if type(flag) is bool else bool(flag.any())


def _padded(violations: Sequence[list[Any]], pads: list[int]) -> Any:
    """Every agent's list of K level violations padded with its ``pads`` zeros to ``K_max``: for
    floats the rows of one array ``(N, K_max)``, for arrays ``(B,)`` one array ``(B, K_max)`` each."""
    if isinstance(violations[0][0], np.ndarray):
        return [np.stack(v + [np.zeros(v[0].shape)] * pad, axis=-1) for v, pad in zip(violations, pads)]
    return np.array([v + [0.0] * pad for v, pad in zip(violations, pads)])
