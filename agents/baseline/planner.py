"""The coupled baseline as a receding-horizon agent (the paper's Algorithm 1 with the game solved
in its standard, coupled form, as the reference code solves it).

Every ``T_l`` steps (a decision stage) the joint state is measured and the coupled game's mixed
complementarity problem (:class:`~agents.baseline.kkt.CoupledGame`, built once) is solved for
*every* player of the scenario over the reference's schedule of rounds ``r = 0 .. max_rounds - 1``:
relaxation ``eps = eps0 * kappa**r`` of the inner levels' complementarity (the outer level is exact),
each round solved by semismooth Newton (:mod:`agents.baseline.mcp`) towards a natural residual of
``tol``. A round whose natural residual is at most ``solved_tol`` counts as solved (the reference:
PATH's convergence tolerance, 5e-2), and on it the reference's acceptance test is applied: the
largest inner product ``lam_k * h_k`` at ``eps = 0`` (:attr:`~agents.baseline.kkt.Residuals.inner`)
is at most ``acceptance``; the first round that passes ends the stage, which is *converged*. When
none passes, the stage executes the solved round with the smallest such value, as the reference
does, and says so in its statistics; when no round is solved it falls back to the previous plan
shifted by ``T_l``, else to braking. A solver
failure never raises out of :meth:`BaselinePlanner.plan` (the loop is
:class:`~agents.receding.RecedingHorizonPlanner`'s).

Warm starts (``warm_start``): ``"shifted"`` starts a stage from the previous stage's point (its
trajectories shifted by ``T_l`` and re-rolled from the measured state, its slacks and multipliers
kept) and each round from the last round's point (solved or not); ``"zeros"`` starts every round from the zero-control
roll-out with zero multipliers, as the reference restarts.

The baseline models every player as playing the game (agents it does not control are still solved
for, as part of the equilibrium); only the controlled agents execute its plans.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Sequence

import numpy as np

from goop_env.scenarios import Scenario

from agents.options import SLACKS, WARM_STARTS
from agents.receding import RecedingConfig, RecedingHorizonPlanner, StagePlan

__all__ = ["BaselineConfig", "BaselinePlanner", "make_baseline"]


@dataclass(frozen=True)
class BaselineConfig(RecedingConfig):
    """Baseline settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults); the reference's schedule over rounds ``r = 0 .. max_rounds - 1``: relaxation
    ``eps0 * kappa**r`` (its closed loop: 1.1, 0.5, 10 rounds); ``acceptance`` the reference's test,
    the largest inner ``lam * h`` at ``eps = 0`` (5e-2 in its closed loop); ``tol`` the natural
    residual Newton iterates towards; ``solved_tol`` the natural residual at which a round counts as
    solved (the reference: PATH's convergence tolerance); ``max_iter`` Newton iterations and ``max_wall_time``
    [s] per round (None: unlimited); ``warm_start`` ``"shifted"`` or ``"zeros"`` (see the module
    docstring); ``slacks`` and ``inner_collisions`` the formulation choices of
    :func:`agents.baseline.kkt.flatten_player` (goop's: ``"squared"``, True; the reference's:
    ``"linear"``, False); ``collision_margin`` [m] kept beyond the scenario's collision radius (the
    planner's default, so both keep the same distance)."""

    eps0: float = 1.1
    kappa: float = 0.5
    max_rounds: int = 10
    acceptance: float = 5e-2
    tol: float = 1e-8
    solved_tol: float = 5e-2
    max_iter: int = 150
    max_wall_time: float | None = 30.0
    warm_start: str = "shifted"
    slacks: str = "squared"
    inner_collisions: bool = True

    label: ClassVar[str] = "baseline config"

    def _check(self) -> None:
        for name in ("eps0", "acceptance", "tol", "solved_tol"):
            self._nonnegative(name)
        self._one_of("warm_start", WARM_STARTS)
        self._one_of("slacks", SLACKS)
        self._one_of("inner_collisions", (True, False))
        if not 0 < self.kappa < 1:
            raise ValueError(f"baseline config 'kappa' must be in (0, 1), got {self.kappa!r}")
        for name in ("max_rounds", "max_iter"):
            self._positive_int(name)
        if self.max_wall_time is not None and not (self.max_wall_time > 0):
            raise ValueError(f"baseline config 'max_wall_time' must be positive or None, got {self.max_wall_time!r}")

    @property
    def schedule(self) -> list[float]:
        """The rounds' relaxations ``eps0 * kappa**r``."""
        return [self.eps0 * self.kappa**r for r in range(self.max_rounds)]


class BaselinePlanner(RecedingHorizonPlanner):
    """Receding-horizon coupled baseline for the agents ``controlled`` of ``scenario``.

    Same interface as :class:`agents.lexibr.LexIBRPlanner` (both are
    :class:`~agents.receding.RecedingHorizonPlanner`): ``build_time`` [s] (the coupled MCP, built
    here, once), :meth:`policies`, :meth:`reset`, :meth:`plan`, :meth:`stats`, :meth:`overlays`.
    Each stage record has ``solve_time`` (the Newton solves [s]), ``iterations``, ``converged`` (the
    reference's test), ``residuals`` of the executed point at ``eps = 0`` (``stationarity``,
    ``feasibility``, ``complementarity``, ``inner``, ``exact``), ``eps``, ``rounds``, ``status``
    (``change``/``l1_next`` are None: no IBR iterations); ``stats()`` adds ``n_variables`` and
    ``level_sizes``. :attr:`history` keeps every stage's measured state and executed joint plan
    (``step``, ``x0`` ``(N, n)``, ``X``, ``U`` by agent), for checks against the sequential solution."""

    label = "baseline"

    def __init__(self, scenario: Scenario | str, controlled: Sequence[str], config: BaselineConfig = BaselineConfig(),
                 env: Any = None):
        from agents.baseline.kkt import CoupledGame  # CasADi only when a baseline is built

        super().__init__(scenario, controlled, config, env)
        self.game = CoupledGame(self.scenario, self.T, radius=self.radius, width=self.width, slacks=config.slacks,
                                inner_collisions=config.inner_collisions)
        self.build_time = self.game.build_time
        self.reset()

    def _reset_state(self) -> None:
        self._w: np.ndarray | None = None
        self.history: list[dict[str, Any]] = []

    def _extra_stats(self) -> dict[str, Any]:
        return {"n_variables": self.game.nw, "level_sizes": self.game.level_sizes}

    def _solve_stage(self, x0: np.ndarray, t: int, observed: np.ndarray) -> StagePlan:
        cfg = self.config
        rounds: list[dict[str, Any]] = []
        best, converged = None, False
        w = self.game.initial_guess(x0) if cfg.warm_start == "zeros" else self._warm_start(x0, t)
        scales = self.game.scales(w)
        for eps in cfg.schedule:
            sol = self.game.solve(x0, eps, w, scales, tol=cfg.tol, max_iter=cfg.max_iter, max_time=cfg.max_wall_time)
            res = sol.residuals
            solved = sol.residual <= cfg.solved_tol
            rounds.append({"eps": eps, "status": sol.status, "solved": solved, "residual": sol.residual,
                           "iterations": sol.iterations, "time": sol.time, **vars(res)})
            if solved and (best is None or res.inner < best.residuals.inner):
                best = sol
            if solved and res.inner <= cfg.acceptance:
                converged = True
                break
            if cfg.warm_start == "shifted" and np.all(np.isfinite(sol.w)):
                w = sol.w  # an unsolved round's last iterate is still the better start (measured)
        if best is not None:
            X, U, failed = dict(best.X), dict(best.U), []
            self._w = best.w
            notes = [] if converged else [f"all: unconverged solution (inner complementarity {best.residuals.inner:.2g}, "
                                          f"MCP residual {best.residual:.2g})"]
            self.history.append({"step": t, "x0": np.array(x0, float), "X": X, "U": U})
        else:  # every agent falls back; the base reports it for the controlled ones
            X, U, notes = {}, {}, []
            for a in self.agents:
                if a not in self.controlled:
                    X[a], U[a], _ = self._fallback(a, x0[self._index[a]], t)
            failed = list(self.controlled)
            self._w = None
        status = rounds[-1]["status"] if rounds else "not solved"
        return StagePlan(
            X=X, U=U, failed=failed, notes=notes,
            predictions={a: X[a][:, :2].tolist() for a in self.agents if a not in self.controlled},
            stats={"solve_time": float(sum(r["time"] for r in rounds)),
                   "iterations": int(sum(r["iterations"] for r in rounds)), "converged": converged,
                   "change": None, "l1_next": None, "level_times": {}, "status": {a: [status] for a in self.controlled},
                   "residuals": None if best is None else
                   {**{k: float(v) for k, v in vars(best.residuals).items()}, "exact": best.residuals.exact},
                   "eps": rounds[-1]["eps"] if rounds else None, "rounds": rounds})

    def _warm_start(self, x0: np.ndarray, t: int) -> np.ndarray:
        """The previous stage's point with its trajectories shifted to step ``t`` and re-rolled
        from ``x0``; the first stage (or after a failed one): zero controls, zero multipliers."""
        if self._w is None or self._plan_step is None:
            return self.game.initial_guess(x0)
        rolled = self.game.initial_guess(x0, {a: self._shifted(a, t) for a in self.agents})
        w = self._w.copy()
        for a in self.agents:
            w[self.game.ix[a]] = rolled[self.game.ix[a]]
            w[self.game.iu[a]] = rolled[self.game.iu[a]]
        return w


def make_baseline(env: Any, agents: Sequence[str], option: str | None = None, **options: Any) -> dict[str, Any]:
    """Policy kind ``baseline``: one coupled baseline for all ``agents`` of ``env``; keyword
    options are :class:`BaselineConfig` fields."""
    if option is not None:
        raise ValueError(f"the baseline policy takes no option, got 'baseline:{option}'")
    planner = BaselinePlanner(env.base_scenario, agents, BaselineConfig(**options), env=env)
    return planner.policies()


make_baseline.options = frozenset(f.name for f in fields(BaselineConfig))
