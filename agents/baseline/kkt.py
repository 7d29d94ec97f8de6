"""The coupled game of ordered preference, flattened with KKT conditions into one NLP.

The standard formulation (Lee et al. 2025, the reference Julia code
CLeARoboticsLab/ordered-preferences, ``parametric_ordered_preferences_MPCC_game.jl``):

**One player, level by level.** Level ``k`` (0-based, level 0 = highest priority) of player
``i`` minimises ``f_k = w_k sum_t |s_{k,t}|^2`` (the smooth squared hinge of its residuals, as in
:mod:`agents.lexibr.problem`, times a positive scale ``w_k``, a parameter) over the primal ``z_k``
subject to ``g_k(z_k) = 0`` and ``h_k(z_k) >= 0``. Level 0 has ``z_0 = [X, U, s_0]``, ``g_0`` =
initial state and dynamics defects, ``h_0`` = control and (finite) state bounds, the collision
constraints against the other players' positions and ``s_0 - r_0 >= 0``. Level ``k + 1`` inherits
everything and adds the KKT conditions of level ``k`` (derived symbolically, ``ca.gradient``)::

    z_{k+1} = [z_k, s_{k+1}, lam_k, mu_k]                (the duals become primals)
    g_{k+1} = [g_k, grad_z L_k],   L_k = f_k - lam_k' h_k - mu_k' g_k
    h_{k+1} = [h_k, s_{k+1} - r_{k+1}, lam_k, c_eps(lam_k, h_k)]

``c_eps`` is the relaxed complementarity ``lam_k * h_k = 0``: the reference code's *summed*
``eps - sum(lam_k * h_k)`` (one row) or Scholtes' *pairwise* ``eps - lam_k * h_k`` (one row per
pair); ``eps`` is a parameter. The scales ``w_k`` (``1 / max(1, f_k at the warm start)``, as IBR's
levels) change no solution, only the size of the multipliers: unscaled, ``reach_goal``
(~1e5 m^2) and ``comfort`` (~1) differ by five orders of magnitude.

**All players, coupled.** At the outermost level ``K - 1`` each player ``i`` has the problem
``min f^i s.t. g^i = 0, h^i >= 0`` plus the collision constraints, which become *shared*
constraints ``|p_i(t) - p_j(t)|^2 - radius^2 >= 0`` (one per pair and step) with one multiplier
``lam_s`` shared by both players of the pair (a variational generalised Nash equilibrium). The
game's KKT system (every player's stationarity ``grad_{z^i} L^i = 0``, primal feasibility, dual
feasibility and the complementarities ``lam^i * h^i = 0``, ``lam_s * h_s = 0``) is one mixed
complementarity problem. Without PATH we solve it as an NLP with IPOPT: the stationarity,
feasibility and dual-feasibility conditions are the constraints, the objective a small proximal
term ``rho / 2 |w - w_ref|^2`` to the warm start (the role of PATH's proximal perturbation in the
reference code, selecting one point among a continuum of multipliers), and the complementarities
enter in one of three :data:`FORMULATIONS`:

- ``"summed"``: the reference code's ``eps - sum(lam * h) >= 0`` per player (and one for the
  shared rows), ``eps`` tightened over a schedule;
- ``"pairwise"``: Scholtes' ``eps - lam_j h_j >= 0`` for every pair, the same schedule;
- ``"penalty"``: "elastic mode", an exact l1 penalty ``pi * sum_j lam_j h_j`` in the objective
  (every product is >= 0 on the feasible set, so the sum is the l1 norm of the complementarity);
  the inner levels keep the summed relaxation at ``eps`` inside their constraints, where it is
  inactive once the penalty drives the products to zero;
- ``"ks"``: Kanzow-Schwartz's relaxation ``phi_KS(lam_j, h_j; eps) <= 0`` pair by pair, at every
  level (:func:`relaxed_complementarity`), the same schedule;
- ``"fb"``: every complementarity pair, inner and outer, as the smoothed Fischer-Burmeister
  equation ``phi_mu(lam_j, h_j) = 0`` with ``mu = eps`` (:func:`fischer_burmeister`; the inner
  levels in :func:`flatten_player`'s ``inner="fb"`` form), so that the whole KKT system is one
  square system of equations ``F(w; mu) = 0``, solved by Levenberg-Marquardt
  (:meth:`CoupledGame.solve`) along ``mu -> 0``, every multiplier warm-started with the primal.

Which converges how often, at what cost, is measured in docs/research-history.md (Table I) (``penalty``
is the default: the others did not do better).

:meth:`CoupledGame.residuals` measures the exact (``eps = 0``) KKT residuals of a returned point
(stationarity, primal and dual feasibility, complementarity); a stage is converged when all are
below a tolerance, whatever the solver said.

The NLP is built once per (scenario, ``T``, formulation) and solved with parameters
``p = [x0 of every player (N * n), eps, pi, scales (N * K), w_ref]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import casadi as ca
import numpy as np

from goop_env.preferences import collision_residual
from goop_env.scenarios import Scenario

from agents.options import FORMULATIONS

# how an inner level's complementarity is written into the next level (flatten_player's ``inner``)
INNER = ("summed", "pairwise", "ks", "fb")
from agents.pieces import player_pieces
from agents.nlp import StageNLP, merge_options

__all__ = ["FORMULATIONS", "INNER", "FlatPlayer", "flatten_player", "CoupledGame", "GameSolution", "Residuals"]

# the inner-level form of each formulation (flatten_player's ``inner``)
_INNER_OF = {"summed": "summed", "pairwise": "pairwise", "penalty": "summed", "ks": "ks", "fb": "fb"}
# the fb formulation's Levenberg-Marquardt solve (CoupledGame.solve): stop at max|F| <= tol, at
# most max_iter Jacobians, damping lambda from lambda0 (x 0.1 after an accepted step, x 10 after a
# rejected one, at most lambda_max)
_LM_OPTIONS = {"tol": 1e-10, "max_iter": 100, "lambda0": 1e-4, "lambda_max": 1e8, "max_wall_time": None}

# the level problems' IPOPT defaults (agents.nlp.default_solver_options), with more iterations and
# tighter tolerances: the point must pass the residual check (1e-6) of CoupledGame.residuals
_GAME_OPTIONS = {"ipopt.max_iter": 1000, "ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-8,
                 "ipopt.acceptable_constr_viol_tol": 1e-6, "ipopt.compl_inf_tol": 1e-8}


@dataclass
class FlatPlayer:
    """One player's flattened lexicographic problem (its outermost level), CasADi SX.

    ``z`` the outermost primal (the trajectory ``[x_0 .. x_T, u_0 .. u_{T-1}]`` first, then
    slacks and the induced primals), ``f`` the outermost objective, ``g`` equalities ``= 0`` (the
    first ``n_dynamics`` rows initial state and dynamics, the rest the inner levels'
    stationarity), ``h`` private inequalities ``>= 0`` (the player's own collision rows removed:
    they are the game's shared constraints), ``h_collision`` those rows (used when the player is
    solved alone), ``duals``/``rows`` the complementarity pairs ``lam_j``/``h_j`` of all inner
    levels (equal sizes), ``x``/``u`` the trajectory symbols, ``levels`` the ``K`` level values on the
    trajectory (the squared hinge, unscaled: for the scales), ``sizes`` the per-level primal sizes (for reporting the growth of the
    problem)."""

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


def flatten_player(
    scenario: Scenario,
    name: str,
    T: int,
    eps: Any,
    others: Any | None = None,
    n_others: int | None = None,
    radius: float | None = None,
    scales: Any | None = None,
    pairwise: bool = False,
    inner: str | None = None,
    width: float | None = None,
) -> FlatPlayer:
    """Flatten player ``name``'s nested lexicographic problem over horizon ``T`` (see module doc).

    ``eps`` is the (symbolic) relaxation parameter; ``others`` ``(2 * n_others, T)`` the other
    players' positions at steps ``1 .. T`` (expressions or a symbol); ``radius`` and ``width``
    [m] the collision ellipse's semi-axes (default: the scenario's ``collision_shape()``); ``scales`` ``(K,)`` the level scales ``w_k``
    (default 1); ``inner`` how the inner levels' complementarities enter the next level (see
    :data:`INNER`): ``"summed"`` (default; ``pairwise=True`` is ``"pairwise"``), ``"pairwise"``,
    ``"ks"`` (Kanzow-Schwartz), all three as inequality rows beside ``h_k >= 0`` and
    ``lam_k >= 0``; or ``"fb"``: the smoothed Fischer-Burmeister equations
    ``phi_eps(lam_k, h_k) = 0`` (rows of ``g``, see :func:`fischer_burmeister`), which imply
    ``h_k >= 0`` and ``lam_k >= 0``, so those rows are not repeated in the next level's ``h``
    (repeating them would duplicate an active row's gradient and break the constraint
    qualification that this form is meant to keep)."""
    inner = ("pairwise" if pairwise else "summed") if inner is None else inner
    if inner not in INNER:
        raise ValueError(f"inner complementarity must be one of {INNER}, got {inner!r}")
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
    z, h = traj, ca.vertcat(h_bounds, h_col)
    collision_rows = (n_bounds, n_bounds + n_col)  # where the own collision rows are in h (None: gone)
    duals, rows, sizes, levels = [], [], [], []
    f = None
    for k in range(K):
        s_k = ca.SX.sym(f"{name}_s{k}", pieces.n_residuals(k) * T)
        r_k = ca.vertcat(*pieces.residuals[k])
        z = ca.vertcat(z, s_k)
        h = ca.vertcat(h, s_k - r_k)
        levels.append(ca.sumsqr(ca.fmax(0, r_k)))  # the level's value on the trajectory
        f = scales[k] * ca.sumsqr(s_k)
        sizes.append(int(z.numel()))
        if k == K - 1:
            break
        lam = ca.SX.sym(f"{name}_lam{k}", h.numel())
        mu = ca.SX.sym(f"{name}_mu{k}", g.numel())
        lagrangian = f - ca.dot(lam, h) - ca.dot(mu, g)
        duals.append(lam)
        rows.append(h)
        if inner == "fb":
            g = ca.vertcat(g, ca.gradient(lagrangian, z), fischer_burmeister(lam, h, eps))
            h = ca.SX(0, 1)
            collision_rows = None
        else:
            g = ca.vertcat(g, ca.gradient(lagrangian, z))
            h = ca.vertcat(h, lam, relaxed_complementarity(lam, h, eps, inner))
        z = ca.vertcat(z, lam, mu)
    lo_c, hi_c = collision_rows if collision_rows is not None else (0, 0)
    keep = [r for r in range(int(h.numel())) if not lo_c <= r < hi_c]
    return FlatPlayer(name, z, f, g, h[keep], h_col,
                      ca.vertcat(*duals) if duals else ca.SX(0, 1), ca.vertcat(*rows) if rows else ca.SX(0, 1),
                      pieces.x, pieces.u, pieces.x0, n_dynamics, levels, sizes)


def relaxed_complementarity(lam: Any, h: Any, eps: Any, mode: Any = "summed") -> Any:
    """Rows ``>= 0`` relaxing ``lam * h = 0`` (with ``lam >= 0``, ``h >= 0`` kept as rows of
    their own): ``"summed"`` ``eps - sum(lam * h)`` (one row), ``"pairwise"`` (Scholtes)
    ``eps - lam_j h_j``, ``"ks"`` (Kanzow-Schwartz 2013) ``-phi_KS(lam_j, h_j; eps)`` with
    ``phi_KS(a, b; t) = (a - t)(b - t)`` if ``a + b >= 2t``, else ``-((a - t)^2 + (b - t)^2) / 2``
    (a C^1 function whose zero set is the L-shaped boundary ``{a = t, b >= t} u {b = t, a >= t}``:
    the feasible set keeps the kink of the complementarity, shifted by ``t``, instead of
    Scholtes' hyperbola). At ``eps = 0`` all three are ``-lam * h`` (summed or pair by pair).
    ``mode`` ``True``/``False`` are ``"pairwise"``/``"summed"`` (the old flag)."""
    mode = {True: "pairwise", False: "summed"}.get(mode, mode) if isinstance(mode, bool) else mode
    if mode == "summed":
        return eps - ca.sum1(lam * h)
    if mode == "pairwise":
        return eps - lam * h
    if mode == "ks":
        a, b = lam - eps, h - eps
        return -ca.if_else(a + b >= 0, a * b, -0.5 * (a * a + b * b))
    raise ValueError(f"unknown relaxation mode {mode!r}")


def fischer_burmeister(a: Any, b: Any, mu: Any) -> Any:
    """The smoothed Fischer-Burmeister function ``a + b - sqrt(a^2 + b^2 + 2 mu)`` (elementwise):
    zero iff ``a > 0, b > 0, a b = mu`` (``mu > 0``), or ``a >= 0, b >= 0, a b = 0`` (``mu = 0``).
    A floor of 1e-30 under the root keeps its derivative finite at ``a = b = mu = 0`` (there it
    is ``(1, 1)``, an element of the generalised Jacobian), at a cost of 1e-15 in the value."""
    return a + b - ca.sqrt(a * a + b * b + 2 * mu + 1e-30)


@dataclass
class Residuals:
    """The exact (``eps = 0``) KKT residuals of the game at a point, each a max-norm:
    ``stationarity`` (every level's ``grad L``, in scaled units), ``feasibility`` (dynamics,
    inequalities, including the inner levels' complementarity rows, and the multipliers' signs),
    ``complementarity`` the largest product ``lam_j h_j`` of every pair of every level and of the
    shared rows, of their non-negative parts (a negative part is a feasibility violation, counted
    there: IPOPT relaxes active rows by ~1e-8, which times a multiplier of ~100 would otherwise
    read as a complementarity gap)."""

    stationarity: float
    feasibility: float
    complementarity: float

    def converged(self, tolerance: float) -> bool:
        """All three at most ``tolerance``."""
        return max(self.stationarity, self.feasibility, self.complementarity) <= tolerance


@dataclass
class GameSolution:
    """One solve: ``X[agent]`` ``(T + 1, n)``, ``U[agent]`` ``(T, m)``, the full primal ``w``,
    IPOPT's duals, ``success``/``status``/``iterations``/``time`` [s] of the call (the solver's
    word), ``residuals`` the exact KKT residuals at ``w`` (the check that counts)."""

    X: dict[str, np.ndarray]
    U: dict[str, np.ndarray]
    w: np.ndarray
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    success: bool
    status: str
    iterations: int
    time: float
    residuals: Residuals

    @property
    def complementarity(self) -> float:
        return self.residuals.complementarity


class CoupledGame:
    """The coupled, KKT-flattened game of ordered preference of ``scenario`` over horizon
    ``T``, as one parametric NLP (see the module docstring), keeping ``radius`` [m] between
    players (default: the scenario's collision radius; ``width`` the ellipse's semi-axis across the
    road, see ``Scenario.collision_shape``), with the complementarities in
    ``formulation`` (one of :data:`FORMULATIONS`), ``lm_options`` the ``fb`` formulation's
    Levenberg-Marquardt settings (over ``_LM_OPTIONS``). Built once (``build_time`` [s]);
    :meth:`solve` solves it for the measured joint state ``x0`` ``(N, n)`` at relaxation ``eps``
    and penalty ``pi`` from a guess; :meth:`residuals` checks a point."""

    def __init__(self, scenario: Scenario, T: int, *, radius: float | None = None, width: float | None = None,
                 rho: float = 1e-4,
                 formulation: str = "penalty", options: Mapping[str, Any] | None = None,
                 lm_options: Mapping[str, Any] | None = None):
        if not isinstance(T, int) or isinstance(T, bool) or T < 1:
            raise ValueError(f"baseline horizon T must be an integer >= 1, got {T!r}")
        if formulation not in FORMULATIONS:
            raise ValueError(f"baseline formulation must be one of {FORMULATIONS}, got {formulation!r}")
        t0 = time.perf_counter()
        self.scenario, self.T, self.rho, self.formulation = scenario, T, float(rho), formulation
        # the collision ellipse's semi-axes (default: the scenario's, no margin)
        self.radius, self.width = scenario.collision_shape() if radius is None else (float(radius), width)
        self.agents = scenario.agents
        self.model = scenario.make_model()
        n, N = self.model.state_dim, len(self.agents)
        self.n, self.m, self.N = n, self.model.control_dim, N
        self.K = [scenario.player(a).preference.K for a in self.agents]
        inner = _INNER_OF[formulation]
        fb = formulation == "fb"
        self.lm_options = {**_LM_OPTIONS, **(lm_options or {})}
        eps, pi = ca.SX.sym("eps"), ca.SX.sym("pi")
        scales = ca.SX.sym("scales", sum(self.K))
        offsets = np.cumsum([0] + self.K)
        # every player's state symbols first, so that each player's collision rows can refer to
        # the others' positions: build the pieces with placeholders, then substitute
        pos = [ca.SX.sym(f"pos{i}", 2, T) for i in range(N)]
        players = []
        for i, name in enumerate(self.agents):
            others = ca.vertcat(*[pos[j] for j in range(N) if j != i]) if N > 1 else None
            players.append(flatten_player(scenario, name, T, eps, others=others, n_others=N - 1, radius=self.radius,
                                          width=self.width, scales=scales[offsets[i]:offsets[i + 1]], inner=inner))
        actual = [ca.horzcat(*[ca.vertcat(*self.model.position(p.x[t + 1])) for t in range(T)]) for p in players]
        sub_from = ca.vertcat(*[ca.vec(q) for q in pos])
        sub_to = ca.vertcat(*[ca.vec(q) for q in actual])
        shared = []
        for i in range(N):
            for j in range(i + 1, N):
                for t in range(T):
                    shared.append(-collision_residual(self.model.position(players[i].x[t + 1]),
                                                      self.model.position(players[j].x[t + 1]),
                                                      self.radius, self.width))
        h_s = ca.vertcat(*shared) if shared else ca.SX(0, 1)
        lam_s = ca.SX.sym("lam_s", h_s.numel())
        nlp = StageNLP()  # one stage: the KKT system has no stage structure
        duals, rows, stationarity, dynamics, inequalities, levels = [], [], [], [], [h_s], []
        for p in players:
            g = ca.substitute(p.g, sub_from, sub_to)
            h = ca.substitute(p.h, sub_from, sub_to)
            lam_o = ca.SX.sym(f"{p.name}_lamo", h.numel())
            mu_o = ca.SX.sym(f"{p.name}_muo", g.numel())
            lagrangian = p.f - ca.dot(lam_o, h) - ca.dot(mu_o, g) - ca.dot(lam_s, h_s)
            n_traj = (T + 1) * n + T * self.m  # z starts with the trajectory (see FlatPlayer)
            nlp.state(f"{p.name}.x", ca.vertcat(*p.x))
            nlp.state(f"{p.name}.u", ca.vertcat(*p.u))
            nlp.state(f"{p.name}.z", p.z[n_traj:])
            nlp.state(f"{p.name}.lam", lam_o, -np.inf if fb else 0.0)
            nlp.state(f"{p.name}.mu", mu_o)
            grad = ca.gradient(lagrangian, p.z)
            nlp.constraint(grad)  # stationarity
            nlp.constraint(g)
            if fb:  # every complementarity an equation: the system is square
                nlp.constraint(fischer_burmeister(lam_o, h, eps))
            else:
                nlp.constraint(h, 0.0, np.inf)
            if formulation not in ("penalty", "fb"):
                nlp.constraint(relaxed_complementarity(lam_o, h, eps, inner), 0.0, np.inf)
            duals += [p.duals, lam_o]
            rows += [ca.substitute(p.rows, sub_from, sub_to), h]
            stationarity += [grad, g[p.n_dynamics:]]
            dynamics.append(g[:p.n_dynamics])
            inequalities += [h, lam_o]
            if fb:  # the inner pairs' signs (in the other forms they are rows of h)
                inequalities += [ca.substitute(p.rows, sub_from, sub_to), p.duals]
            levels += p.levels
        if h_s.numel():
            nlp.state("shared.lam", lam_s, -np.inf if fb else 0.0)
            if fb:
                nlp.constraint(fischer_burmeister(lam_s, h_s, eps))
            else:
                nlp.constraint(h_s, 0.0, np.inf)
            if formulation not in ("penalty", "fb"):
                nlp.constraint(relaxed_complementarity(lam_s, h_s, eps, inner), 0.0, np.inf)
            duals.append(lam_s)
            rows.append(h_s)
            inequalities.append(lam_s)
        w = nlp.variables
        w_ref = ca.SX.sym("w_ref", w.numel())
        params = ca.vertcat(*[p.x0 for p in players], eps, pi, scales, w_ref)
        objective = 0.5 * self.rho * ca.sumsqr(w - w_ref)
        if formulation == "penalty":
            objective += pi * ca.dot(ca.vertcat(*duals), ca.vertcat(*rows))
        self.nlp = nlp.build("coupled_goop", "ipopt", objective, params, merge_options(_GAME_OPTIONS, options))
        if fb:  # the square system F(w; p) = 0 and its Jacobian, for the Levenberg-Marquardt solve
            self._F = self.nlp.function("F", self.nlp.g)
            self._J = self.nlp.function("J", ca.jacobian(self.nlp.g, self.nlp.w))
        self.solver, self.nw, self.ng = self.nlp.solver, self.nlp.nw, self.nlp.ng
        self._residuals = self.nlp.function(
            "residuals", ca.vertcat(*stationarity), ca.vertcat(*dynamics), ca.vertcat(*inequalities),
            ca.vertcat(*duals), ca.vertcat(*rows))
        self.dual_names = [str(d) for d in ca.vertsplit(ca.vertcat(*duals))]  # for diagnostics
        traj = ca.vertcat(*[ca.vertcat(*p.x, *p.u) for p in players])
        self._levels = ca.Function("levels", [traj], [ca.vertcat(*levels)])
        self.ix = {a: self.nlp.index[f"{a}.x"].reshape(T + 1, n) for a in self.agents}
        self.iu = {a: self.nlp.index[f"{a}.u"].reshape(T, self.m) for a in self.agents}
        self.level_sizes = {a: p.sizes for a, p in zip(self.agents, players)}
        self.build_time = time.perf_counter() - t0

    def params(self, x0: np.ndarray, eps: float, w_ref: np.ndarray, pi: float = 0.0,
               scales: np.ndarray | None = None) -> np.ndarray:
        """Pack the parameters (``scales`` ``(sum K,)``, default 1)."""
        scales = np.ones(sum(self.K)) if scales is None else np.asarray(scales, float).reshape(-1)
        return np.concatenate([np.asarray(x0, float).reshape(-1), [float(eps), float(pi)], scales,
                               np.asarray(w_ref, float)])

    def scales(self, w: np.ndarray) -> np.ndarray:
        """The level scales ``1 / max(1, f_k)`` of every player's levels at the trajectories of
        ``w`` (players in order, levels in order), as IBR scales its levels."""
        traj = np.concatenate([np.concatenate([w[self.ix[a]].ravel(), w[self.iu[a]].ravel()]) for a in self.agents])
        return 1.0 / np.maximum(1.0, np.asarray(self._levels(traj)).ravel())

    def initial_guess(self, x0: np.ndarray, U: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """A primal guess: the trajectories rolled out from ``x0`` ``(N, n)`` with controls ``U``
        (default zero), everything else (slacks, multipliers) zero."""
        w = np.zeros(self.nw)
        x0 = np.asarray(x0, float).reshape(self.N, self.n)
        for i, a in enumerate(self.agents):
            u = np.zeros((self.T, self.m)) if U is None or a not in U else np.asarray(U[a], float)
            X = [x0[i]]
            for t in range(self.T):
                X.append(np.asarray(self.model.step(X[-1], u[t]), float))
            w[self.ix[a]] = np.array(X)
            w[self.iu[a]] = u
        return w

    def trajectories(self, w: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        return ({a: w[self.ix[a]].copy() for a in self.agents}, {a: w[self.iu[a]].copy() for a in self.agents})

    def residuals(self, w: np.ndarray, x0: np.ndarray, scales: np.ndarray | None = None) -> Residuals:
        """The exact KKT residuals of the game at ``w`` (see :class:`Residuals`), with ``eps = 0``
        and the level ``scales`` the point was solved with."""
        stat, dyn, ineq, lam, h = (np.asarray(v).ravel() for v in
                                   self._residuals(w, self.params(x0, 0.0, w, 0.0, scales)))
        return Residuals(stationarity=_max_abs(stat),
                         feasibility=max(_max_abs(dyn), float(np.max(-ineq, initial=0.0))),
                         complementarity=_max_abs(np.maximum(lam, 0.0) * np.maximum(h, 0.0)))

    def solve(self, x0: np.ndarray, eps: float, w0: np.ndarray, lam_g: np.ndarray | None = None,
              lam_x: np.ndarray | None = None, *, pi: float = 0.0, scales: np.ndarray | None = None) -> GameSolution:
        """One solve at relaxation ``eps`` and penalty ``pi`` from the primal guess ``w0`` (and
        dual guesses), with level ``scales`` (default 1). The ``fb`` formulation solves its square
        system ``F(w) = 0`` at smoothing ``mu = eps`` by Levenberg-Marquardt from ``w0`` (which
        carries the multipliers: every dual is a variable) instead; ``lam_g``/``lam_x`` unused."""
        if self.formulation == "fb":
            return self._solve_lm(x0, eps, w0, scales)
        call = self.nlp.call(w0, self.params(x0, eps, w0, pi, scales), lam_g=lam_g, lam_x=lam_x)
        if call.sol is None:
            X, U = self.trajectories(w0)
            inf = Residuals(np.inf, np.inf, np.inf)
            return GameSolution(X, U, w0, None, None, False, call.status, 0, call.time, inf)
        sol, stats = call.sol, call.stats
        w = np.asarray(sol["x"]).ravel()
        X, U = self.trajectories(w)
        success = bool(stats.get("success", False)) or call.status == "Solved_To_Acceptable_Level"
        return GameSolution(X, U, w, np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel(),
                            success, call.status, int(stats.get("iter_count", 0)), call.time,
                            self.residuals(w, x0, scales))

    def _solve_lm(self, x0: np.ndarray, mu: float, w0: np.ndarray, scales: np.ndarray | None) -> GameSolution:
        """Levenberg-Marquardt on ``F(w; mu) = 0``: the step ``d`` minimises
        ``|F + J d|^2 + lambda |d|^2``, solved as the sparse system ``[[J, -I], [lambda I, J']]
        [d; r] = [-F; 0]`` (no normal equations: J's conditioning is not squared); a step is kept
        when it decreases ``|F|``. Tends to Newton's step as ``lambda -> 0``; converges where
        the solution set is not isolated (e.g. two players' copies of one active collision row)."""
        import scipy.sparse as sp
        from scipy.sparse.linalg import spsolve

        opts = self.lm_options
        p = self.params(x0, mu, w0, 0.0, scales)
        t0 = time.perf_counter()
        w = np.asarray(w0, float).copy()
        F = np.asarray(self._F(w, p)).ravel()
        norm = float(F @ F)
        lam, jacobians, status = float(opts["lambda0"]), 0, "Maximum_Iterations_Exceeded"
        n = w.size
        eye = sp.identity(n, format="csc")
        while True:
            if not np.all(np.isfinite(F)):
                status = "Invalid_Number_Detected"
                break
            if np.max(np.abs(F), initial=0.0) <= opts["tol"]:
                status = "Solve_Succeeded"
                break
            if jacobians >= opts["max_iter"]:
                break
            if opts["max_wall_time"] is not None and time.perf_counter() - t0 > opts["max_wall_time"]:
                status = "Maximum_WallTime_Exceeded"
                break
            J = _csc(self._J(w, p))
            jacobians += 1
            while lam <= opts["lambda_max"]:
                A = sp.bmat([[J, -eye], [lam * eye, J.T]], format="csc")
                step = spsolve(A, np.concatenate([-F, np.zeros(n)]))[:n]
                trial = w + step
                F_trial = np.asarray(self._F(trial, p)).ravel()
                norm_trial = float(F_trial @ F_trial)
                if np.isfinite(norm_trial) and norm_trial < norm:
                    w, F, norm = trial, F_trial, norm_trial
                    lam = max(lam * 0.1, 1e-12)
                    break
                lam *= 10.0
            else:
                status = "Search_Direction_Becomes_Too_Small"
                break
        elapsed = time.perf_counter() - t0
        X, U = self.trajectories(w)
        success = status == "Solve_Succeeded"
        return GameSolution(X, U, w, np.zeros(self.ng), np.zeros(self.nw), success, status, jacobians, elapsed,
                            self.residuals(w, x0, scales))


def _csc(matrix: Any) -> Any:
    """A CasADi sparse DM as a SciPy CSC matrix."""
    import scipy.sparse as sp

    rows, cols = matrix.shape
    colind, row = matrix.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(matrix.nonzeros(), float), row, colind), shape=(rows, cols))


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0
