"""Lexicographic iterated best response over time (the paper's Algorithm 2).

At a decision stage the joint state is measured; each player's trajectory is first predicted by
*shift and pad* (:func:`shift_and_pad`): the previous stage's controls shifted by the turn
length ``T_l`` and padded with ``T_l`` null actions (``padding="null"``) or copies of the last
action (``padding="repeat"``), rolled out with the dynamics from the measured state. Then, for up
to ``L`` iterations, each planned player best-responds lexicographically to the others' latest
trajectories:

- Gauss-Seidel (default): the players in turn (``order``), each seeing the responses already
  updated in this iteration;
- Jacobi (``parallel=True``): every player responds to the previous iterate, all at once, in a
  thread pool (CasADi's solvers release the GIL while they run).

The iteration stops early when the *change* of the iterate is below ``epsilon``. The change of
player ``i`` is the mean absolute difference of its trajectory ``z_i = (X_i, U_i)`` between two
iterations (states [m, m/s] and controls [m/s^2] together: ``|z_i - z_i'|_1 / len(z_i)``); the
change of an iteration is the largest over players. ``l1_next`` (the paper's Table I metric)
is the same distance over the joint trajectory between the returned iterate and one more
iteration, computed only when asked (``extra_iteration``) and not returned.

Players that are not planned (scripted or learned agents) keep their predicted trajectory.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from goop_env.scenarios import Scenario

from agents.lexibr.best_response import BestResponse, LexicographicBestResponse
from agents.receding import PADDINGS, shift_and_pad

__all__ = ["IBRResult", "LexIBR", "shift_and_pad", "PADDINGS"]

_FAR = 1.0e3  # [m] beside the road: where the others are put for a solo plan


@dataclass
class IBRResult:
    """One decision stage of IBR over time. Per player (every player of the scenario): ``X``
    ``(T + 1, n)`` and ``U`` ``(T, m)``; per planned player: ``level_times`` [s] (summed over
    iterations), ``status`` and ``values`` (of the last response), ``feasible`` (of the last
    response; False means it kept its prediction), ``skipped`` (levels skipped, summed over
    iterations). ``iterations`` run, ``converged`` (change < epsilon), ``change``, ``l1_next``,
    ``time`` the wall time of the stage [s] (without the extra iteration); ``predicted`` every
    player's predicted states ``(T + 1, n)`` (the predicted controls rolled out), before IBR."""

    X: dict[str, np.ndarray]
    U: dict[str, np.ndarray]
    iterations: int
    converged: bool
    change: float
    l1_next: float | None
    time: float
    level_times: dict[str, list[float]] = field(default_factory=dict)
    status: dict[str, list[str]] = field(default_factory=dict)
    values: dict[str, list[float]] = field(default_factory=dict)
    feasible: dict[str, bool] = field(default_factory=dict)
    skipped: dict[str, list[int]] = field(default_factory=dict)
    least_violation: dict[str, bool] = field(default_factory=dict)
    predicted: dict[str, np.ndarray] = field(default_factory=dict)


