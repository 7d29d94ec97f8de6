"""Parametric NLPs of one player's lexicographic levels, built once and re-solved.

A player's trajectory over the horizon ``T`` is the states ``x_0 .. x_T`` (``x_0`` pinned to the
measured state) and the controls ``u_0 .. u_{T-1}``; stage ``t`` is scored on the state it
reaches, ``x_{t+1} = f(x_t, u_t)``, and the control ``u_t`` it applies, exactly as the
environment scores a step (:mod:`goop_env.preferences`).

Two layers:

- :func:`player_pieces` returns the *symbolic pieces* of one player (trajectory variables,
  dynamics defects, collision residuals against the other players' positions, and every level's
  stage residuals), written with the scenario's own model, road and objectives. It is what a
  coupled solver (the baseline) reuses: it can pass its own symbols for the others' positions.
- :class:`LevelProblem` turns the pieces into the NLP of level ``k`` (0-based)::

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

Variable layout (stage-major, as fatrop expects): for ``t = 0 .. T-1`` the block
``[x_t (n), c_t (k), u_t (m), s_t (ns)]``, then ``[x_T (n), c_T (k)]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from goop_env.dynamics import Model
from goop_env.preferences import Context, Objective, Preference, collision_residual

from agents.receding import SOLVERS

__all__ = [
    "PlayerPieces",
    "player_pieces",
    "LevelProblem",
    "SolverCall",
    "call_solver",
    "LevelResult",
    "FEASIBILITY_TOL",
    "SOLVERS",
    "default_solver_options",
]

FEASIBILITY_TOL = 1e-4  # largest constraint violation accepted as feasible (scaled units)


# -- symbolic pieces -------------------------------------------------------------------------


@dataclass
class PlayerPieces:
    """The symbolic trajectory problem of one player over ``T`` steps (CasADi SX).

    Attributes:
        x: ``T + 1`` state columns ``(n, 1)``; ``x[0]`` is the initial state.
        u: ``T`` control columns ``(m, 1)``.
        x0: parameter ``(n, 1)``: the measured initial state.
        others: ``(2 * n_others, T)``: column ``t`` holds the others' positions at step ``t + 1``
            as ``[px_1, py_1, px_2, py_2, ...]`` [m] (a parameter unless given).
        next_states: ``T`` columns ``f(x_t, u_t)`` (the state reached by stage ``t``).
        defects: ``T`` columns ``x_{t+1} - f(x_t, u_t)`` (zero on a dynamically feasible trajectory).
        collision: ``T`` columns ``(n_others, 1)``: ``radius^2 - |p(f(x_t,u_t)) - q_{t+1}|^2``
            (``<= 0`` is safe).
        residuals: ``residuals[k][t]``: column ``(R_k, 1)`` of level ``k``'s residuals at stage
            ``t``, evaluated at ``(f(x_t, u_t), u_t)`` (``<= 0`` is satisfied).
    """

    model: Model
    ctx: Context
    preference: Preference
    T: int
    n_others: int
    radius: float
    x: list[Any]
    u: list[Any]
    x0: Any
    others: Any
    next_states: list[Any]
    defects: list[Any]
    collision: list[Any]
    residuals: list[list[Any]]

    @property
    def K(self) -> int:
        return self.preference.K

    def n_residuals(self, k: int) -> int:
        """Number of residuals of level ``k`` per stage."""
        return int(self.residuals[k][0].shape[0])


def player_pieces(
    model: Model,
    ctx: Context,
    preference: Preference,
    T: int,
    n_others: int,
    radius: float,
    *,
    others: Any | None = None,
    name: str = "",
) -> PlayerPieces:
    """Symbolic pieces of one player's problem (see :class:`PlayerPieces`).

    ``radius`` [m] is the collision radius the player keeps from every other player; ``others``
    (``(2 * n_others, T)`` SX) replaces the others' position parameter, e.g. by another
    player's own position expressions in a coupled formulation."""
    if T < 1:
        raise ValueError(f"horizon T must be >= 1, got {T!r}")
    n, m = model.state_dim, model.control_dim
    x = [ca.SX.sym(f"{name}x{t}", n) for t in range(T + 1)]
    u = [ca.SX.sym(f"{name}u{t}", m) for t in range(T)]
    x0 = ca.SX.sym(f"{name}x0p", n)
    if others is None:
        others = ca.SX.sym(f"{name}others", 2 * n_others, T)
    # one stage written once with the scenario's model and objectives, as CasADi Functions, then
    # applied to every stage's symbols (one call per stage instead of one per operation: fast builds)
    xs, us, qs = ca.SX.sym("x", n), ca.SX.sym("u", m), ca.SX.sym("q", 2 * n_others)
    xn_s = model.step(xs, us)
    step_fn = ca.Function("step", [xs, us], [xn_s])
    p_s = model.position(xn_s)
    col_s = [collision_residual(p_s, (qs[2 * j], qs[2 * j + 1]), radius) for j in range(n_others)]
    col_fn = ca.Function("collision", [xs, us, qs], [ca.vertcat(*col_s) if col_s else ca.SX(0, 1)])
    res_fns = [ca.Function(f"res{k}", [xs, us], [ca.vertcat(*objective.residuals(ctx, xn_s, us))])
               for k, objective in enumerate(preference.objectives)]
    next_states, defects, collision = [], [], []
    residuals: list[list[Any]] = [[] for _ in preference.objectives]
    for t in range(T):
        xn = step_fn(x[t], u[t])
        next_states.append(xn)
        defects.append(x[t + 1] - xn)
        collision.append(col_fn(x[t], u[t], others[:, t]) if n_others else ca.SX(0, 1))
        for k, fn in enumerate(res_fns):
            residuals[k].append(fn(x[t], u[t]))
    return PlayerPieces(model, ctx, preference, T, n_others, float(radius), x, u, x0, others,
                        next_states, defects, collision, residuals)


