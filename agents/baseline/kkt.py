"""The coupled game of ordered preference as one mixed complementarity problem (MCP), built as the
reference code builds it (Lee et al. 2025, CLeARoboticsLab/ordered-preferences,
``parametric_ordered_preferences_MPCC_game.jl``).

**One player, level by level** (:func:`flatten_player`). Level ``k`` (0-based, level 0 = highest
priority) of player ``i`` minimises ``f_k = w_k sum_t |s_{k,t}|^2`` (the smooth squared hinge of its
residuals, as in :mod:`agents.lexibr.problem`, times a positive scale ``w_k``, a parameter) over the
primal ``z_k`` subject to ``g_k(z_k) = 0`` and ``h_k(z_k) >= 0``. Level 0 has ``z_0 = [X, U, s_0]``,
``g_0`` = initial state and dynamics defects, ``h_0`` = control and (finite) state bounds, the
collision constraints against the other players' positions and ``s_0 - r_0 >= 0``. Level ``k + 1``
inherits everything and adds the KKT conditions of level ``k`` (derived symbolically)::

    z_{k+1} = [z_k, s_{k+1}, lam_k, mu_k]                (the duals become primals)
    g_{k+1} = [g_k, grad_z L_k],   L_k = f_k - lam_k' h_k - mu_k' g_k
    h_{k+1} = [h_k, s_{k+1} - r_{k+1}, lam_k, eps - sum(lam_k * h_k)]

The last row is the reference's relaxation of the inner complementarity ``lam_k * h_k = 0``: one
summed row per level, the same ``eps`` (a parameter) at every level. The scales ``w_k``
(``1 / max(1, f_k at the warm start)``, as IBR's levels) change no solution, only the size of the
multipliers: unscaled, ``reach_goal`` (~1e5 m^2) and ``comfort`` (~1) differ by five orders of
magnitude.

**All players: one MCP** (:class:`CoupledGame`). At the outermost level ``K - 1`` each player ``i``
has ``min f^i s.t. g^i = 0, h^i >= 0`` plus the collision constraints between players, which are
*shared* rows ``h_s >= 0`` (one per pair and step) with one multiplier ``lam_s`` for both players
of the pair (a variational generalised Nash equilibrium). The game's KKT system is the MCP::

    w = [z_i, mu_i, lam_i for every player i, lam_s]
    F = [grad_{z_i} L_i, g_i, h_i for every player i, h_s],   L_i = f_i - lam_i'h_i - mu_i'g_i - lam_s'h_s
    F(w) ⊥ w - lower,  lower = -inf for z_i, mu_i (equations), 0 for lam_i, lam_s

The outer level is exact (``lam >= 0`` are bounds of the MCP, as PATH gets them), not relaxed;
only the inner levels are relaxed by ``eps``. It is solved by the semismooth Newton method of
:mod:`agents.baseline.mcp` on CasADi's sparse Jacobian (no dense matrix of the game).

:meth:`CoupledGame.residuals` measures a point at ``eps = 0``: the exact KKT residuals
(stationarity, feasibility, every complementarity product) and the reference's acceptance value,
the largest *inner* product ``lam_k * h_k`` (:attr:`Residuals.inner`).

The MCP is built once per (scenario, ``T``) and solved with parameters
``p = [x0 of every player (N * n), eps, scales (sum K)]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import casadi as ca
import numpy as np

from goop_env.preferences import collision_residual
from goop_env.scenarios import Scenario

from agents.baseline.mcp import MCPResult, solve_mcp
from agents.options import SLACKS
from agents.pieces import player_pieces

__all__ = ["FlatPlayer", "flatten_player", "CoupledGame", "GameSolution", "Residuals"]


@dataclass
class FlatPlayer:
    """One player's flattened lexicographic problem (its outermost level), CasADi SX.

    ``z`` the outermost primal (the trajectory ``[x_0 .. x_T, u_0 .. u_{T-1}]`` first, then
    slacks and the induced primals), ``f`` the outermost objective, ``g`` equalities ``= 0`` (the
    first ``n_dynamics`` rows initial state and dynamics, the rest the inner levels'
    stationarity), ``h`` private inequalities ``>= 0`` (the player's own collision rows removed:
    they are the game's shared constraints), ``h_collision`` those rows (used when the player is
    solved alone), ``duals``/``rows`` the complementarity pairs ``lam_j``/``h_j`` of all inner
    levels (equal sizes), ``x``/``u`` the trajectory symbols, ``levels`` the ``K`` level values on
    the trajectory (the squared hinge, unscaled), ``sizes`` the per-level primal sizes (the growth
    of the problem)."""

    name: str
    z: Any
    f: Any
    g: Any
    h: Any
    h_collision: Any
    duals: Any
    rows: Any
    x: list[Any]
    u: list[Any]
    x0: Any
    n_dynamics: int = 0
    levels: list[Any] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)


def flatten_player(scenario: Scenario, name: str, T: int, eps: Any, others: Any | None = None,
                   n_others: int | None = None, radius: float | None = None, scales: Any | None = None,
                   width: float | None = None, slacks: str = "squared", inner_collisions: bool = True) -> FlatPlayer:
    """Flatten player ``name``'s nested lexicographic problem over horizon ``T`` (see the module
    docstring). ``eps`` the (symbolic) relaxation of the inner complementarities; ``others``
    ``(2 * n_others, T)`` the other players' positions at steps ``1 .. T`` (expressions or a
    symbol); ``radius`` and ``width`` [m] the collision ellipse's semi-axes (default: the
    scenario's ``collision_shape()``); ``scales`` ``(K,)`` the level scales ``w_k`` (default 1).
    Two choices where goop and the reference differ (measured in docs/table1.md): ``slacks`` ``"squared"`` (``w_k |s_k|^2``, IBR's
    levels) or ``"linear"`` (``w_k sum s_k`` with ``s_k >= 0``, the reference's); ``inner_collisions``
    the collision rows in every inner level (a player alone keeps clear at every level) or only in
    the game's shared outer rows (the reference's)."""
    if slacks not in SLACKS:
        raise ValueError(f"slacks must be one of {SLACKS}, got {slacks!r}")
    model = scenario.make_model()
    ctx = scenario.contexts(model)[name]
    spec = scenario.player(name)
    K = spec.preference.K
    if n_others is None:
        n_others = len(scenario.players) - 1
    if radius is None:
        radius, width = scenario.collision_shape()
    scales = ca.DM.ones(K) if scales is None else scales
    pieces = player_pieces(model, ctx, spec.preference, T, n_others, radius,
                           others=others, name=f"{name}_", width=width)
    traj = ca.vertcat(*pieces.x, *pieces.u)
    g = ca.vertcat(pieces.x[0] - pieces.x0, *pieces.defects)
    n_dynamics = int(g.numel())
    lo, hi = model.control_low, model.control_high
    x_lo, x_hi = pieces.state_low, pieces.state_high
    bounds = []
    for t in range(T):
        bounds += [pieces.u[t] - lo, hi - pieces.u[t]]
        for i in range(model.state_dim):  # rows only for finite state bounds (the drivable area, the bicycle's speed)
            if np.isfinite(x_lo[i]):
                bounds.append(pieces.x[t + 1][i] - float(x_lo[i]))
            if np.isfinite(x_hi[i]):
                bounds.append(float(x_hi[i]) - pieces.x[t + 1][i])
    for expr, low, high in ctx.terminal_conditions(pieces.x[T]):  # can still stop sideways in the drivable area
        bounds += [expr - float(low), float(high) - expr]
    h_bounds = ca.vertcat(*bounds)
    h_col = ca.vertcat(*[-c for c in pieces.collision]) if n_others else ca.SX(0, 1)
    n_bounds, n_col = int(h_bounds.numel()), int(h_col.numel())
    z, h = traj, ca.vertcat(h_bounds, h_col) if inner_collisions else h_bounds
    duals, rows, sizes, levels = [], [], [], []
    f = None
    for k in range(K):
        s_k = ca.SX.sym(f"{name}_s{k}", pieces.n_residuals(k) * T)
        r_k = ca.vertcat(*pieces.residuals[k])
        z = ca.vertcat(z, s_k)
        h = ca.vertcat(h, s_k - r_k) if slacks == "squared" else ca.vertcat(h, s_k - r_k, s_k)
        levels.append(ca.sumsqr(ca.fmax(0, r_k)))  # the level's value on the trajectory
        f = scales[k] * (ca.sumsqr(s_k) if slacks == "squared" else ca.sum1(s_k))
        sizes.append(int(z.numel()))
        if k == K - 1:
            break
        lam = ca.SX.sym(f"{name}_lam{k}", h.numel())
        mu = ca.SX.sym(f"{name}_mu{k}", g.numel())
        lagrangian = f - ca.dot(lam, h) - ca.dot(mu, g)
        duals.append(lam)
        rows.append(h)
        g = ca.vertcat(g, ca.gradient(lagrangian, z))
        h = ca.vertcat(h, lam, eps - ca.dot(lam, h))
        z = ca.vertcat(z, lam, mu)
    keep = [r for r in range(int(h.numel())) if not (inner_collisions and n_bounds <= r < n_bounds + n_col)]
    return FlatPlayer(name, z, f, g, h[keep], h_col,
                      ca.vertcat(*duals) if duals else ca.SX(0, 1), ca.vertcat(*rows) if rows else ca.SX(0, 1),
                      pieces.x, pieces.u, pieces.x0, n_dynamics, levels, sizes)


@dataclass(frozen=True)
class Residuals:
    """A point's residuals at ``eps = 0``, each a max-norm: ``stationarity`` (every level's
    ``grad L``, in scaled units), ``feasibility`` (dynamics, inequalities including the inner
    levels' rows, the multipliers' signs), ``complementarity`` the largest product ``lam_j h_j`` of
    their non-negative parts over every pair (inner and outer; a negative part is a feasibility
    violation, counted there), ``inner`` the largest over the inner levels' pairs only: the
    reference's acceptance value."""

    stationarity: float
    feasibility: float
    complementarity: float
    inner: float

    @property
    def exact(self) -> float:
        """The largest of stationarity, feasibility and complementarity: 0 at an exact solution."""
        return max(self.stationarity, self.feasibility, self.complementarity)

    def converged(self, tolerance: float) -> bool:
        """The exact residual at most ``tolerance``."""
        return self.exact <= tolerance