class LexIBR:
    """IBR over time for the players ``planned`` of ``scenario``; builds every level problem once.

    Args:
        scenario: the game; T: horizon [steps].
        planned: the players that best-respond (others keep their predictions).
        order: the Gauss-Seidel update order (default: ``planned``).
        parallel: Jacobi updates, run concurrently in threads.
        collision_margin: kept beyond the scenario's collision radius [m], so that a plan on the
            constraint's boundary is not a collision for the environment.
        solver, options, rtol, atol, skip_satisfied, warm_duals, backup_solver, restore: see
            :class:`~agents.lexibr.best_response.LexicographicBestResponse`.
    """

    def __init__(
        self,
        scenario: Scenario,
        planned: Sequence[str],
        T: int,
        *,
        order: Sequence[str] | None = None,
        parallel: bool = False,
        solver: str = "ipopt",
        options: Mapping[str, Any] | None = None,
        rtol: float = 1e-3,
        atol: float = 1e-3,
        skip_satisfied: bool = True,
        warm_duals: bool = False,
        collision_margin: float = 0.2,
        backup_solver: str | None = None,
        restore: bool = True,
    ):
        t0 = time.perf_counter()
        self.scenario, self.T = scenario, int(T)
        self.agents = scenario.agents
        for a in planned:
            if a not in self.agents:
                raise ValueError(f"unknown agent {a!r} to plan; scenario {scenario.name!r} has {self.agents}")
        self.planned = list(planned)
        self.order = list(order) if order is not None else list(self.planned)
        if sorted(self.order) != sorted(self.planned):
            raise ValueError(f"order must list the planned agents {self.planned} once each, got {list(order or [])}")
        self.parallel = bool(parallel)
        self.model = scenario.make_model()
        contexts = scenario.contexts(self.model)
        self._clip_bounds = {a: ctx.clip_bounds() for a, ctx in contexts.items()}
        radius, width = scenario.collision_shape(collision_margin)
        self.responders = {
            p.name: LexicographicBestResponse(
                self.model, contexts[p.name], p.preference, self.T, len(self.agents) - 1, radius, width=width,
                solver=solver, options=options, rtol=rtol, atol=atol, skip_satisfied=skip_satisfied,
                warm_duals=warm_duals, backup_solver=backup_solver, restore=restore, name=p.name)
            for p in scenario.players if p.name in self.planned
        }
        self._pool = ThreadPoolExecutor(max_workers=len(self.planned)) if self.parallel and len(self.planned) > 1 else None
        self.build_time = time.perf_counter() - t0

    def reset(self) -> None:
        for r in self.responders.values():
            r.reset()

    def solo(self, agent: str, x0: np.ndarray, U_guess: np.ndarray) -> np.ndarray:
        """The controls ``(T, m)`` of ``agent``'s lexicographic best response from its state ``x0``
        on a road without the others (they are placed far beside the road), from ``U_guess``:
        its intention. ``U_guess`` when no feasible response is found."""
        r = self.responders[agent]
        far = np.zeros((len(self.agents) - 1, self.T, 2))
        far[..., 0] = float(x0[0])
        far[..., 1] = float(x0[1]) + _FAR
        br = r.respond(x0, far, U_guess)
        return br.U if br.feasible else np.asarray(U_guess, float)

    def others_positions(self, X: Mapping[str, np.ndarray], agent: str) -> np.ndarray:
        """The positions of every player but ``agent`` at steps ``1 .. T``, ``(N - 1, T, 2)`` [m]."""
        return np.stack([X[a][1:, :2] for a in self.agents if a != agent])

    def solve(
        self,
        x0: np.ndarray,
        U_pred: Mapping[str, np.ndarray],
        L: int = 1,
        epsilon: float = 1e-3,
        extra_iteration: bool = False,
    ) -> IBRResult:
        """One decision stage from the joint state ``x0`` ``(N, n)`` (scenario order) and every
        player's predicted controls ``U_pred[agent]`` ``(T, m)`` (already shifted and padded)."""
        t0 = time.perf_counter()
        x0 = np.asarray(x0, float)
        X, U = {}, {}
        for i, a in enumerate(self.agents):
            X[a], U[a] = self.model.roll_out(x0[i], U_pred[a], self._clip_bounds[a])
        predicted = dict(X)
        start = {a: (X[a], U[a]) for a in self.planned}  # each level's second start (see respond)
        index = {a: i for i, a in enumerate(self.agents)}
        level_times = {a: [0.0] * r.K for a, r in self.responders.items()}
        skipped = {a: [0] * r.K for a, r in self.responders.items()}
        last: dict[str, BestResponse] = {}
        change, converged, iterations = np.inf, False, 0
        for _ in range(max(0, int(L))):
            X_prev, U_prev = dict(X), dict(U)
            responses = self._iterate(x0, index, X, U, start)
            for a, br in responses.items():
                last[a] = br
                level_times[a] = [s + t for s, t in zip(level_times[a], br.times)]
                skipped[a] = [s + int(k) for s, k in zip(skipped[a], br.skipped)]
            iterations += 1
            change = max(_distance(X[a], U[a], X_prev[a], U_prev[a]) for a in self.planned)
            if change < epsilon:
                converged = True
                break
        elapsed = time.perf_counter() - t0
        l1_next = None
        if extra_iteration and self.planned:
            X_next, U_next = dict(X), dict(U)
            self._iterate(x0, index, X_next, U_next, start)
            l1_next = _distance(np.concatenate([X[a].ravel() for a in self.planned]),
                                np.concatenate([U[a].ravel() for a in self.planned]),
                                np.concatenate([X_next[a].ravel() for a in self.planned]),
                                np.concatenate([U_next[a].ravel() for a in self.planned]))
        return IBRResult(
            X, U, iterations, converged, float(change), l1_next, elapsed, level_times,
            {a: br.status for a, br in last.items()}, {a: br.values for a, br in last.items()},
            {a: br.feasible for a, br in last.items()}, skipped, {a: br.least_violation for a, br in last.items()},
            predicted)

    def _iterate(self, x0: np.ndarray, index: dict[str, int], X: dict, U: dict,
                 start: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None) -> dict[str, BestResponse]:
        """One IBR iteration, updating ``X``/``U`` in place for the planned players whose
        response is feasible or, failing that, the least-colliding trajectory of its safety
        problem (so that the players after it see it); otherwise a player keeps its trajectory.
        Every ``X[a]`` is the roll-out of ``U[a]`` from ``x0`` (the prediction's, or a response's,
        which are re-rolled), passed on so that a response does not roll it out again. ``start``:
        every planned player's predicted ``(X, U)`` for the stage, the later levels' second start
        (see :meth:`~agents.lexibr.best_response.LexicographicBestResponse.respond`)."""
        start = start or {}
        responses: dict[str, BestResponse] = {}
        if self.parallel:
            snapshot = dict(X)
            jobs = {a: (x0[index[a]], self.others_positions(snapshot, a), U[a], X[a], start.get(a)) for a in self.order}
            if self._pool is not None:
                futures = {a: self._pool.submit(self.responders[a].respond, *args) for a, args in jobs.items()}
                responses = {a: f.result() for a, f in futures.items()}
            else:
                responses = {a: self.responders[a].respond(*args) for a, args in jobs.items()}
            for a, br in responses.items():
                if br.feasible or br.least_violation:
                    X[a], U[a] = br.X, br.U
            return responses
        for a in self.order:
            br = self.responders[a].respond(x0[index[a]], self.others_positions(X, a), U[a], X[a], start.get(a))
            responses[a] = br
            if br.feasible or br.least_violation:
                X[a], U[a] = br.X, br.U
        return responses

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False)
            self._pool = None


def _distance(X: np.ndarray, U: np.ndarray, X2: np.ndarray, U2: np.ndarray) -> float:
    """Mean absolute difference of two trajectories (states and controls together)."""
    diff = np.concatenate([np.ravel(X) - np.ravel(X2), np.ravel(U) - np.ravel(U2)])
    return float(np.mean(np.abs(diff))) if diff.size else 0.0
