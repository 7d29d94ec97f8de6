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

Players that are not planned (scripted or learned agents) are never best-responded for; a
planned player keeps clear of each of their *hypotheses* (:data:`HYPOTHESES`), one track each:
``"keep"`` their prediction (the observed or null action; after the horizon its speed kept along
the road, the lateral position held); ``"continue"`` its last observed action repeated over the
horizon (then as ``keep``); ``"brake"`` braking at the model's limit with the lateral position
held (``model.contingency_position`` from the measured state); ``"straight"`` its measured speed
kept along the road with the lateral position held (the same, ``brake=False``: a vehicle that
stops turning, where ``keep`` continues its heading). A planned teammate is one track: its
latest trajectory.

With ``tail_times`` every plan also ends in a *contingency*: from its last state ``x_T``, braking at
the limit with the lateral position held, clear of every track at those times [s] after the
horizon. A hypothesis continues then, except that the contingency is not checked against a
vehicle whose duty it is to avoid the collision (one following the planned one, or one driving
against its lane's direction: RSS's rules of responsibility); nor against a teammate (IBR coordinates
them; with every player planned there is no contingency, and the game is the paper's). If every plan
keeps this, the next stage has a feasible plan when the others stay within their hypotheses: the
contingency itself, shifted (recursive feasibility).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from goop_env.scenarios import HYPOTHESES, Scenario, hypothesis_names

from agents.lexibr.best_response import BestResponse, LexicographicBestResponse, contingency_collision
from agents.options import PADDINGS
from agents.receding import shift_and_pad

__all__ = ["IBRResult", "LexIBR", "shift_and_pad", "PADDINGS", "HYPOTHESES"]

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
        collision_margin, lateral_margin: kept beyond the scenario's collision ellipse along and
            across the road [m], so that a plan on the constraint's boundary is not a collision
            for the environment (``Scenario.collision_shape``).
        hypotheses: the tracks of each player not planned (a subset of :data:`HYPOTHESES`).
        tail_times: [s] after the horizon at which every plan's contingency is checked (see the
            module docstring; empty: no contingency).
        restore_first, restore_iterations, restore_solver, restore_backup, zero_tol, comfort_iterations: see
            :class:`~agents.lexibr.best_response.LexicographicBestResponse`.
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
        lateral_margin: float | None = None,
        backup_solver: str | None = None,
        restore: bool = True,
        hypotheses: Sequence[str] = ("keep",),
        tail_times: Sequence[float] = (),
        restore_first: bool = False,
        restore_iterations: int | None = None,
        restore_solver: str | None = None,
        restore_backup: str | None = None,
        zero_tol: float = 1e-10,
        comfort_iterations: int | None = None,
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
        self.hypotheses = hypothesis_names("hypotheses", hypotheses)
        self.tail_times = np.asarray(sorted(float(t) for t in tail_times), float)
        if np.any(self.tail_times <= 0):
            raise ValueError(f"contingency times must be positive [s], got {list(tail_times)}")
        dt = self.model.dt
        self._tail_steps = np.rint(self.tail_times / dt).astype(int)
        if np.any(np.abs(self._tail_steps * dt - self.tail_times) > 1e-9):
            raise ValueError(f"contingency times must be multiples of the step {dt} s, got {list(tail_times)}")
        # every planned player's tracks: (other, hypothesis or None for a planned teammate)
        self.tracks = {a: [(o, h) for o in self.agents if o != a
                           for h in ((None,) if o in self.planned else self.hypotheses)] for a in self.planned}
        if all(a in self.planned for a in self.agents):  # nobody to keep a contingency from
            self.tail_times, self._tail_steps = self.tail_times[:0], self._tail_steps[:0]
        self._hypothesis: dict[tuple[str, str], np.ndarray] = {}
        # per planned player, the players not planned whose duty it is to avoid it (_responsible)
        self._their_duty: dict[str, set[str]] = {a: set() for a in self.planned}
        self._road = scenario.make_road()
        self._limits = self._road.lateral_limits()
        radius, width = scenario.collision_shape(collision_margin, lateral_margin)
        self.responders = {
            p.name: LexicographicBestResponse(
                self.model, contexts[p.name], p.preference, self.T, len(self.tracks[p.name]), radius, width=width,
                solver=solver, options=options, rtol=rtol, atol=atol, skip_satisfied=skip_satisfied,
                warm_duals=warm_duals, backup_solver=backup_solver, restore=restore, name=p.name,
                tail_times=self.tail_times,
                tail_others=[j for j, (_, h) in enumerate(self.tracks[p.name]) if h is not None],
                restore_first=restore_first, restore_iterations=restore_iterations, restore_solver=restore_solver,
                restore_backup=restore_backup, zero_tol=zero_tol,
                comfort_iterations=comfort_iterations)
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
        far = np.zeros((len(self.tracks[agent]), r.pieces.columns, 2))
        far[..., 0] = float(x0[0])
        far[..., 1] = float(x0[1]) + _FAR
        br = r.respond(x0, far, U_guess)
        return br.U if br.feasible else np.asarray(U_guess, float)

    def others_positions(self, X: Mapping[str, np.ndarray], agent: str) -> np.ndarray:
        """The positions ``(tracks, C, 2)`` [m] of ``agent``'s tracks (``self.tracks[agent]``) at
        steps ``1 .. T`` and the contingency's times (``C = T + len(tail_times)``): a teammate's
        latest trajectory and its contingency, a hypothesis of a player not planned."""
        rows = []
        for other, hypothesis in self.tracks[agent]:
            if hypothesis is None:  # a teammate: no contingency is checked against it (the tail unused)
                Xo = X[other]
                rows.append(np.vstack([Xo[1:, :2], np.tile(Xo[-1, :2], (len(self.tail_times), 1))]))
            elif other in self._their_duty[agent] and len(self.tail_times):
                track = self._hypothesis[other, hypothesis].copy()
                track[self.T:, 1] += _FAR  # its tail beside the road: not checked
                rows.append(track)
            else:
                rows.append(self._hypothesis[other, hypothesis])
        return np.stack(rows)

    def _responsible(self, x_other: np.ndarray, x_me: np.ndarray) -> bool:
        """Whether the contingency of the planned vehicle in the state ``x_me`` need not be
        clear of the one in ``x_other``, not planned: the duty to avoid the collision is that
        one's, as in RSS's rules of responsibility, when it follows (it travels the same way along
        the road, behind) or drives against its lane's direction (it is overtaking in the
        opposite lane)."""
        v_other, v_me = float(self.model.velocity(x_other)[0]), float(self.model.velocity(x_me)[0])
        direction = 1.0 if v_me >= 0 else -1.0
        follows = v_other * direction > 0 and (x_other[0] - x_me[0]) * direction < 0
        lane = int(self._road.lane_at(float(x_other[0]), float(x_other[1])))
        wrong_way = v_other * float(self._road.directions[lane]) < 0
        return bool(follows or wrong_way)

    def verify(self, agent: str, X: np.ndarray, tracks: np.ndarray) -> tuple[int | None, float]:
        """Check ``agent``'s trajectory ``X`` ``(T + 1, n)`` and its contingency in the
        environment's own model: its collision ellipse (no planner margin) against the tracks
        ``(tracks, C, 2)`` (:meth:`others_positions`) and the drivable area's hard limits. Returns
        the first column (0-based step ``1 .. T``, then the contingency's times) with a violation,
        None if there is none, and the largest violation (collision [m^2] or excess [m]; ``<= 0``
        is verified)."""
        radius, width = self.scenario.collision_shape()
        bad = contingency_collision(self.model, X, tracks, self.tail_times, radius, width,
                                    self.responders[agent].tail_others).max(axis=0) \
            if tracks.shape[0] else np.full(self.T + len(self.tail_times), -np.inf)
        low, high = self._limits
        py = np.concatenate([X[1:, 1], self.model.contingency_position(X[-1], self.tail_times)[1]])
        bad = np.maximum(bad, np.maximum(low - py, py - high))
        over = np.flatnonzero(bad > 0.0)
        return (int(over[0]) if over.size else None), float(bad.max())

    def _predict_hypotheses(self, x0: np.ndarray, predicted: Mapping[str, np.ndarray],
                            observed: Mapping[str, np.ndarray] | None = None) -> None:
        """Every hypothesis's positions ``(C, 2)`` of every player not planned, from the joint
        state ``x0``, every player's predicted states ``(T + 1, n)`` (``"keep"``: its speed kept
        after them) and the last observed controls ``(m,)`` of the players not planned
        (``"continue"``), and whose duty it is to avoid each planned player."""
        T, observed = self.T, observed or {}
        times = np.concatenate([np.arange(1, T + 1), T + self._tail_steps]) * self.model.dt
        index = {a: i for i, a in enumerate(self.agents)}
        self._hypothesis = {}
        self._their_duty = {a: {o for o in self.agents if o not in self.planned
                                and self._responsible(x0[index[o]], x0[index[a]])} for a in self.planned}
        for i, a in enumerate(self.agents):
            if a in self.planned:
                continue
            for h in self.hypotheses:
                if h in ("keep", "continue"):
                    if h == "keep":
                        Xa = predicted[a]
                    else:
                        u = observed.get(a)
                        u = self.model.clip_control(np.zeros(self.model.control_dim) if u is None else np.asarray(u, float))
                        Xa = self.model.roll_out(x0[i], np.tile(u, (T, 1)), self._clip_bounds[a])[0]
                    px, py = self.model.contingency_position(Xa[T], self.tail_times, brake=False)
                    self._hypothesis[a, h] = np.vstack([Xa[1:, :2], np.stack([px, py], axis=1)])
                else:  # "brake", "straight": from the measured state, the lateral position held
                    px, py = self.model.contingency_position(x0[i], times, brake=h == "brake")
                    self._hypothesis[a, h] = np.stack([px, py], axis=1)

    def solve(
        self,
        x0: np.ndarray,
        U_pred: Mapping[str, np.ndarray],
        L: int = 1,
        epsilon: float = 1e-3,
        extra_iteration: bool = False,
        observed: Mapping[str, np.ndarray] | None = None,
    ) -> IBRResult:
        """One decision stage from the joint state ``x0`` ``(N, n)`` (scenario order) and every
        player's predicted controls ``U_pred[agent]`` ``(T, m)`` (already shifted and padded);
        ``observed[agent]`` ``(m,)``: the last observed control of a player not planned (the
        ``continue`` hypothesis; the null control where it is missing)."""
        t0 = time.perf_counter()
        x0 = np.asarray(x0, float)
        X, U = {}, {}
        for i, a in enumerate(self.agents):
            X[a], U[a] = self.model.roll_out(x0[i], U_pred[a], self._clip_bounds[a])
        self._predict_hypotheses(x0, X, observed)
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
            X=X, U=U, iterations=iterations, converged=converged, change=float(change), l1_next=l1_next, time=elapsed,
            level_times=level_times, status={a: br.status for a, br in last.items()},
            values={a: br.values for a, br in last.items()}, feasible={a: br.feasible for a, br in last.items()},
            skipped=skipped, least_violation={a: br.least_violation for a, br in last.items()}, predicted=predicted)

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
