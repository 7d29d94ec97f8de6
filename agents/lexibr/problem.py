"""Parametric NLPs of one player's lexicographic levels, built once and re-solved.

:class:`LevelProblem` turns a player's symbolic pieces (:func:`agents.pieces.player_pieces`: the
trajectory over the horizon ``T``, its dynamics defects, collision residuals and every level's
stage residuals) into the NLP of level ``k`` (0-based)::

    min   w_k sum_t |s_{k,t}|^2
    s.t.  x_0 = x0,  x_{t+1} = f(x_t, u_t),  u_low <= u_t <= u_high   (speed bounds if any)
          |p(x_{t+1}) - q^j_{t+1}|^2 >= radius^2          for every other player j
          s_{j,t} >= r_j(x_{t+1}, u_t)                  for every level j <= k
          c_{j,0} = 0,  c_{j,t+1} = c_{j,t} + w_j |s_{j,t}|^2,  c_{j,T} <= w_j (y_j* + tol_j)   (j < k)

``w_j > 0`` are scale parameters (``1 / max(1, typical value)``): a level such as
``reach_goal`` has values ~1e5 [m^2] while ``stay_in_lane`` has ~1; scaling every level to O(1)
is what keeps IPOPT's convergence test and the bound constraints well conditioned. They change
no optimum: the level value reported is the unscaled violation.

The slack form ``min s^2 s.t. s >= r`` is the smooth form of the squared hinge
``max(0, r)^2`` (its optimum is the hinge), so the level's objective is twice differentiable
and its optimum is the environment's violation. The earlier levels' bounds are written with
running sums ``c_j`` carried as extra states, so that every constraint couples only neighbouring
stages: the problem has the stage structure of an optimal control problem, which fatrop
exploits and which keeps IPOPT's KKT matrix banded.

The parameters ``p = [x0 (n), others (2 * n_others * T), w (k + 1)]`` are the measured state,
the other players' positions at steps ``1 .. T`` [m] and the scales; the bounds ``y_j* + tol_j`` enter as the
constraint bounds ``ubg``, so a level problem is built once and solved with any of them.

Variable layout (stage-major, as fatrop expects; assembled by :class:`agents.nlp.StageNLP`): for
``t = 0 .. T-1`` the block ``[x_t (n), c_t (k), u_t (m), s_t (ns)]``, then ``[x_T (n), c_T (k)]``.
The last state must satisfy the player's terminal conditions (``Context.terminal_conditions``:
it can still stop moving sideways inside the drivable area), so that the next stage's problem
keeps a feasible point. The state bounds ``x_low``/``x_high`` are the player's hard bounds
(:meth:`goop_env.preferences.Context.state_bounds`: the model's, e.g. the bicycle's speed, and the
road's drivable area for the lateral position, :data:`agents.pieces.LIMIT_MARGIN` inside its limits).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from agents.nlp import StageNLP, first_level_solver_options, merge_options, warm_solver_options
from agents.options import SOLVERS
from agents.pieces import PlayerPieces

__all__ = [
    "LevelProblem",
    "SafetyProblem",
    "LevelResult",
    "FEASIBILITY_TOL",
]

FEASIBILITY_TOL = 1e-4  # largest constraint violation accepted as feasible (scaled units)


# -- one level's NLP ---------------------------------------------------------------------------


@dataclass
class LevelResult:
    """The outcome of one level solve.

    ``X`` ``(T + 1, n)`` states, ``U`` ``(T, m)`` controls, ``value`` the level's violation on
    ``(X, U)`` (the squared hinge of :mod:`goop_env.preferences`, recomputed numerically, unscaled),
    ``objective`` the solver's unscaled objective ``sum s^2`` (>= ``value``; equal at an optimum),
    ``success`` whether the solver reported success *and* the solution satisfies every constraint
    within ``FEASIBILITY_TOL``, ``status`` the solver's return status, ``iterations``, ``time``
    the wall time of the solver call [s], ``infeasibility`` the largest constraint violation."""

    X: np.ndarray
    U: np.ndarray
    value: float
    success: bool
    status: str
    iterations: int
    time: float
    w: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    objective: float = float("nan")
    infeasibility: float = float("nan")


class LevelProblem:
    """The NLP of level ``k`` of one player, built once (see the module docstring).

    ``solve(x0, others, bounds, X, U, scales)`` solves it for the measured state ``x0`` ``(n,)``,
    the others' positions ``others`` ``(n_others, T, 2)`` [m] at steps ``1 .. T``, the earlier
    levels' bounds ``bounds`` ``(k,)`` (``y_j* + tol_j``, unscaled), an initial guess of states
    ``X`` ``(T + 1, n)`` and controls ``U`` ``(T, m)``, and the level scales ``scales`` ``(k + 1,)``.

    ``warm=True`` (a level after the first) builds a second instance of the same NLP with
    :func:`agents.nlp.warm_solver_options` (fatrop: a small ``bound_push``), ``warm_nlp``, which
    ``solve(..., close=True)`` uses for a guess close to the optimum; None for solvers without such
    options."""

    def __init__(self, pieces: PlayerPieces, k: int, solver: str = "ipopt", options: Mapping[str, Any] | None = None,
                 warm: bool = False):
        if not 0 <= k < pieces.K:
            raise ValueError(f"level k must be in [0, {pieces.K - 1}], got {k!r}")
        if solver not in SOLVERS:
            raise ValueError(f"unknown solver {solver!r}; expected one of {SOLVERS}")
        t0 = time.perf_counter()
        self.pieces, self.k, self.solver_name = pieces, k, solver
        model, T = pieces.model, pieces.T
        n, m, nc = model.state_dim, model.control_dim, k
        self.n, self.m, self.nc, self.T = n, m, nc, T
        self.ns_levels = [pieces.n_residuals(j) for j in range(k + 1)]
        self.ns = ns = sum(self.ns_levels)
        scale = ca.SX.sym("w", k + 1)
        c = [ca.SX.sym(f"c{t}", nc) for t in range(T + 1)]
        s = [ca.SX.sym(f"s{t}", ns) for t in range(T)]
        nlp = StageNLP(T)
        f = 0
        for t in range(T):
            _trajectory_stage(nlp, pieces, t)
            nlp.state("c", c[t], stage=t)
            nlp.control("s", s[t], stage=t)
            sq = [scale[j] * ca.sumsqr(s[t][self._slice(j)]) for j in range(nc)]
            nlp.gap(c[t + 1] - c[t] - ca.vertcat(*sq) if nc else ca.SX(0, 1), stage=t)
            if t == 0:
                nlp.constraint(c[0], stage=0)
            res = ca.vertcat(*[pieces.residuals[j][t] for j in range(k + 1)])
            nlp.constraint(s[t] - res, 0.0, np.inf, stage=t)
            nlp.constraint(-pieces.collision[t], 0.0, np.inf, stage=t)
            if t == T - 1 and pieces.tail is not None:  # the contingency from x_T = f(x_{T-1}, u_{T-1})
                nlp.constraint(-pieces.tail, 0.0, np.inf, stage=t)
            f += ca.sumsqr(s[t][self._slice(k)])
        nlp.state("x", pieces.x[T], pieces.state_low, pieces.state_high, stage=T)
        nlp.state("c", c[T], stage=T)
        _terminal_stage(nlp, pieces)
        nlp.constraint(c[T], -np.inf, np.inf, stage=T, name="bounds")  # upper bounds given at solve time
        self._p = ca.vertcat(pieces.x0, ca.vec(pieces.others), scale)
        # the first level from the solver's own barrier start (agents.nlp.first_level_solver_options);
        # the caller's options win
        own = merge_options(first_level_solver_options(solver) if k == 0 else None, options)
        self.nlp = nlp.build(f"level{k}", solver, scale[k] * f, self._p, own)
        # the same NLP for starts close to the optimum (agents.nlp.warm_solver_options), for the
        # later levels (a level's start can be close only after the first); the caller's options win; the same
        # name, so that with the JIT both instances share one compiled object (agents.jit_cc)
        warm_options = warm_solver_options(solver) if k and warm else None
        self.warm_nlp = nlp.build(f"level{k}", solver, scale[k] * f, self._p,
                                  merge_options(warm_options, options)) if warm_options else None
        self.solver, self.nw, self.ng = self.nlp.solver, self.nlp.nw, self.nlp.ng
        self.ix, self.ic = self.nlp.index["x"], self.nlp.index["c"]  # (T+1, n), (T+1, nc)
        self.iu, self.is_ = self.nlp.index["u"], self.nlp.index["s"]  # (T, m), (T, ns)
        self.ub_rows = self.nlp.rows["bounds"][0]  # rows of c_T <= bounds
        self._block = n + nc + m + ns  # the stage-major layout (see the module docstring), checked:
        rows = np.arange(T)[:, None] * self._block
        assert all(np.array_equal(index[:T], rows + offset + np.arange(index.shape[1])) for index, offset in
                   ((self.ix, 0), (self.ic, n), (self.iu, n + nc), (self.is_, n + nc + m)))
        residuals = ca.horzcat(*[ca.vertcat(*[pieces.residuals[j][t] for j in range(k + 1)]) for t in range(T)])
        self._residual_fn = self.nlp.function("res", residuals)
        self.build_time = time.perf_counter() - t0

    def _slice(self, j: int) -> slice:
        start = sum(self.ns_levels[:j])
        return slice(start, start + self.ns_levels[j])

    # -- numeric helpers -----------------------------------------------------------------

    def params(self, x0: np.ndarray, others: np.ndarray, scales: Sequence[float]) -> np.ndarray:
        """Pack ``x0`` ``(n,)``, ``others`` ``(n_others, T, 2)`` and ``scales`` ``(k + 1,)`` into ``p``."""
        scales = np.asarray(scales, float).reshape(-1)
        if scales.shape != (self.k + 1,) or not np.all(scales > 0):
            raise ValueError(f"level {self.k} needs {self.k + 1} positive scales, got {scales!r}")
        return np.concatenate([_state_and_others(self.pieces, x0, others), scales])

    def pack(self, X: np.ndarray, U: np.ndarray, p: np.ndarray, residuals: np.ndarray | None = None) -> np.ndarray:
        """A full primal guess from states ``X`` ``(T + 1, n)`` and controls ``U`` ``(T, m)``:
        slacks at their optimum ``max(0, r)`` and running sums accordingly. ``residuals``
        ``(T, >= ns)``: the stage residuals of levels ``0 .. k`` (first columns), if known."""
        n, nc, m, T = self.n, self.nc, self.m, self.T
        w = np.zeros(self.nw)
        stages, last = w[: T * self._block].reshape(T, self._block), w[T * self._block:]  # views of w
        stages[:, :n], last[:n] = X[:T], X[T]
        stages[:, n + nc: n + nc + m] = U
        if residuals is None:
            r = np.asarray(self._residual_fn(w, p)).T  # (T, ns)
        else:
            r = residuals[:, : self.ns]
        s = stages[:, n + nc + m:]
        np.maximum(r, 0.0, out=s)
        if nc:
            scales = p[-(self.k + 1):]
            sq = s * s
            c = stages[:, n: n + nc]  # c_0 = 0, c_{t+1} = c_t + w_j |s_{j,t}|^2
            for j in range(nc):
                np.cumsum(scales[j] * sq[:, self._slice(j)].sum(axis=1), out=c[:, j])
            last[n:] = c[-1]
            c[1:] = c[:-1].copy()
            c[0] = 0.0
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n, nc, m, T = self.n, self.nc, self.m, self.T
        stages = w[: T * self._block].reshape(T, self._block)
        X = np.empty((T + 1, n))
        X[:T], X[T] = stages[:, :n], w[T * self._block: T * self._block + n]
        return X, stages[:, n + nc: n + nc + m].copy()

    def level_value(self, w: np.ndarray, p: np.ndarray, level: int | None = None) -> float:
        """The unscaled violation (squared hinge) of ``level`` (default ``k``) at ``w``."""
        level = self.k if level is None else level
        r = np.asarray(self._residual_fn(w, p))[self._slice(level), :]
        return float(np.sum(np.maximum(r, 0.0) ** 2))

    def infeasibility(self, w: np.ndarray, p: np.ndarray, ubg: np.ndarray) -> float:
        """Largest violation of the constraints and variable bounds at ``w``."""
        return self.nlp.infeasibility(w, p, ubg)

    def solve(
        self,
        x0: np.ndarray,
        others: np.ndarray,
        bounds: Sequence[float],
        X: np.ndarray,
        U: np.ndarray,
        scales: Sequence[float] | None = None,
        lam_g: np.ndarray | None = None,
        lam_x: np.ndarray | None = None,
        residuals: np.ndarray | None = None,
        check: bool = True,
        close: bool = False,
    ) -> LevelResult:
        """Solve from the guess ``(X, U)`` (and dual guesses, if given). Never raises on a
        solver failure: the result then has ``success=False`` and a status saying why.
        ``residuals``: the guess's stage residuals (see :meth:`pack`), if known; ``check=False``
        skips the numeric evaluation of the solution (``value`` and ``infeasibility`` are then
        NaN and ``success`` is the solver's word; the caller checks the solution itself).
        ``close``: the guess is believed close to the optimum: solved by the instance built with
        :func:`agents.nlp.warm_solver_options` (``warm=True``), if there is one."""
        scales = np.ones(self.k + 1) if scales is None else np.asarray(scales, float)
        p = self.params(x0, others, scales)
        w0 = self.pack(X, U, p, residuals)
        bounds = np.asarray(bounds, float).reshape(-1)
        if bounds.shape != (self.nc,):
            raise ValueError(f"level {self.k} needs {self.nc} earlier-level bounds, got {bounds!r}")
        ubg = self.nlp.ubg.copy()
        ubg[self.ub_rows] = scales[: self.nc] * bounds
        nlp = self.warm_nlp if close and self.warm_nlp is not None else self.nlp
        call = nlp.call(w0, p, ubg=ubg, lam_g=lam_g, lam_x=lam_x)
        if call.sol is None:
            return LevelResult(X, U, np.inf, False, call.status, 0, call.time)
        sol, stats = call.sol, call.stats
        w = np.asarray(sol["x"]).ravel()
        Xs, Us = self.unpack(w)
        success = bool(stats.get("success", False))
        value = infeasibility = np.nan
        if check:
            infeasibility = self.infeasibility(w, p, ubg) if np.all(np.isfinite(w)) else np.inf
            success = success and infeasibility <= FEASIBILITY_TOL
            value = self.level_value(w, p)
        return LevelResult(Xs, Us, value, success, call.status, int(stats.get("iter_count", 0)), call.time, w,
                           np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel(),
                           objective=float(sol["f"]) / float(scales[self.k]), infeasibility=infeasibility)


class SafetyProblem:
    """The feasibility-restoration NLP of one player: the least collision violation,

    ``min sum_t |s_t|^2  s.t.  dynamics, x_0 = x0, control and state bounds,
    s_t >= radius^2 - |p(x_{t+1}) - q^j_{t+1}|^2`` [m^2] for every other player ``j``,

    i.e. the collision constraints of :class:`LevelProblem` in slack form and no preference at
    all. Its optimum is 0 exactly when a collision-free trajectory exists; a lexicographic best
    response restarts from it when level 1 finds no feasible point. Same parameters
    ``[x0, others]`` (no scales); built once. The contingency's collision residuals
    (``pieces.tail``) have their slacks ``st`` too, in the last stage. Variable layout: for
    ``t = 0 .. T-1`` the block ``[x_t (n), u_t (m), s_t (n_others)]`` (the last with ``st``), then
    ``x_T (n)``."""

    def __init__(self, pieces: PlayerPieces, solver: str = "ipopt", options: Mapping[str, Any] | None = None):
        t0 = time.perf_counter()
        self.pieces, self.solver_name = pieces, solver
        T, no = pieces.T, pieces.n_others
        s = [ca.SX.sym(f"s{t}", no) for t in range(T)]
        nlp = StageNLP(T)
        f = 0
        for t in range(T):
            _trajectory_stage(nlp, pieces, t)
            nlp.control("s", s[t], stage=t)
            nlp.constraint(s[t] - pieces.collision[t], 0.0, np.inf, stage=t)
            f += ca.sumsqr(s[t])
            if t == T - 1 and pieces.tail is not None:
                st = ca.SX.sym("st", pieces.tail.shape[0])
                nlp.control("st", st, stage=t)
                nlp.constraint(st - pieces.tail, 0.0, np.inf, stage=t)
                f += ca.sumsqr(st)
        nlp.state("x", pieces.x[T], pieces.state_low, pieces.state_high, stage=T)
        _terminal_stage(nlp, pieces)
        p = ca.vertcat(pieces.x0, ca.vec(pieces.others))
        self.nlp = nlp.build("safety", solver, f, p, options)
        self.solver, self.nw = self.nlp.solver, self.nlp.nw
        self.ix, self.iu, self.is_ = self.nlp.index["x"], self.nlp.index["u"], self.nlp.index["s"]
        self.ist = self.nlp.index.get("st")
        self.build_time = time.perf_counter() - t0

    def solve(self, x0: np.ndarray, others: np.ndarray, X: np.ndarray, U: np.ndarray, collision: np.ndarray
              ) -> LevelResult:
        """From the guess ``(X, U)`` whose collision residuals are ``collision``
        ``(pieces.columns, n_others)`` (the horizon's steps, then the contingency's times)."""
        p = _state_and_others(self.pieces, x0, others)
        w0 = np.zeros(self.nw)
        T = self.pieces.T
        w0[self.ix], w0[self.iu], w0[self.is_] = X, U, np.maximum(collision[:T], 0.0)
        if self.ist is not None:
            tail = collision[T:][:, list(self.pieces.tail_others)]  # (times, tail others), time-major as the rows
            w0[self.ist] = np.maximum(tail, 0.0).reshape(self.ist.shape)
        call = self.nlp.call(w0, p)
        if call.sol is None:
            return LevelResult(X, U, np.inf, False, call.status, 0, call.time)
        w = np.asarray(call.sol["x"]).ravel()
        return LevelResult(w[self.ix], w[self.iu], float(call.sol["f"]), bool(call.stats.get("success", False)),
                           call.status, int(call.stats.get("iter_count", 0)), call.time, w)


# -- helpers -----------------------------------------------------------------------------------


def _trajectory_stage(nlp: StageNLP, pieces: PlayerPieces, t: int) -> None:
    """The player's own part of stage ``t`` (``t < T``): ``x_t`` (state bounds, ``x_0`` pinned to
    the parameter ``x0`` instead), ``u_t`` (control bounds) and the dynamics defect as gap rows."""
    model = pieces.model
    low, high = (pieces.state_low, pieces.state_high) if t > 0 else (-np.inf, np.inf)
    nlp.state("x", pieces.x[t], low, high, stage=t)
    nlp.control("u", pieces.u[t], model.control_low, model.control_high, stage=t)
    nlp.gap(pieces.defects[t], stage=t)
    if t == 0:
        nlp.constraint(pieces.x[0] - pieces.x0, stage=0)


def _terminal_stage(nlp: StageNLP, pieces: PlayerPieces) -> None:
    """The player's terminal conditions on ``x_T`` (``Context.terminal_conditions``)."""
    for expr, low, high in pieces.ctx.terminal_conditions(pieces.x[pieces.T]):
        nlp.constraint(expr, low, high, stage=pieces.T)


def _state_and_others(pieces: PlayerPieces, x0: np.ndarray, others: np.ndarray) -> np.ndarray:
    """The parameters ``[x0 (n), vec(others) (2 n_others C)]`` from ``x0`` ``(n,)`` and the others'
    positions ``(n_others, C, 2)`` [m], ``C = pieces.columns`` (column ``t`` of the symbol: every
    other's position at step ``t + 1``, then at the contingency's times)."""
    o = np.asarray(others, float).reshape(pieces.n_others, pieces.columns, 2)
    return np.concatenate([np.asarray(x0, float), o.transpose(1, 0, 2).reshape(-1)])