# -- one level's NLP ---------------------------------------------------------------------------


def default_solver_options(solver: str) -> dict[str, Any]:
    """Options tuned for these small, warm-started problems. Every level is scaled to O(1)
    (see :class:`LevelProblem`); fatrop stops at 1e-4 (below the lexicographic tolerance, 1e-3
    relative; feasibility is checked numerically afterwards anyway), ~10 % faster than 1e-6.
    IPOPT keeps 1e-6: at 1e-4 the closed-loop city rollout of Result 1 changes qualitatively."""
    if solver == "ipopt":
        return {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": 200,
            "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-6,
            "ipopt.mu_strategy": "adaptive",
        }
    if solver == "fatrop":
        return {
            "print_time": False,
            "fatrop": {"print_level": 0, "max_iter": 200, "tol": 1e-4},
        }
    if solver == "sqp":
        return {
            "print_time": False,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "qpsol": "qrqp",
            "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
            "max_iter": 50,
            "convexify_strategy": "regularize",
        }
    raise ValueError(f"unknown solver {solver!r}; expected one of {SOLVERS}")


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
    skipped: bool = False
    objective: float = float("nan")
    infeasibility: float = float("nan")


class LevelProblem:
    """The NLP of level ``k`` of one player, built once (see the module docstring).

    ``solve(x0, others, bounds, X, U, scales)`` solves it for the measured state ``x0`` ``(n,)``,
    the others' positions ``others`` ``(n_others, T, 2)`` [m] at steps ``1 .. T``, the earlier
    levels' bounds ``bounds`` ``(k,)`` (``y_j* + tol_j``, unscaled), an initial guess of states
    ``X`` ``(T + 1, n)`` and controls ``U`` ``(T, m)``, and the level scales ``scales`` ``(k + 1,)``."""

    def __init__(self, pieces: PlayerPieces, k: int, solver: str = "ipopt", options: Mapping[str, Any] | None = None):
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
        ns = sum(self.ns_levels)
        self.ns = ns
        scale = ca.SX.sym("w", k + 1)
        c = [ca.SX.sym(f"c{t}", nc) for t in range(T + 1)]
        s = [ca.SX.sym(f"s{t}", ns) for t in range(T)]
        w, g, lbg, ubg, lbw, ubw = [], [], [], [], [], []
        u_lo, u_hi = model.control_low.tolist(), model.control_high.tolist()
        x_lo, x_hi = [-np.inf] * n, [np.inf] * n
        if model.speed_bounds is not None:  # the bicycle's speed state
            x_lo[3], x_hi[3] = model.speed_bounds
        f = 0
        for t in range(T):
            w += [pieces.x[t], c[t], pieces.u[t], s[t]]
            lbw += (x_lo if t > 0 else [-np.inf] * n) + [-np.inf] * nc + u_lo + [-np.inf] * ns
            ubw += (x_hi if t > 0 else [np.inf] * n) + [np.inf] * nc + u_hi + [np.inf] * ns
            # gap-closing constraints first (fatrop's stage layout)
            sq = [scale[j] * ca.sumsqr(s[t][self._slice(j)]) for j in range(nc)]
            g += [pieces.defects[t], c[t + 1] - c[t] - ca.vertcat(*sq) if nc else ca.SX(0, 1)]
            lbg += [0.0] * (n + nc)
            ubg += [0.0] * (n + nc)
            if t == 0:
                g += [pieces.x[0] - pieces.x0, c[0]]
                lbg += [0.0] * (n + nc)
                ubg += [0.0] * (n + nc)
            res = ca.vertcat(*[pieces.residuals[j][t] for j in range(k + 1)])
            g += [s[t] - res, -pieces.collision[t]]
            lbg += [0.0] * (ns + pieces.n_others)
            ubg += [np.inf] * (ns + pieces.n_others)
            f += ca.sumsqr(s[t][self._slice(k)])
        f = scale[k] * f
        w += [pieces.x[T], c[T]]
        lbw += x_lo + [-np.inf] * nc
        ubw += x_hi + [np.inf] * nc
        g += [c[T]]
        lbg += [-np.inf] * nc
        ubg += [np.inf] * nc  # replaced by the scaled bounds at solve time
        self._w = ca.vertcat(*w)
        self._g = ca.vertcat(*g)
        self.nw, self.ng = int(self._w.shape[0]), int(self._g.shape[0])
        self._lbw, self._ubw = np.array(lbw, float), np.array(ubw, float)
        self._lbg, self._ubg = np.array(lbg, float), np.array(ubg, float)
        self._p = ca.vertcat(pieces.x0, ca.vec(pieces.others), scale)
        nlp = {"x": self._w, "p": self._p, "f": f, "g": self._g}
        opts = default_solver_options(solver)
        for key, value in (options or {}).items():
            if isinstance(value, Mapping) and isinstance(opts.get(key), Mapping):
                opts[key] = {**opts[key], **value}
            else:
                opts[key] = value
        plugin = "sqpmethod" if solver == "sqp" else solver
        if solver == "fatrop":
            opts.setdefault("structure_detection", "manual")
            opts.setdefault("N", T)
            opts.setdefault("nx", [n + nc] * (T + 1))
            opts.setdefault("nu", [m + ns] * T + [0])
            opts.setdefault("ng", [n + nc + ns + pieces.n_others] + [ns + pieces.n_others] * (T - 1) + [nc])
        self.solver = _nlpsol(f"level{k}", plugin, nlp, opts)
        stride = n + nc + m + ns
        idx = np.arange(T * stride).reshape(T, stride)
        self.ix = np.vstack([idx[:, :n], T * stride + np.arange(n)[None, :]])  # (T+1, n)
        self.ic = np.vstack([idx[:, n:n + nc], T * stride + n + np.arange(nc)[None, :]])  # (T+1, nc)
        self.iu = idx[:, n + nc:n + nc + m]  # (T, m)
        self.is_ = idx[:, n + nc + m:]  # (T, ns)
        self.ub_rows = np.arange(self.ng - nc, self.ng)  # rows of c_T <= bounds
        residuals = ca.horzcat(*[ca.vertcat(*[pieces.residuals[j][t] for j in range(k + 1)]) for t in range(T)])
        self._residual_fn = ca.Function("res", [self._w, self._p], [residuals])
        self._g_fn = ca.Function("g", [self._w, self._p], [self._g])
        self.build_time = time.perf_counter() - t0

    def _slice(self, j: int) -> slice:
        start = sum(self.ns_levels[:j])
        return slice(start, start + self.ns_levels[j])

    # -- numeric helpers -----------------------------------------------------------------

    def params(self, x0: np.ndarray, others: np.ndarray, scales: Sequence[float]) -> np.ndarray:
        """Pack ``x0`` ``(n,)``, ``others`` ``(n_others, T, 2)`` and ``scales`` ``(k + 1,)`` into ``p``."""
        o = np.asarray(others, float).reshape(self.pieces.n_others, self.T, 2)
        scales = np.asarray(scales, float).reshape(-1)
        if scales.shape != (self.k + 1,) or not np.all(scales > 0):
            raise ValueError(f"level {self.k} needs {self.k + 1} positive scales, got {scales!r}")
        return np.concatenate([np.asarray(x0, float), o.transpose(1, 0, 2).reshape(-1), scales])

    def pack(self, X: np.ndarray, U: np.ndarray, p: np.ndarray, residuals: np.ndarray | None = None) -> np.ndarray:
        """A full primal guess from states ``X`` ``(T + 1, n)`` and controls ``U`` ``(T, m)``:
        slacks at their optimum ``max(0, r)`` and running sums accordingly. ``residuals``
        ``(T, >= ns)``: the stage residuals of levels ``0 .. k`` (first columns), if known."""
        w = np.zeros(self.nw)
        w[self.ix] = X
        w[self.iu] = U
        r = np.asarray(self._residual_fn(w, p)).T if residuals is None else residuals[:, : self.ns]  # (T, ns)
        s = np.maximum(r, 0.0)
        w[self.is_] = s
        if self.nc:
            scales = p[-(self.k + 1):]
            per = np.stack([scales[j] * np.sum(s[:, self._slice(j)] ** 2, axis=1) for j in range(self.nc)], axis=1)
            w[self.ic] = np.vstack([np.zeros((1, self.nc)), np.cumsum(per, axis=0)])
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return w[self.ix], w[self.iu]

    def level_value(self, w: np.ndarray, p: np.ndarray, level: int | None = None) -> float:
        """The unscaled violation (squared hinge) of ``level`` (default ``k``) at ``w``."""
        level = self.k if level is None else level
        r = np.asarray(self._residual_fn(w, p))[self._slice(level), :]
        return float(np.sum(np.maximum(r, 0.0) ** 2))

    def infeasibility(self, w: np.ndarray, p: np.ndarray, ubg: np.ndarray) -> float:
        """Largest violation of the constraints and variable bounds at ``w``."""
        g = np.asarray(self._g_fn(w, p)).ravel()
        viol = max(float(np.max(self._lbg - g, initial=0.0)), float(np.max(g - ubg, initial=0.0)))
        viol = max(viol, float(np.max(self._lbw - w, initial=0.0)), float(np.max(w - self._ubw, initial=0.0)))
        return viol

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
    ) -> LevelResult:
        """Solve from the guess ``(X, U)`` (and dual guesses, if given). Never raises on a
        solver failure: the result then has ``success=False`` and a status saying why.
        ``residuals``: the guess's stage residuals (see :meth:`pack`), if known; ``check=False``
        skips the numeric evaluation of the solution (``value`` and ``infeasibility`` are then
        NaN and ``success`` is the solver's word; the caller checks the solution itself)."""
        scales = np.ones(self.k + 1) if scales is None else np.asarray(scales, float)
        p = self.params(x0, others, scales)
        w0 = self.pack(X, U, p, residuals)
        ubg = self._ubg.copy()
        bounds = np.asarray(bounds, float).reshape(-1)
        if bounds.shape != (self.nc,):
            raise ValueError(f"level {self.k} needs {self.nc} earlier-level bounds, got {bounds!r}")
        ubg[self.ub_rows] = scales[: self.nc] * bounds
        call = call_solver(self.solver, w0, p, self._lbw, self._ubw, self._lbg, ubg, lam_g, lam_x)
        if call.sol is None:
            return LevelResult(X, U, np.inf, False, call.status, 0, call.time)
        sol, stats, elapsed, status = call.sol, call.stats, call.time, call.status
        w = np.asarray(sol["x"]).ravel()
        Xs, Us = self.unpack(w)
        if not check:
            return LevelResult(Xs, Us, np.nan, bool(stats.get("success", False)), status,
                               int(stats.get("iter_count", 0)), elapsed, w, np.asarray(sol["lam_g"]).ravel(),
                               np.asarray(sol["lam_x"]).ravel(), objective=float(sol["f"]) / float(scales[self.k]))
        infeasibility = self.infeasibility(w, p, ubg) if np.all(np.isfinite(w)) else np.inf
        success = bool(stats.get("success", False)) and infeasibility <= FEASIBILITY_TOL
        return LevelResult(
            Xs, Us, self.level_value(w, p), success, status, int(stats.get("iter_count", 0)), elapsed, w,
            np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel(),
            objective=float(sol["f"]) / float(scales[self.k]), infeasibility=infeasibility)


