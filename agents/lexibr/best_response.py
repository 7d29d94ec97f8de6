"""Lexicographic best response of one player to the others' trajectories.

Levels are solved in order (level 1 = the highest priority). Level ``k``'s optimum ``y_k*`` is
recorded and every later level keeps it within a tolerance, ``l_k(z) <= y_k* + atol + rtol *
y_k*`` (inequalities: a better value of an earlier level found later is kept, not rejected).
Each level starts from the previous level's solution (and from the caller's guess at level 1,
in IBR the previous iteration or the shifted previous stage), or from a second given start (in
IBR the player's prediction for the stage) when that one keeps the earlier levels' bounds and has
the lower value at this level (:meth:`LexicographicBestResponse.respond`).

Shortcut: when the guess already satisfies every constraint and has zero violation at level
``k`` (``<= zero_tol``), ``k``'s optimum is 0 and the solve is skipped (reported as skipped).

A failure never raises: if level ``k``'s solver fails or returns an infeasible point, the best
feasible trajectory found so far (the previous level's, or the guess) is kept, reported in the
level's status, and the later levels go on from it. If no feasible trajectory exists at all
(level 1 failed and the guess is infeasible), feasibility is restored once: the player's safety
problem (least collision violation) is solved and, if its trajectory is collision-free, level 1
is solved again from it. Otherwise the remaining levels are not solved, ``feasible`` is False
and the caller falls back (``least_violation`` says whether the returned trajectory is the
safety problem's least-colliding one).

Each level's outcome is a :class:`LevelOutcome`: a :class:`LevelStatus`, the solver's own
status words and the time spent; its :attr:`~LevelOutcome.text` is the status string the
planner records (the solver's words, ``"skipped"``, ``"failed: ..."``, ``"not solved: ..."``).

Trajectories are always returned *re-rolled*: the states are recomputed from the controls with
the environment's own model (controls clipped to the bounds, speed clipped like the
environment), so a plan's predicted states are exactly what the environment will produce.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import Enum
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from goop_env.dynamics import Model
from goop_env.preferences import Context, Preference, collision_residual

from agents.nlp import NumericFunction, merge_options
from agents.lexibr.problem import FEASIBILITY_TOL, LevelProblem, LevelResult, SafetyProblem
from agents.pieces import player_pieces

__all__ = ["BestResponse", "LexicographicBestResponse", "LevelOutcome", "LevelStatus", "contingency_collision"]


def contingency_collision(model: Model, X: np.ndarray, others: np.ndarray, tail_times: np.ndarray, radius: float,
                          width: float | None, tail_others: np.ndarray | None = None) -> np.ndarray:
    """The collision residuals ``(n_others, T + len(tail_times))`` (``<= 0`` is safe) of the states
    ``X`` ``(T + 1, n)`` at steps ``1 .. T`` and of their contingency from ``X[T]``
    (``model.contingency_position`` at ``tail_times`` [s]) against the others' positions
    ``(n_others, T + len(tail_times), 2)`` [m], for the ellipse of semi-axes ``radius``, ``width``;
    the contingency only against the others ``tail_others`` (indices, None: all; ``-inf`` for the rest)."""
    T = X.shape[0] - 1
    main = collision_residual((X[None, 1:, 0], X[None, 1:, 1]), (others[:, :T, 0], others[:, :T, 1]), radius, width)
    if not len(tail_times):
        return main
    px, py = model.contingency_position(X[T], tail_times)
    tail = collision_residual((px[None], py[None]), (others[:, T:, 0], others[:, T:, 1]), radius, width)
    if tail_others is not None:
        keep = np.zeros(others.shape[0], bool)
        keep[tail_others] = True
        tail[~keep] = -np.inf
    return np.concatenate([main, tail], axis=1)


class LevelStatus(Enum):
    """What became of one level of a best response."""

    SOLVED = "solved"  # the solver converged to a feasible point, now the trajectory
    FEASIBLE_ITERATE = "feasible iterate"  # not converged, but its last point is feasible and taken
    GUESS_KEPT = "guess kept"  # a feasible point no better than the (feasible) guess: the guess is kept
    SKIPPED = "skipped"  # the guess is feasible with zero violation: not solved
    FAILED_PREVIOUS_KEPT = "failed, previous kept"  # no feasible point; the feasible guess is kept
    FAILED = "failed"  # no feasible point and no feasible guess: the solver's last point, infeasible
    NOT_RESTORED = "not restored"  # failed, and the safety problem found no collision-free trajectory
    NOT_SOLVED = "not solved"  # an earlier level found no feasible trajectory


@dataclass
class LevelOutcome:
    """One level of a best response: ``status``; ``solver_status`` the solver's own words (with
    the failed attempts when the backup solver took over); ``converged`` whether the accepted
    point is the solver's converged one; ``time`` the solver wall time [s] and ``iterations``
    (every attempt, with the restoration); ``optimum`` the recorded ``y_k*`` (None when not
    solved); ``restored`` the safety problem's status when feasibility was restored before
    this level (None otherwise); ``blocked_by`` the level (0-based) that stopped a NOT_SOLVED one."""

    status: LevelStatus
    solver_status: str = ""
    converged: bool = True
    time: float = 0.0
    iterations: int = 0
    optimum: float | None = None
    restored: str | None = None
    blocked_by: int | None = None

    @property
    def text(self) -> str:
        """The status in words, as recorded in the planner's statistics (JSON)."""
        s = self.status
        if s is LevelStatus.SKIPPED:
            words = "skipped"
        elif s in (LevelStatus.SOLVED, LevelStatus.FEASIBLE_ITERATE, LevelStatus.GUESS_KEPT):
            words = self.solver_status + ("" if self.converged else " (feasible iterate)")
            words += " (guess kept)" if s is LevelStatus.GUESS_KEPT else ""
        elif s is LevelStatus.FAILED_PREVIOUS_KEPT:
            words = f"failed: {self.solver_status} (previous kept)"
        elif s is LevelStatus.FAILED:
            words = f"failed: {self.solver_status}"
        elif s is LevelStatus.NOT_RESTORED:
            return f"failed: {self.solver_status}; not restored by the safety problem ({self.restored})"
        else:
            return f"not solved: level {(self.blocked_by or 0) + 1} infeasible"
        return words if self.restored is None else f"restored by the safety problem ({self.restored}); {words}"