@dataclass(frozen=True)
class GameSolution(MCPResult):
    """One MCP solve: the solver's result (``w``, ``solved``, ``status``, ``residual`` the natural
    residual at its ``eps``, ``iterations``, ``time`` [s]) with the trajectories ``X[agent]``
    ``(T + 1, n)``, ``U[agent]`` ``(T, m)`` and the ``residuals`` at ``eps = 0``."""

    X: dict[str, np.ndarray] = field(default_factory=dict)
    U: dict[str, np.ndarray] = field(default_factory=dict)
    residuals: Residuals | None = None


class CoupledGame:
    """The coupled game of ordered preference of ``scenario`` over horizon ``T`` as one parametric
    MCP (see the module docstring), keeping the collision ellipse ``radius``/``width`` [m] between
    players (default: the scenario's ``collision_shape()``), with the formulation choices ``slacks``
    and ``inner_collisions`` of :func:`flatten_player`. Built once (``build_time`` [s]);
    :meth:`solve` solves it for the measured joint state ``x0`` ``(N, n)`` at relaxation ``eps``
    from a point ``w0``; :meth:`residuals` checks a point."""

    def __init__(self, scenario: Scenario, T: int, *, radius: float | None = None, width: float | None = None,
                 slacks: str = "squared", inner_collisions: bool = True):
        if not isinstance(T, int) or isinstance(T, bool) or T < 1:
            raise ValueError(f"baseline horizon T must be an integer >= 1, got {T!r}")
        t0 = time.perf_counter()
        self.scenario, self.T = scenario, T
        self.radius, self.width = scenario.collision_shape() if radius is None else (float(radius), width)
        self.agents = scenario.agents
        self.model = scenario.make_model()
        n, N = self.model.state_dim, len(self.agents)
        self.n, self.m, self.N = n, self.model.control_dim, N
        self.K = [scenario.player(a).preference.K for a in self.agents]
        eps = ca.SX.sym("eps")
        scales = ca.SX.sym("scales", sum(self.K))
        offsets = np.cumsum([0] + self.K)
        # each player's collision rows refer to the others' positions: placeholders, then substituted
        pos = [ca.SX.sym(f"pos{i}", 2, T) for i in range(N)]
        players = []
        for i, name in enumerate(self.agents):
            others = ca.vertcat(*[pos[j] for j in range(N) if j != i]) if N > 1 else None
            players.append(flatten_player(scenario, name, T, eps, others=others, n_others=N - 1, radius=self.radius,
                                          width=self.width, scales=scales[offsets[i]:offsets[i + 1]], slacks=slacks,
                                          inner_collisions=inner_collisions))
        actual = [ca.horzcat(*[ca.vertcat(*self.model.position(p.x[t + 1])) for t in range(T)]) for p in players]
        sub_from = ca.vertcat(*[ca.vec(q) for q in pos])
        sub_to = ca.vertcat(*[ca.vec(q) for q in actual])
        shared = [-collision_residual(self.model.position(players[i].x[t + 1]), self.model.position(players[j].x[t + 1]),
                                      self.radius, self.width)
                  for i in range(N) for j in range(i + 1, N) for t in range(T)]
        h_s = ca.vertcat(*shared) if shared else ca.SX(0, 1)
        lam_s = ca.SX.sym("lam_s", h_s.numel())
        W, F, lower = [], [], []
        stationarity, dynamics, inner_duals, inner_rows, outer_duals, outer_rows, levels = [], [], [], [], [], [], []
        self.ix, self.iu = {}, {}
        for p in players:
            g = ca.substitute(p.g, sub_from, sub_to)
            h = ca.substitute(p.h, sub_from, sub_to)
            lam = ca.SX.sym(f"{p.name}_lamo", h.numel())
            mu = ca.SX.sym(f"{p.name}_muo", g.numel())
            grad = ca.gradient(p.f - ca.dot(lam, h) - ca.dot(mu, g) - ca.dot(lam_s, h_s), p.z)
            start = sum(int(v.numel()) for v in W)
            self.ix[p.name] = start + np.arange((T + 1) * n).reshape(T + 1, n)
            self.iu[p.name] = start + (T + 1) * n + np.arange(T * self.m).reshape(T, self.m)
            W += [p.z, mu, lam]
            F += [grad, g, h]
            lower += [-np.inf] * int(p.z.numel() + mu.numel()) + [0.0] * int(lam.numel())
            stationarity += [grad, g[p.n_dynamics:]]
            dynamics.append(g[:p.n_dynamics])
            inner_duals.append(ca.substitute(p.duals, sub_from, sub_to))
            inner_rows.append(ca.substitute(p.rows, sub_from, sub_to))
            outer_duals.append(lam)
            outer_rows.append(h)
            levels += p.levels
        W.append(lam_s)
        F.append(h_s)
        lower += [0.0] * int(lam_s.numel())
        outer_duals.append(lam_s)
        outer_rows.append(h_s)
        w, F_all = ca.vertcat(*W), ca.vertcat(*F)
        params = ca.vertcat(*[p.x0 for p in players], eps, scales)
        self.nw = int(w.numel())
        if int(F_all.numel()) != self.nw:  # a square MCP by construction
            raise AssertionError(f"MCP of {self.nw} variables has {int(F_all.numel())} rows")
        self.lower = np.asarray(lower, float)
        self._F = ca.Function("F", [w, params], [F_all])
        self._J = ca.Function("J", [w, params], [ca.jacobian(F_all, w)])
        ind, inr = ca.vertcat(*inner_duals), ca.vertcat(*inner_rows)
        outd, outr = ca.vertcat(*outer_duals), ca.vertcat(*outer_rows)
        self._residuals = ca.Function("residuals", [w, params], [
            ca.vertcat(*stationarity), ca.vertcat(*dynamics), ind, inr, outd, outr])
        traj = ca.vertcat(*[ca.vertcat(*p.x, *p.u) for p in players])
        self._levels = ca.Function("levels", [traj], [ca.vertcat(*levels)])
        self.level_sizes = {p.name: p.sizes for p in players}
        self.build_time = time.perf_counter() - t0

    def params(self, x0: np.ndarray, eps: float, scales: np.ndarray | None = None) -> np.ndarray:
        """Pack the parameters (``scales`` ``(sum K,)``, default 1)."""
        scales = np.ones(sum(self.K)) if scales is None else np.asarray(scales, float).reshape(-1)
        return np.concatenate([np.asarray(x0, float).reshape(-1), [float(eps)], scales])

    def level_values(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Every player's ``K`` level values (the squared hinge, unscaled) at the trajectories of ``w``."""
        traj = np.concatenate([np.concatenate([w[self.ix[a]].ravel(), w[self.iu[a]].ravel()]) for a in self.agents])
        values = np.asarray(self._levels(traj)).ravel()
        offsets = np.cumsum([0] + self.K)
        return {a: values[offsets[i]:offsets[i + 1]] for i, a in enumerate(self.agents)}

    def scales(self, w: np.ndarray) -> np.ndarray:
        """The level scales ``1 / max(1, f_k)`` at the trajectories of ``w`` (players in order, levels
        in order), as IBR scales its levels."""
        return 1.0 / np.maximum(1.0, np.concatenate(list(self.level_values(w).values())))

    def initial_guess(self, x0: np.ndarray, U: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """A point: the trajectories rolled out from ``x0`` ``(N, n)`` with controls ``U`` (default
        zero; clipped to their bounds, as the environment does), everything else (slacks,
        multipliers) zero."""
        w = np.zeros(self.nw)
        x0 = np.asarray(x0, float).reshape(self.N, self.n)
        for i, a in enumerate(self.agents):
            u = np.zeros((self.T, self.m)) if U is None or a not in U else np.asarray(U[a], float)
            w[self.ix[a]], w[self.iu[a]] = self.model.roll_out(x0[i], u)
        return w

    def trajectories(self, w: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        return ({a: w[self.ix[a]].copy() for a in self.agents}, {a: w[self.iu[a]].copy() for a in self.agents})

    def residuals(self, w: np.ndarray, x0: np.ndarray, scales: np.ndarray | None = None) -> Residuals:
        """The residuals of ``w`` at ``eps = 0`` (see :class:`Residuals`), with the level ``scales``
        the point was solved with."""
        stat, dyn, ind, inr, outd, outr = (np.asarray(v).ravel() for v in
                                           self._residuals(w, self.params(x0, 0.0, scales)))
        signs = np.concatenate([outr, outd, inr, ind])  # every inequality row and multiplier: >= 0
        inner = _max_abs(np.maximum(ind, 0.0) * np.maximum(inr, 0.0))
        outer = _max_abs(np.maximum(outd, 0.0) * np.maximum(outr, 0.0))
        return Residuals(stationarity=_max_abs(stat), feasibility=max(_max_abs(dyn), float(np.max(-signs, initial=0.0))),
                         complementarity=max(inner, outer), inner=inner)

    def solve(self, x0: np.ndarray, eps: float, w0: np.ndarray, scales: np.ndarray | None = None, *,
              tol: float = 1e-8, max_iter: int = 150, max_time: float | None = None) -> GameSolution:
        """Solve the MCP at relaxation ``eps`` from ``w0`` with level ``scales`` (default 1): the
        semismooth Newton method (:func:`agents.baseline.mcp.solve_mcp`) to a natural residual of
        ``tol``, at most ``max_iter`` iterations and ``max_time`` [s]. Never raises on a problem it
        cannot solve: the status says why."""
        p = self.params(x0, eps, scales)
        result = solve_mcp(lambda v: np.asarray(self._F(v, p)).ravel(), lambda v: _csc(self._J(v, p)), w0, self.lower,
                           tol=tol, max_iter=max_iter, max_time=max_time)
        X, U = self.trajectories(result.w)
        return GameSolution(**vars(result), X=X, U=U, residuals=self.residuals(result.w, x0, scales))


def _csc(matrix: Any) -> Any:
    """A CasADi sparse DM as a SciPy CSC matrix."""
    import scipy.sparse as sp

    rows, cols = matrix.shape
    colind, row = matrix.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(matrix.nonzeros(), float), row, colind), shape=(rows, cols))


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0