class SafetyProblem:
    """The feasibility-restoration NLP of one player: the least collision violation,

    ``min sum_t |s_t|^2  s.t.  dynamics, x_0 = x0, control (and speed) bounds,
    s_t >= radius^2 - |p(x_{t+1}) - q^j_{t+1}|^2`` [m^2] for every other player ``j``,

    i.e. the collision constraints of :class:`LevelProblem` in slack form and no preference at
    all. Its optimum is 0 exactly when a collision-free trajectory exists; a lexicographic best
    response restarts from it when level 1 finds no feasible point. Same parameters
    ``[x0, others]`` (no scales); built once."""

    def __init__(self, pieces: PlayerPieces, solver: str = "ipopt", options: Mapping[str, Any] | None = None):
        t0 = time.perf_counter()
        self.pieces, self.solver_name = pieces, solver
        model, T, no = pieces.model, pieces.T, pieces.n_others
        n, m = model.state_dim, model.control_dim
        s = [ca.SX.sym(f"s{t}", no) for t in range(T)]
        w, g, lbg, ubg, lbw, ubw = [], [], [], [], [], []
        u_lo, u_hi = model.control_low.tolist(), model.control_high.tolist()
        x_lo, x_hi = [-np.inf] * n, [np.inf] * n
        if model.speed_bounds is not None:
            x_lo[3], x_hi[3] = model.speed_bounds
        f = 0
        for t in range(T):
            w += [pieces.x[t], pieces.u[t], s[t]]
            lbw += (x_lo if t > 0 else [-np.inf] * n) + u_lo + [-np.inf] * no
            ubw += (x_hi if t > 0 else [np.inf] * n) + u_hi + [np.inf] * no
            g += [pieces.defects[t]]
            lbg += [0.0] * n
            ubg += [0.0] * n
            if t == 0:
                g += [pieces.x[0] - pieces.x0]
                lbg += [0.0] * n
                ubg += [0.0] * n
            g += [s[t] - pieces.collision[t]]
            lbg += [0.0] * no
            ubg += [np.inf] * no
            f += ca.sumsqr(s[t])
        w += [pieces.x[T]]
        lbw += x_lo
        ubw += x_hi
        self._lbw, self._ubw = np.array(lbw, float), np.array(ubw, float)
        self._lbg, self._ubg = np.array(lbg, float), np.array(ubg, float)
        p = ca.vertcat(pieces.x0, ca.vec(pieces.others))
        opts = default_solver_options(solver)
        for key, value in (options or {}).items():
            opts[key] = value
        if solver == "fatrop":
            opts.update(structure_detection="manual", N=T, nx=[n] * (T + 1), nu=[m + no] * T + [0],
                        ng=[n + no] + [no] * (T - 1) + [0])
        plugin = "sqpmethod" if solver == "sqp" else solver
        self.solver = _nlpsol("safety", plugin, {"x": ca.vertcat(*w), "p": p, "f": f, "g": ca.vertcat(*g)}, opts)
        stride = n + m + no
        idx = np.arange(T * stride).reshape(T, stride)
        self.ix = np.vstack([idx[:, :n], T * stride + np.arange(n)[None, :]])
        self.iu = idx[:, n:n + m]
        self.is_ = idx[:, n + m:]
        self.nw = T * stride + n
        self.build_time = time.perf_counter() - t0

    def solve(self, x0: np.ndarray, others: np.ndarray, X: np.ndarray, U: np.ndarray, collision: np.ndarray
              ) -> LevelResult:
        """From the guess ``(X, U)`` whose collision residuals are ``collision`` ``(T, n_others)``."""
        o = np.asarray(others, float).reshape(self.pieces.n_others, self.pieces.T, 2)
        p = np.concatenate([np.asarray(x0, float), o.transpose(1, 0, 2).reshape(-1)])
        w0 = np.zeros(self.nw)
        w0[self.ix], w0[self.iu], w0[self.is_] = X, U, np.maximum(collision, 0.0)
        call = call_solver(self.solver, w0, p, self._lbw, self._ubw, self._lbg, self._ubg)
        if call.sol is None:
            return LevelResult(X, U, np.inf, False, call.status, 0, call.time)
        w = np.asarray(call.sol["x"]).ravel()
        return LevelResult(w[self.ix], w[self.iu], float(call.sol["f"]), bool(call.stats.get("success", False)),
                           call.status, int(call.stats.get("iter_count", 0)), call.time, w)