@dataclass
class BestResponse:
    """One player's lexicographic best response.

    ``X`` ``(T + 1, n)`` states (``X[0]`` the measured state), ``U`` ``(T, m)`` controls;
    ``values`` per level (K entries) the violations of the returned trajectory (what the
    environment will score); ``feasible`` whether the returned trajectory satisfies every hard
    constraint (collision, bounds); ``levels`` the K :class:`LevelOutcome`; ``least_violation``:
    infeasible, and ``(X, U)`` is the safety problem's least-colliding trajectory. Derived per
    level: ``status`` (words, see :attr:`LevelOutcome.text`), ``times`` [s] (0 when skipped),
    ``iterations``, ``skipped``; ``optima`` the recorded optima ``y_k*`` of the levels solved (later
    levels keep ``values[k] <= y_k* + atol + rtol y_k*``)."""

    X: np.ndarray
    U: np.ndarray
    values: list[float]
    feasible: bool
    levels: list[LevelOutcome]
    least_violation: bool = False

    @property
    def status(self) -> list[str]:
        return [o.text for o in self.levels]

    @property
    def times(self) -> list[float]:
        return [o.time for o in self.levels]

    @property
    def iterations(self) -> list[int]:
        return [o.iterations for o in self.levels]

    @property
    def skipped(self) -> list[bool]:
        return [o.status is LevelStatus.SKIPPED for o in self.levels]

    @property
    def optima(self) -> list[float]:
        return [o.optimum for o in self.levels if o.optimum is not None]

    @property
    def solve_time(self) -> float:
        return float(sum(self.times))


