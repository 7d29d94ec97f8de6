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

import casadi as ca
import numpy as np

from goop_env.dynamics import Model
from goop_env.preferences import Context, Preference

from agents.lexibr.problem import FEASIBILITY_TOL, LevelProblem, SafetyProblem, player_pieces

__all__ = ["BestResponse", "LexicographicBestResponse"]


@dataclass
class BestResponse:
    """One player's lexicographic best response.

    ``X`` ``(T + 1, n)`` states (``X[0]`` the measured state), ``U`` ``(T, m)`` controls;
    per level (K entries): ``values`` the violations of the returned trajectory (what the
    environment will score), ``optima`` the recorded optima ``y_k*`` (each level's value when it
    was solved; later levels keep ``values[k] <= y_k* + atol + rtol y_k*``),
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
    optima: list[float] = field(default_factory=list)
    least_violation: bool = False  # infeasible, and (X, U) is the safety problem's least-colliding trajectory

    @property
    def solve_time(self) -> float:
        return float(sum(self.times))


class LexicographicBestResponse:
    """The K level problems of one player, built once, and the lexicographic solve over them.

    Args:
        model, ctx, preference: the player's dynamics, objective context and preference order.
        T: horizon [steps]; n_others: number of other players; radius: collision radius [m].
        solver: ``"ipopt"``, ``"fatrop"`` or ``"sqp"``; options: extra CasADi/solver options.
        rtol, atol: tolerance of the earlier levels' bounds (relative, absolute [violation units]).
        skip_satisfied: skip a level whose optimum is known to be 0 (see the module docstring).
        warm_duals: pass each level's previous multipliers as the dual warm start.
        backup_solver: a second solver (e.g. ``"ipopt"`` behind ``"fatrop"``, whose missing
            restoration phase makes it fail from infeasible guesses) tried when the first
            fails at a level; its problems are built here too (build time doubles).
        restore: when level 1 finds no feasible point from an infeasible guess, solve the
            player's :class:`~agents.lexibr.problem.SafetyProblem` (least collision violation)
            and, if it is collision-free, level 1 again from it.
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
        backup_solver: str | None = None,
        restore: bool = True,
        name: str = "",
    ):
        t0 = time.perf_counter()
        self.model, self.preference, self.T, self.name = model, preference, T, name
        self.rtol, self.atol, self.skip_satisfied, self.zero_tol = rtol, atol, skip_satisfied, zero_tol
        self.warm_duals = warm_duals
        self.pieces = player_pieces(model, ctx, preference, T, n_others, radius, name=name)
        if warm_duals and solver == "ipopt":  # IPOPT reads the given multipliers only with these
            options = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4,
                       "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6, **(options or {})}
        self.levels = [LevelProblem(self.pieces, k, solver, options) for k in range(preference.K)]
        self.backup = [LevelProblem(self.pieces, k, backup_solver) for k in range(preference.K)] \
            if backup_solver is not None and backup_solver != solver else []
        self.safety = SafetyProblem(self.pieces, backup_solver or solver) if restore and n_others else None
        pieces = self.pieces
        stages = [ca.vertcat(*[pieces.residuals[j][t] for j in range(preference.K)]) for t in range(T)]
        self._residual_fn = ca.Function("residuals", [ca.vertcat(*pieces.x[:T]), ca.vertcat(*pieces.u)],
                                        [ca.horzcat(*stages)])
        offsets = np.cumsum([0] + [pieces.n_residuals(j) for j in range(preference.K)])
        self._slices = [slice(int(a), int(b)) for a, b in zip(offsets[:-1], offsets[1:])]
        self._duals: list[tuple[np.ndarray, np.ndarray] | None] = [None] * preference.K
        self.build_time = time.perf_counter() - t0

    @property
    def K(self) -> int:
        return self.preference.K

    def reset(self) -> None:
        """Forget the dual warm starts (a new episode)."""
        self._duals = [None] * self.K

    def _restore(self, x0: np.ndarray, others: np.ndarray, X: np.ndarray, U: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, str, float, int]:
        """The least-colliding trajectory from the guess (re-rolled), the solver's status, its
        time [s] and iterations."""
        d2 = np.sum((X[None, 1:, :2] - others) ** 2, axis=-1)  # (n_others, T)
        result = self.safety.solve(x0, others, X, U, (self.pieces.radius**2 - d2).T)
        if not np.all(np.isfinite(result.U)):
            return X, U, result.status, result.time, result.iterations
        Xs, Us = self.model.roll_out(x0, result.U)
        return Xs, Us, result.status, result.time, result.iterations

    def evaluate(self, X: np.ndarray, U: np.ndarray, others: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Numeric evaluation of a trajectory ``X`` ``(T + 1, n)``, ``U`` ``(T, m)`` against the
        others' positions ``(n_others, T, 2)``: the K level values (squared hinges, exactly the
        environment's), the largest collision residual ``radius^2 - d^2`` (``<= 0`` is safe)
        [m^2] and the stage residuals ``(T, sum_k R_k)``."""
        R = np.asarray(self._residual_fn(X[:-1].ravel(), U.ravel())).T
        hinge = np.maximum(R, 0.0) ** 2
        values = np.array([hinge[:, sl].sum() for sl in self._slices])
        if others.shape[0]:
            d2 = np.sum((X[None, 1:, :2] - others) ** 2, axis=-1)
            collision = float(self.pieces.radius**2 - d2.min())
        else:
            collision = -np.inf
        return values, collision, R

    def respond(self, x0: np.ndarray, others: np.ndarray, U_guess: np.ndarray) -> BestResponse:
        """Best response from the measured state ``x0`` ``(n,)`` to the others' positions
        ``others`` ``(n_others, T, 2)`` [m] at steps ``1 .. T``, starting from the controls
        ``U_guess`` ``(T, m)`` (rolled out from ``x0``)."""
        K = self.K
        others = np.asarray(others, float)
        X, U = self.model.roll_out(x0, U_guess)
        vals, collision, R = self.evaluate(X, U, others)
        status, times, iters, skipped = ["not solved"] * K, [0.0] * K, [0] * K, [False] * K
        ystar: list[float] = []
        feasible = collision <= FEASIBILITY_TOL
        k, restored = -1, ""
        while k + 1 < K:
            k += 1
            problem = self.levels[k]
            bounds = [y + self.atol + self.rtol * y for y in ystar]
            guess_feasible = feasible  # the current trajectory satisfies every constraint so far
            guess_value = float(vals[k])
            if self.skip_satisfied and guess_feasible and guess_value <= self.zero_tol:
                status[k], skipped[k] = ((restored if k == 0 else "") + "skipped"), True
                ystar.append(guess_value)
                continue
            scales = [1.0 / max(1.0, y) for y in ystar] + [1.0 / max(1.0, guess_value)]
            duals = self._duals[k] if self.warm_duals else None
            ok, tried, candidate = False, [], None
            for attempt, prob in enumerate([problem] + ([self.backup[k]] if self.backup else [])):
                result = prob.solve(x0, others, bounds, X, U, scales, *((duals or (None, None)) if attempt == 0
                                    else (None, None)), residuals=R, check=False)
                times[k] += result.time
                iters[k] += result.iterations
                ok = False
                if np.all(np.isfinite(result.U)):
                    Xr, Ur = self.model.roll_out(x0, result.U)
                    vals_r, collision_r, R_r = self.evaluate(Xr, Ur, others)
                    ok = collision_r <= FEASIBILITY_TOL and all(
                        vals_r[j] <= bounds[j] + FEASIBILITY_TOL / scales[j] for j in range(k))
                if ok and (candidate is None or vals_r[k] < candidate[4][k]):
                    candidate = (result, prob, Xr, Ur, vals_r, R_r)
                if ok and result.success:
                    break
                tried.append(f"{prob.solver_name} {'failed' if not ok else 'not converged'}: {result.status}")
            ok = candidate is not None
            if ok:
                result, prob, Xr, Ur, vals_r, R_r = candidate
                if tried and prob is not problem:  # solved by the backup solver
                    result.status = "; ".join(tried) + f"; {prob.solver_name}: {result.status}"
            if ok:
                if result.lam_g is not None:
                    self._duals[k] = (result.lam_g, result.lam_x)
                note = "" if result.success else " (feasible iterate)"
                if guess_feasible and vals_r[k] > guess_value:  # the solver did not improve: keep the guess
                    note += " (guess kept)"
                else:
                    X, U, vals, R, feasible = Xr, Ur, vals_r, R_r, True
                status[k] = (restored if k == 0 else "") + result.status + note
                ystar.append(float(vals[k]))
                continue
            self._duals[k] = None
            if guess_feasible:  # keep the best feasible trajectory so far and go on
                status[k] = f"failed: {result.status} (previous kept)"
                ystar.append(guess_value)
                continue
            # level 1 without any feasible trajectory: restore feasibility (least collision
            # violation) once and, if that is collision-free, solve level 1 again from it
            if self.safety is not None and not restored:
                Xs, Us, note, t_s, it_s = self._restore(x0, others, X, U)
                times[k] += t_s
                iters[k] += it_s
                vals_s, collision_s, R_s = self.evaluate(Xs, Us, others)
                restored = f"restored by the safety problem ({note}); "
                if collision_s <= FEASIBILITY_TOL:
                    X, U, vals, R, feasible = Xs, Us, vals_s, R_s, True
                    k -= 1  # level 1 again, from a feasible guess
                    continue
                X, U, vals = Xs, Us, vals_s  # the least-colliding trajectory found, flagged infeasible
                status[k] = f"failed: {result.status}; {restored.replace('restored', 'not restored')}"
                for j in range(k + 1, K):
                    status[j] = f"not solved: level {k + 1} infeasible"
                break
            # the solver's last point, flagged infeasible
            if np.all(np.isfinite(result.U)):
                X, U, vals = Xr, Ur, vals_r
            status[k] = f"failed: {result.status}"
            for j in range(k + 1, K):
                status[j] = f"not solved: level {k + 1} infeasible"
            break
        return BestResponse(X, U, [float(v) for v in vals], status, times, iters, bool(feasible), skipped,
                            [float(y) for y in ystar], least_violation=bool(restored) and not feasible)