@dataclass
class SolverCall:
    """One call of a CasADi ``nlpsol``: ``sol`` its outputs (None if the solver raised),
    ``stats`` its statistics, ``time`` the wall time of the call [s], ``status`` the return
    status in words (fatrop's numeric codes translated; ``"error: ..."`` if it raised)."""

    sol: dict[str, Any] | None
    stats: dict[str, Any]
    time: float
    status: str


def call_solver(solver: Any, w0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                lbg: np.ndarray, ubg: np.ndarray, lam_g: np.ndarray | None = None,
                lam_x: np.ndarray | None = None) -> SolverCall:
    """Call ``solver`` from the primal guess ``w0`` (and dual guesses, if given) with parameters
    ``p`` and bounds; a solver crash is reported in the result, never raised."""
    args = dict(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if lam_g is not None:
        args["lam_g0"] = lam_g
    if lam_x is not None:
        args["lam_x0"] = lam_x
    t0 = time.perf_counter()
    try:
        sol = solver(**args)
        stats = solver.stats()
    except RuntimeError as err:  # a solver crash is a failure, never an exception
        return SolverCall(None, {}, time.perf_counter() - t0, f"error: {err}")
    elapsed = time.perf_counter() - t0
    status = str(stats.get("return_status", ""))
    if status.lstrip("-").isdigit():  # fatrop reports a number: say what it means
        status = "Solve_Succeeded" if stats.get("success") else f"fatrop_status_{status}"
    return SolverCall(sol, stats, elapsed, status)


def _nlpsol(name: str, plugin: str, nlp: dict[str, Any], opts: dict[str, Any]) -> Any:
    """``ca.nlpsol``, with options CasADi rejects reported as a ``ValueError`` naming them."""
    try:
        return ca.nlpsol(name, plugin, nlp, opts)
    except RuntimeError as err:
        first = next((line for line in str(err).splitlines() if "option" in line.lower()), str(err).splitlines()[0])
        raise ValueError(f"solver {plugin!r} rejected the options {sorted(opts)}: {first.strip()}") from None
