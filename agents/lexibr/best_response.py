"""Lexicographic best response of one player to the others' trajectories.

Levels are solved in order (level 1 = the highest priority). Level ``k``'s optimum ``y_k*`` is
recorded and every later level keeps it within a tolerance, ``l_k(z) <= y_k* + atol + rtol *
y_k*`` (inequalities: a better value of an earlier level found later is kept, not rejected).
Each level starts from the previous level's solution (and from the caller's guess at level 1,
in IBR the previous iteration or the shifted previous stage).

Shortcut: when the guess already satisfies every constraint and has zero violation at level
``k`` (``<= zero_tol``), ``k``'s optimum is 0 and the solve is skipped (reported as skipped).

A failure never raises: if level ``k``'s solver fails or returns an infeasible point, the best
feasible trajectory found so far (the previous level's, or the guess) is kept, reported in the
level's status, and the later levels go on from it. If no feasible trajectory exists at all
(level 1 failed and the guess is infeasible), the remaining levels are not solved, ``feasible``
is False and the caller falls back.

Trajectories are always returned *re-rolled*: the states are recomputed from the controls with
the environment's own model (controls clipped to the bounds, speed clipped like the
environment), so a plan's predicted states are exactly what the environment will produce.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from goop_env.dynamics import Model
from goop_env.preferences import Context, Preference

from agents.lexibr.problem import FEASIBILITY_TOL, LevelProblem, player_pieces

__all__ = ["BestResponse", "LexicographicBestResponse", "roll_out"]


@dataclass
class BestResponse:
    """One player's lexicographic best response.

    ``X`` ``(T + 1, n)`` states (``X[0]`` the measured state), ``U`` ``(T, m)`` controls;
    per level (K entries): ``values`` the violation ``y_k*`` of the returned trajectory,
    ``status`` (the solver's status, ``"skipped"`` or ``"not solved: ..."``), ``times`` the
    solver wall time [s] (0 when skipped), ``iterations``; ``feasible`` whether the returned
    trajectory satisfies every hard constraint (collision, bounds)."""

    X: np.ndarray
    U: np.ndarray
    values: list[float]
    status: list[str]
    times: list[float]
    iterations: list[int]
    feasible: bool
    skipped: list[bool] = field(default_factory=list)

    @property
    def solve_time(self) -> float:
        return float(sum(self.times))


def roll_out(model: Model, x0: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States ``(T + 1, n)`` reached from ``x0`` ``(n,)`` under controls ``U`` ``(T, m)`` clipped
    to the model's bounds (also returned), exactly as the environment steps (speed clipped)."""
    U = np.clip(np.asarray(U, float), model.control_low, model.control_high)
    X = np.empty((U.shape[0] + 1, model.state_dim))
    X[0] = x0
    bounds = model.speed_bounds
    for t in range(U.shape[0]):
        x = np.asarray(model.step(X[t], U[t]), float)
        if bounds is not None:
            x[3] = min(max(x[3], bounds[0]), bounds[1])
        X[t + 1] = x
    return X, U


class LexicographicBestResponse:
    """The K level problems of one player, built once, and the lexicographic solve over them.

    Args:
        model, ctx, preference: the player's dynamics, objective context and preference order.
        T: horizon [steps]; n_others: number of other players; radius: collision radius [m].
        solver: ``"ipopt"``, ``"fatrop"`` or ``"sqp"``; options: extra CasADi/solver options.
        rtol, atol: tolerance of the earlier levels' bounds (relative, absolute [violation units]).
        skip_satisfied: skip a level whose optimum is known to be 0 (see the module docstring).
        warm_duals: pass each level's previous multipliers as the dual warm start.
    """

    def __init__(
        self,
        model: Model,
        ctx: Context,
        preference: Preference,
        T: int,
        n_others: int,
        radius: float,
        *,
        solver: str = "ipopt",
        options: Mapping[str, Any] | None = None,
        rtol: float = 1e-3,
        atol: float = 1e-3,
        skip_satisfied: bool = True,
        zero_tol: float = 1e-10,
        warm_duals: bool = False,
        name: str = "",
    ):
        t0 = time.perf_counter()
        self.model, self.preference, self.T, self.name = model, preference, T, name
        self.rtol, self.atol, self.skip_satisfied, self.zero_tol = rtol, atol, skip_satisfied, zero_tol
        self.warm_duals = warm_duals
        self.pieces = player_pieces(model, ctx, preference, T, n_others, radius, name=name)
        self.levels = [LevelProblem(self.pieces, k, solver, options) for k in range(preference.K)]
        self._duals: list[tuple[np.ndarray, np.ndarray] | None] = [None] * preference.K
        self.build_time = time.perf_counter() - t0

    @property
    def K(self) -> int:
        return self.preference.K

    def reset(self) -> None:
        """Forget the dual warm starts (a new episode)."""
        self._duals = [None] * self.K

    def respond(self, x0: np.ndarray, others: np.ndarray, U_guess: np.ndarray) -> BestResponse:
        """Best response from the measured state ``x0`` ``(n,)`` to the others' positions
        ``others`` ``(n_others, T, 2)`` [m] at steps ``1 .. T``, starting from the controls
        ``U_guess`` ``(T, m)`` (rolled out from ``x0``)."""
        K = self.K
        X, U = roll_out(self.model, x0, U_guess)
        values, status, times, iters, skipped = [np.nan] * K, ["not solved"] * K, [0.0] * K, [0] * K, [False] * K
        ystar: list[float] = []
        feasible = None  # unknown until level 1 is checked or solved
        for k, problem in enumerate(self.levels):
            bounds = [y + self.atol + self.rtol * y for y in ystar]
            ones = problem.params(x0, others, np.ones(k + 1))
            w_guess = problem.pack(X, U, ones)
            guess_value = problem.level_value(w_guess, ones)
            scales = [1.0 / max(1.0, y) for y in ystar] + [1.0 / max(1.0, guess_value)]
            p = problem.params(x0, others, scales)
            ubg = problem._ubg.copy()
            ubg[problem.ub_rows] = np.asarray(scales[:k]) * np.asarray(bounds)
            guess_feasible = problem.infeasibility(problem.pack(X, U, p), p, ubg) <= FEASIBILITY_TOL
            if k == 0:
                feasible = guess_feasible
            if self.skip_satisfied and guess_feasible and guess_value <= self.zero_tol:
                values[k], status[k], skipped[k] = guess_value, "skipped", True
                ystar.append(guess_value)
                continue
            duals = self._duals[k] if self.warm_duals else None
            result = problem.solve(x0, others, bounds, X, U, scales, *(duals or (None, None)))
            times[k], iters[k] = result.time, result.iterations
            Xr, Ur = roll_out(self.model, x0, result.U) if np.all(np.isfinite(result.U)) else (X, U)
            value = problem.level_value(problem.pack(Xr, Ur, p), p)
            if result.infeasibility <= FEASIBILITY_TOL:
                if result.lam_g is not None:
                    self._duals[k] = (result.lam_g, result.lam_x)
                note = "" if result.success else " (feasible iterate)"
                if guess_feasible and value > guess_value:  # the solver did not improve: keep the guess
                    value, note = guess_value, note + " (guess kept)"
                else:
                    X, U, feasible = Xr, Ur, True
                values[k], status[k] = value, result.status + note
                ystar.append(value)
                continue
            self._duals[k] = None
            if guess_feasible:  # keep the best feasible trajectory so far and go on
                values[k], status[k] = guess_value, f"failed: {result.status} (previous kept)"
                ystar.append(guess_value)
                continue
            # level 1 without any feasible trajectory: the solver's last point, flagged infeasible
            X, U = Xr, Ur
            status[k] = f"failed: {result.status}"
            for j in range(k, K):
                pj = self.levels[j].params(x0, others, np.ones(j + 1))
                values[j] = self.levels[j].level_value(self.levels[j].pack(X, U, pj), pj)
                if j > k:
                    status[j] = f"not solved: level {k + 1} infeasible"
            break
        return BestResponse(X, U, [float(v) for v in values], status, times, iters, bool(feasible), skipped)
