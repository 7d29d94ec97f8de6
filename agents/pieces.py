"""The symbolic pieces of one player's trajectory problem over a horizon ``T`` (CasADi SX), what
both planners build their problems from: the lexicographic level problems
(:mod:`agents.lexibr.problem`) and the coupled baseline (:mod:`agents.baseline.kkt`), which can
pass its own symbols for the others' positions.

A player's trajectory is the states ``x_0 .. x_T`` (``x_0`` pinned to the measured state) and the
controls ``u_0 .. u_{T-1}``; stage ``t`` is scored on the state it reaches,
``x_{t+1} = f(x_t, u_t)``, and the control ``u_t`` it applies, exactly as the environment scores a
step (:mod:`goop_env.preferences`). :func:`player_pieces` writes the dynamics defects, the
collision residuals against the other players' positions and every level's stage residuals with
the scenario's own model, road and objectives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import casadi as ca
import numpy as np

from goop_env.dynamics import Model
from goop_env.preferences import Context, Preference, collision_residual

__all__ = ["PlayerPieces", "player_pieces", "LIMIT_MARGIN"]

# [m] the planner keeps inside the drivable area's hard limits, ten times the level problems'
# FEASIBILITY_TOL: the environment tests the limits exactly, so a plan on a limit within the
# solver's tolerances (1e-8 m beyond it, say) would be a crash
LIMIT_MARGIN = 1e-3


@dataclass
class PlayerPieces:
    """The symbolic trajectory problem of one player over ``T`` steps (CasADi SX).

    Attributes:
        x: ``T + 1`` state columns ``(n, 1)``; ``x[0]`` is the initial state.
        u: ``T`` control columns ``(m, 1)``.
        x0: parameter ``(n, 1)``: the measured initial state.
        others: ``(2 * n_others, T + len(tail_times))``: column ``t < T`` holds the others'
            positions at step ``t + 1`` as ``[px_1, py_1, px_2, py_2, ...]`` [m], column ``T + k``
            their positions ``tail_times[k]`` after step ``T`` (a parameter unless given).
        next_states: ``T`` columns ``f(x_t, u_t)`` (the state reached by stage ``t``).
        defects: ``T`` columns ``x_{t+1} - f(x_t, u_t)`` (zero on a dynamically feasible trajectory).
        collision: ``T`` columns ``(n_others, 1)``: ``radius^2 - |p(f(x_t,u_t)) - q_{t+1}|^2``
            (``<= 0`` is safe).
        residuals: ``residuals[k][t]``: column ``(R_k, 1)`` of level ``k``'s residuals at stage
            ``t``, evaluated at ``(f(x_t, u_t), u_t)`` (``<= 0`` is satisfied).
        tail_times: [s] after the horizon at which the contingency is checked (empty: none).
        tail: column ``(len(tail_others) * len(tail_times), 1)`` (time-major): the collision
            residuals of the contingency from ``f(x_{T-1}, u_{T-1}) = x_T``
            (``model.contingency_position``) against the tail positions of the others
            ``tail_others`` (indices; ``<= 0`` is safe).
        state_low, state_high: ``(n,)`` the player's hard state bounds (``ctx.state_bounds()``).
    """

    model: Model
    ctx: Context
    preference: Preference
    T: int
    n_others: int
    radius: float
    width: float | None
    x: list[Any]
    u: list[Any]
    x0: Any
    others: Any
    next_states: list[Any]
    defects: list[Any]
    collision: list[Any]
    residuals: list[list[Any]]
    state_low: np.ndarray
    state_high: np.ndarray
    tail_times: tuple[float, ...] = ()
    tail: Any = None
    tail_others: tuple[int, ...] = ()

    @property
    def columns(self) -> int:
        """Columns of ``others``: the horizon's steps and the contingency's times."""
        return self.T + len(self.tail_times)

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
    width: float | None = None,
    tail_times: Sequence[float] = (),
    tail_others: Sequence[int] | None = None,
) -> PlayerPieces:
    """Symbolic pieces of one player's problem (see :class:`PlayerPieces`).

    ``radius`` and ``width`` [m] are the semi-axes (along and across the road) of the collision
    ellipse the player keeps every other player's centre out of (a disc when ``width`` is None,
    see :func:`goop_env.preferences.collision_residual`); ``others``
    (``(2 * n_others, T + len(tail_times))`` SX) replaces the others' position parameter, e.g. by
    another player's own position expressions in a coupled formulation. ``tail_times`` [s]: when
    the contingency (``model.contingency_position`` from ``x_T``) is checked against the others'
    positions then (see :class:`PlayerPieces`), against the others ``tail_others`` (indices; None:
    all of them)."""
    if T < 1:
        raise ValueError(f"horizon T must be >= 1, got {T!r}")
    n, m = model.state_dim, model.control_dim
    x = [ca.SX.sym(f"{name}x{t}", n) for t in range(T + 1)]
    u = [ca.SX.sym(f"{name}u{t}", m) for t in range(T)]
    x0 = ca.SX.sym(f"{name}x0p", n)
    tail_times = tuple(float(t) for t in tail_times)
    if others is None:
        others = ca.SX.sym(f"{name}others", 2 * n_others, T + len(tail_times))
    # one stage written once with the scenario's model and objectives, as CasADi Functions, then
    # applied to every stage's symbols (one call per stage instead of one per operation: fast builds).
    # The collision and level residuals are functions of the next state: the stage's step
    # f(x_t, u_t) is written once and shared by them and the defect (calling them on (x_t, u_t)
    # would inline a copy of the step into each; 10-20 % more instructions in the solver's functions)
    xs, us, qs, xns = ca.SX.sym("x", n), ca.SX.sym("u", m), ca.SX.sym("q", 2 * n_others), ca.SX.sym("xn", n)
    step_fn = ca.Function("step", [xs, us], [model.step(xs, us)])
    p_s = model.position(xns)
    col_s = [collision_residual(p_s, (qs[2 * j], qs[2 * j + 1]), radius, width) for j in range(n_others)]
    col_fn = ca.Function("collision", [xns, qs], [ca.vertcat(*col_s) if col_s else ca.SX(0, 1)])
    res_fns = [ca.Function(f"res{k}", [xns, us], [ca.vertcat(*objective.residuals(ctx, xns, us))])
               for k, objective in enumerate(preference.objectives)]
    next_states, defects, collision = [], [], []
    residuals: list[list[Any]] = [[] for _ in preference.objectives]
    for t in range(T):
        xn = step_fn(x[t], u[t])
        next_states.append(xn)
        defects.append(x[t + 1] - xn)
        collision.append(col_fn(xn, others[:, t]) if n_others else ca.SX(0, 1))
        for k, fn in enumerate(res_fns):
            residuals[k].append(fn(xn, u[t]))
    state_low, state_high = ctx.state_bounds(LIMIT_MARGIN)
    tail = None
    tail_others = tuple(range(n_others)) if tail_others is None else tuple(tail_others)
    if not tail_others:
        tail_times = ()
    if tail_times:
        xT = next_states[T - 1]
        rows = []
        for k, t in enumerate(tail_times):
            p = model.contingency_position(xT, t)
            rows += [collision_residual(p, (others[2 * j, T + k], others[2 * j + 1, T + k]), radius, width)
                     for j in tail_others]
        tail = ca.vertcat(*rows)
    return PlayerPieces(model, ctx, preference, T, n_others, float(radius), None if width is None else float(width),
                        x, u, x0, others,
                        next_states, defects, collision, residuals, state_low, state_high, tail_times, tail,
                        tail_others if tail_times else ())