class LexicographicBestResponse:
    """The K level problems of one player, built once, and the lexicographic solve over them.

    Args:
        model, ctx, preference: the player's dynamics, objective context and preference order.
        T: horizon [steps]; n_others: number of the others' tracks (a player predicted by several
            hypotheses has one track each); radius, width: the collision ellipse's semi-axes along
            and across the road [m] (width None: a disc of radius).
        tail_times: [s] after the horizon at which the plan's contingency (braking at the limit
            from ``x_T``, ``model.contingency_position``) must be clear of the others (empty: no
            contingency). It is a hard constraint beside the collisions, above every preference
            level: a plan whose contingency collides is no plan (see :mod:`agents.lexibr.problem`).
        tail_others: the others (indices) the contingency is checked against (None: all).
        restore_first: a first level whose guess is infeasible goes straight to the restoration
            (a level solved from an infeasible start mostly fails, fatrop having no restoration
            phase of its own).
        restore_iterations: the restoration's iteration cap (None: the solver's default, 200).
        restore_solver: the restoration's solver (None: ``backup_solver``, else ``solver``).
        restore_backup: a second solver for the restoration, tried only when the first one's
            least-colliding trajectory still collides (None: none).
        comfort_iterations: the iteration cap of a ``comfort`` level (the control effort, the cars'
            last level: a tie-break whose feasible iterate is accepted when it improves on its
            start; None: the solver's default).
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
        width: float | None = None,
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
        tail_times: Sequence[float] = (),
        tail_others: Sequence[int] | None = None,
        restore_first: bool = False,
        restore_iterations: int | None = None,
        comfort_iterations: int | None = None,
        restore_solver: str | None = None,
        restore_backup: str | None = None,
    ):
        t0 = time.perf_counter()
        self.model, self.preference, self.T, self.name = model, preference, T, name
        self.rtol, self.atol, self.skip_satisfied, self.zero_tol = rtol, atol, skip_satisfied, zero_tol
        self.warm_duals = warm_duals
        self.pieces = player_pieces(model, ctx, preference, T, n_others, radius, name=name, width=width,
                                    tail_times=tail_times, tail_others=tail_others)
        self.tail_times = np.asarray(self.pieces.tail_times, float)
        self.tail_others = np.asarray(self.pieces.tail_others, int)
        self._clip_bounds = ctx.clip_bounds()  # what the environment clips this player's state to
        if warm_duals and solver == "ipopt":  # IPOPT reads the given multipliers only with these
            options = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4,
                       "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6, **(options or {})}
        self.levels = [LevelProblem(self.pieces, k, solver, merge_options(
            options, _iteration_cap(solver, comfort_iterations) if objective.name == "comfort" else None), warm=True)
            for k, objective in enumerate(preference.objectives)]
        self.backup = [LevelProblem(self.pieces, k, backup_solver) for k in range(preference.K)] \
            if backup_solver is not None and backup_solver != solver else []
        self.restore_first = restore_first
        safety_solver = restore_solver or backup_solver or solver
        self.safety = SafetyProblem(self.pieces, safety_solver, _iteration_cap(safety_solver, restore_iterations)) \
            if restore and n_others else None
        self.safety_backup = SafetyProblem(self.pieces, restore_backup, _iteration_cap(restore_backup, restore_iterations)) \
            if self.safety is not None and restore_backup is not None and restore_backup != safety_solver else None
        pieces = self.pieces
        stages = [ca.vertcat(*[pieces.residuals[j][t] for j in range(preference.K)]) for t in range(T)]
        self._residual_fn = ca.Function("residuals", [ca.vertcat(*pieces.x[:T]), ca.vertcat(*pieces.u)],
                                        [ca.densify(ca.horzcat(*stages))])
        self._residuals = NumericFunction(self._residual_fn)  # no conversions: ~1 instead of ~40 µs
        self._rolled = self._rolled_residuals()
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

    def _rolled_residuals(self) -> NumericFunction | None:
        """``(x0, U) -> (X, U clipped, stage residuals)``, the roll-out of ``model.roll_out`` (the
        controls clipped, each step's bounded components clipped to the player's bounds) and the
        residuals of :meth:`evaluate` in one CasADi call (~3 instead of ~22 µs), for a model whose
        step CasADi evaluates to the same floats (``model.exact_symbolic_step``); None otherwise."""
        model, T = self.model, self.T
        low, high = (np.asarray(b, float) for b in self._clip_bounds)
        if not getattr(model, "exact_symbolic_step", False) or np.any(low > high):
            return None
        x0, U = ca.SX.sym("x0", model.state_dim), ca.SX.sym("U", model.control_dim, T)
        u_low, u_high = model.control_low, model.control_high
        x, xs, us = x0, [x0], []
        for t in range(T):
            u = ca.vertcat(*[ca.fmin(ca.fmax(U[j, t], u_low[j]), u_high[j]) for j in range(model.control_dim)])
            nxt = model.step(x, u)
            items = []
            for i in range(model.state_dim):  # clip_state: only the bounded components
                item = nxt[i]
                item = ca.fmax(item, low[i]) if low[i] > -np.inf else item
                items.append(ca.fmin(item, high[i]) if high[i] < np.inf else item)
            x = ca.vertcat(*items)
            xs.append(x)
            us.append(u)
        R = self._residual_fn(ca.vertcat(*xs[:T]), ca.vertcat(*us))
        fn = ca.Function("rolled", [x0, U], [ca.horzcat(*xs), ca.horzcat(*us), R])
        return NumericFunction(fn)

    def evaluate(self, X: np.ndarray, U: np.ndarray, others: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Numeric evaluation of a trajectory ``X`` ``(T + 1, n)``, ``U`` ``(T, m)`` against the
        others' positions ``(n_others, C, 2)`` (``C = pieces.columns``: the horizon's steps, then
        the contingency's times): the K level values (squared hinges, exactly the
        environment's), the largest hard-constraint violation (``<= 0`` is feasible: the
        collision residual ``radius^2 - d^2`` [m^2], the state bounds' excess, e.g. beyond the
        drivable area [m], and the terminal condition's; the contingency's collisions too) and the
        stage residuals ``(T, sum_k R_k)``."""
        return self._assess(X, others, self._residuals(X[:-1], U)[0].reshape(self.T, -1))

    def _assess(self, X: np.ndarray, others: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """:meth:`evaluate` from the stage residuals ``R`` ``(T, sum_k R_k)`` (CasADi's
        column-major ``(sum R, T)``) of the trajectory."""
        hinge = np.maximum(R, 0.0) ** 2
        values = np.array([hinge[:, sl].sum() for sl in self._slices])
        collision = float(self._collision(X, others).max()) if others.shape[0] else -np.inf
        excess = float(np.maximum(self.pieces.state_low - X[1:], X[1:] - self.pieces.state_high).max())
        stop = self.model.lateral_stop(X[-1])  # the terminal condition (Context.terminal_conditions)
        if stop is not None:
            low, high = self.pieces.ctx.road.lateral_limits()
            excess = max(excess, low - float(stop), float(stop) - high)
        return values, max(collision, excess), R

    def _collision(self, X: np.ndarray, others: np.ndarray) -> np.ndarray:
        """The collision residuals ``(n_others, C)`` of the states ``X`` ``(T + 1, n)`` and their
        contingency against the others' positions ``(n_others, C, 2)`` (``<= 0`` is safe;
        ``collision_residual``)."""
        return contingency_collision(self.model, X, others, self.tail_times, self.pieces.radius, self.pieces.width,
                                     self.tail_others)

    def respond(self, x0: np.ndarray, others: np.ndarray, U_guess: np.ndarray,
                X_guess: np.ndarray | None = None, start: tuple[np.ndarray, np.ndarray] | None = None
                ) -> BestResponse:
        """Best response from the measured state ``x0`` ``(n,)`` to the others' positions
        ``others`` ``(n_others, C, 2)`` [m] at steps ``1 .. T`` and the contingency's times, starting from the controls
        ``U_guess`` ``(T, m)`` (rolled out from ``x0``). ``X_guess``: their roll-out from ``x0``
        (``model.roll_out(x0, U_guess, clip bounds)``), if the caller has it: not recomputed.

        ``start``: a second starting trajectory ``(X, U)`` (rolled out from ``x0``) for the levels
        after the first, default the guess itself; in IBR the player's prediction for the stage,
        the previous stage's plan shifted. Level ``k > 1`` starts from it instead of level
        ``k - 1``'s result when it is feasible, keeps the earlier levels' bounds and has the lower
        level-``k`` value (:meth:`_better_start`): the same problem from a closer point (on
        ``overtake`` at T_l = 1, 8.9 -> 8.4 fatrop iterations per solve). It is a fixed
        trajectory for the whole stage, so an IBR iteration at its fixed point repeats itself."""
        others = np.asarray(others, float)
        current = self._plan(x0, U_guess, others, X_guess)
        if start is None or start[1] is U_guess:
            first = current
        else:
            first = self._plan(x0, start[1], others, start[0])
        outcomes: list[LevelOutcome] = []
        restorable = self.safety is not None  # feasibility is restored once at most
        for k in range(self.K):
            optima = [o.optimum for o in outcomes]
            close = bool(k) and first is not current and self._better_start(k, first, current, optima)
            if close:
                current = first
            if k == 0 and restorable and self.restore_first and not current.feasible:  # known infeasible
                outcome, solved = LevelOutcome(LevelStatus.FAILED, "infeasible start", False), current
            else:
                outcome, solved = self._solve_level(k, x0, others, current, optima, close)
            if outcome.status is LevelStatus.FAILED and restorable:  # from the guess, not the failed point
                outcome, solved = self._restore_and_resolve(k, x0, others, current, optima, outcome)
                restorable = False
            current = solved
            outcomes.append(outcome)
            if outcome.status in (LevelStatus.FAILED, LevelStatus.NOT_RESTORED):
                outcomes += [LevelOutcome(LevelStatus.NOT_SOLVED, blocked_by=k) for _ in range(k + 1, self.K)]
                break
        least_violation = any(o.status is LevelStatus.NOT_RESTORED for o in outcomes)
        return BestResponse(current.X, current.U, [float(v) for v in current.values], current.feasible, outcomes,
                            least_violation)

    def _better_start(self, k: int, candidate: _Plan, current: _Plan, optima: list[float]) -> bool:
        """Whether level ``k`` starts better from ``candidate`` than from ``current`` (the
        previous level's result): ``candidate`` is feasible, keeps every earlier level's bound
        ``y_j* + atol + rtol y_j*`` and has a lower level-``k`` value."""
        if not candidate.feasible or candidate.values[k] >= current.values[k]:
            return False
        return all(candidate.values[j] <= bound for j, bound in enumerate(self._bounds(optima)))

    def _bounds(self, optima: list[float]) -> list[float]:
        """The bounds ``y_j* + atol + rtol y_j*`` the earlier levels' optima ``optima`` put on a later level."""
        return [y + self.atol + self.rtol * y for y in optima]

    def _solve_level(self, k: int, x0: np.ndarray, others: np.ndarray, guess: _Plan, optima: list[float],
                     close: bool = False) -> tuple[LevelOutcome, _Plan]:
        """Level ``k`` from the trajectory ``guess`` under the earlier levels' optima ``optima``
        ``(k,)``: its outcome and the trajectory after it (the solution, or the guess kept, or
        the solver's last point when no feasible one exists). The first solver is tried, then
        the backup (if any) unless the first converged to a feasible point; the feasible point
        with the lowest level value is taken. ``close``: the guess is the second start, taken
        because it beat the previous level's result (see :meth:`respond`): the first solver
        starts it with the warm options (:func:`agents.nlp.warm_solver_options`)."""
        bounds = self._bounds(optima)
        guess_value = float(guess.values[k])
        if self.skip_satisfied and guess.feasible and guess_value <= self.zero_tol:
            return LevelOutcome(LevelStatus.SKIPPED, optimum=guess_value), guess
        scales = [1.0 / max(1.0, y) for y in optima] + [1.0 / max(1.0, guess_value)]
        duals = (self._duals[k] if self.warm_duals else None) or (None, None)
        elapsed, iterations, tried = 0.0, 0, []
        best: tuple[LevelResult, LevelProblem, _Plan] | None = None
        for problem in [self.levels[k]] + self.backup[k:k + 1]:
            result = problem.solve(x0, others, bounds, guess.X, guess.U, scales, *duals, residuals=guess.residuals,
                                   check=False, close=close)
            duals = (None, None)  # the backup starts without the first solver's multipliers
            elapsed, iterations = elapsed + result.time, iterations + result.iterations
            trial = self._plan(x0, result.U, others) if np.all(np.isfinite(result.U)) else None
            ok = trial is not None and trial.feasible and all(
                trial.values[j] <= bounds[j] + FEASIBILITY_TOL / scales[j] for j in range(k))
            if ok and (best is None or trial.values[k] < best[2].values[k]):
                best = (result, problem, trial)
            if ok and result.success:
                break
            tried.append(f"{problem.solver_name} {'not converged' if ok else 'failed'}: {result.status}")
        if best is None:
            self._duals[k] = None
            if guess.feasible:  # keep the best feasible trajectory so far and go on
                return LevelOutcome(LevelStatus.FAILED_PREVIOUS_KEPT, result.status, False, elapsed, iterations,
                                    guess_value), guess
            return LevelOutcome(LevelStatus.FAILED, result.status, False, elapsed, iterations), trial or guess
        result, problem, trial = best
        words = result.status
        if tried and problem is not self.levels[k]:  # solved by the backup solver
            words = "; ".join(tried) + f"; {problem.solver_name}: {result.status}"
        if result.lam_g is not None:
            self._duals[k] = (result.lam_g, result.lam_x)
        if guess.feasible and trial.values[k] > guess_value:  # the solver did not improve: keep the guess
            return LevelOutcome(LevelStatus.GUESS_KEPT, words, result.success, elapsed, iterations, guess_value), guess
        status = LevelStatus.SOLVED if result.success else LevelStatus.FEASIBLE_ITERATE
        return LevelOutcome(status, words, result.success, elapsed, iterations, float(trial.values[k])), trial

    def _restore_and_resolve(self, k: int, x0: np.ndarray, others: np.ndarray, guess: _Plan, optima: list[float],
                             failed: LevelOutcome) -> tuple[LevelOutcome, _Plan]:
        """Feasibility restoration after level ``k`` ``failed`` from the infeasible ``guess``: the
        safety problem's least-colliding trajectory and, if it is collision-free, level ``k``
        solved again from it (times and iterations of all three solves summed); otherwise the
        NOT_RESTORED outcome and the least-colliding trajectory."""
        start_collision = self._collision(guess.X, others).T
        safety = self.safety.solve(x0, others, guess.X, guess.U, start_collision)
        restored = self._plan(x0, safety.U if np.all(np.isfinite(safety.U)) else guess.U, others)
        elapsed, iterations = failed.time + safety.time, failed.iterations + safety.iterations
        if not restored.feasible and self.safety_backup is not None:  # the second solver, from the same start
            second = self.safety_backup.solve(x0, others, guess.X, guess.U, start_collision)
            elapsed, iterations = elapsed + second.time, iterations + second.iterations
            if np.all(np.isfinite(second.U)):
                again = self._plan(x0, second.U, others)
                if again.feasible:
                    safety, restored = second, again
        if not restored.feasible:
            return LevelOutcome(LevelStatus.NOT_RESTORED, failed.solver_status, False, elapsed, iterations,
                                restored=safety.status), restored
        outcome, plan = self._solve_level(k, x0, others, restored, optima)
        outcome.time, outcome.iterations = outcome.time + elapsed, outcome.iterations + iterations
        outcome.restored = safety.status
        return outcome, plan

    def _plan(self, x0: np.ndarray, U: np.ndarray, others: np.ndarray, X: np.ndarray | None = None) -> _Plan:
        """The trajectory of the controls ``U`` re-rolled from ``x0`` (``X``: that roll-out, if
        known), evaluated (see :meth:`evaluate`)."""
        if X is None and self._rolled is not None:
            X, U, R = self._rolled(x0, U)
            T, n, m = self.T, self.model.state_dim, self.model.control_dim
            values, collision, residuals = self._assess(X.reshape(T + 1, n), others, R.reshape(T, -1))
            return _Plan(X.reshape(T + 1, n), U.reshape(T, m), values, collision, residuals)
        if X is None:
            X, U = self.model.roll_out(x0, U, self._clip_bounds)
        else:
            U = self.model.clip_control(U)
        values, collision, residuals = self.evaluate(X, U, others)
        return _Plan(X, U, values, collision, residuals)


def _iteration_cap(solver: str, iterations: int | None) -> dict[str, Any] | None:
    """The solver options that cap its iterations at ``iterations`` (None: no options)."""
    if iterations is None:
        return None
    if solver == "ipopt":
        return {"ipopt.max_iter": int(iterations)}
    if solver == "fatrop":
        return {"fatrop": {"max_iter": int(iterations)}}
    return {"max_iter": int(iterations)}


@dataclass
class _Plan:
    """A re-rolled trajectory ``X`` ``(T + 1, n)``, ``U`` ``(T, m)`` with its K level ``values``,
    largest ``collision`` residual [m^2] and stage ``residuals`` ``(T, sum_k R_k)``."""

    X: np.ndarray
    U: np.ndarray
    values: np.ndarray
    collision: float
    residuals: np.ndarray

    @property
    def feasible(self) -> bool:
        """Every hard constraint holds (collision; bounds hold by the re-roll)."""
        return self.collision <= FEASIBILITY_TOL
