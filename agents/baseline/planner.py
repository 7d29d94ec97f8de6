"""The coupled KKT baseline as a receding-horizon agent (the paper's Algorithm 1 with the MCP
solved in its standard, coupled form).

Every ``T_l`` steps (a decision stage) the joint state is measured and the coupled game
(:class:`~agents.baseline.kkt.CoupledGame`, built once) is solved for *every* player of the
scenario over a schedule of rounds ``r = 0 .. max_rounds - 1``: relaxation
``eps = eps0 * kappa**r`` (the reference code's) and, in the penalty formulation, penalty weight
``pi = penalty0 * penalty_growth**r``, each round warm-started from the last usable one. After
every round the exact KKT residuals of the returned point are computed
(:meth:`CoupledGame.residuals`); the stage stops at the first round whose residuals are all at
most ``tolerance`` (1e-6): the stage is *converged*. The first round of a stage starts from the
previous stage's solution with the trajectories shifted by ``T_l`` (null-padded) and re-rolled
from the measured state; the level scales are set from that guess.

A stage that does not converge executes the usable round (solver success, or dynamics and
constraints within ``USABLE_FEASIBILITY``) with the smallest residual and says so in its
statistics; with no usable round it falls back to the previous plan shifted by ``T_l``, else to
braking. A solver failure never raises out of :meth:`BaselinePlanner.plan` (the loop is
:class:`~agents.receding.RecedingHorizonPlanner`'s).

The baseline models every player as playing the game (agents it does not control are still
solved for, as part of the equilibrium); only the controlled agents execute its plans.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Sequence

import numpy as np

from goop_env.scenarios import Scenario

from agents.options import FORMULATIONS
from agents.receding import RecedingConfig, RecedingHorizonPlanner, StagePlan

# a point the solver did not call a success is still executed if its dynamics and constraints
# hold to this (max-norm) while its KKT residuals do not
USABLE_FEASIBILITY = 1e-4

__all__ = ["FORMULATIONS", "BaselineConfig", "BaselinePlanner", "make_baseline"]


@dataclass(frozen=True)
class BaselineConfig(RecedingConfig):
    """Baseline settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults); ``formulation`` of the complementarities (:data:`agents.baseline.kkt.FORMULATIONS`;
    ``"penalty"``, the one that converges most often, see docs/research-history.md (Table I); ``"ks"``
    Kanzow-Schwartz and ``"fb"`` smoothed Fischer-Burmeister with ``mu = eps``, measured there,
    want longer schedules, e.g. ``eps0=1e-2, kappa=1e-2, max_rounds=6`` for ``fb``); the schedule over
    rounds ``r = 0 .. max_rounds - 1``: relaxation ``eps0 * kappa**r`` and penalty weight
    ``penalty0 * penalty_growth**r`` (the penalty formulation's); a stage stops at the first round
    whose point passes the residual check at ``tolerance`` (:meth:`CoupledGame.residuals`:
    stationarity, feasibility, complementarity, max-norms); ``rho`` weight of the proximal term;
    ``collision_margin`` [m] kept beyond the scenario's collision radius (the planner's default,
    so both keep the same distance); ``max_iter`` IPOPT iterations per round; ``max_wall_time``
    [s] per round (None: unlimited); ``warm_duals`` pass IPOPT's multipliers from round to round
    and stage to stage (IPOPT's ``warm_start_init_point``); ``stop_on_failure`` end a stage's
    schedule at the first round IPOPT reports failed; ``solver_options`` extra CasADi/IPOPT
    options."""

    formulation: str = "penalty"
    eps0: float = 1.1
    kappa: float = 0.1
    penalty0: float = 1.0
    penalty_growth: float = 10.0
    max_rounds: int = 3
    tolerance: float = 1e-6
    rho: float = 1e-4
    max_iter: int = 1000
    max_wall_time: float | None = None
    warm_duals: bool = False
    stop_on_failure: bool = False

    label: ClassVar[str] = "baseline config"

    def _check(self) -> None:
        for name in ("eps0", "kappa", "tolerance", "rho", "penalty0"):
            self._nonnegative(name)
        self._one_of("formulation", FORMULATIONS)
        if not 0 < self.kappa < 1:
            raise ValueError(f"baseline config 'kappa' must be in (0, 1), got {self.kappa!r}")
        if not self.penalty_growth >= 1:
            raise ValueError(f"baseline config 'penalty_growth' must be >= 1, got {self.penalty_growth!r}")
        for name in ("max_rounds", "max_iter"):
            self._positive_int(name)
        if self.max_wall_time is not None and not (self.max_wall_time > 0):
            raise ValueError(f"baseline config 'max_wall_time' must be positive or None, got {self.max_wall_time!r}")

    @property
    def schedule(self) -> list[tuple[float, float]]:
        """The rounds' ``(eps, pi)``: ``(eps0 * kappa**r, penalty0 * penalty_growth**r)``."""
        return [(self.eps0 * self.kappa**r, self.penalty0 * self.penalty_growth**r) for r in range(self.max_rounds)]


class BaselinePlanner(RecedingHorizonPlanner):
    """Receding-horizon coupled KKT baseline for the agents ``controlled`` of ``scenario``.

    Same interface as :class:`agents.lexibr.LexIBRPlanner` (both are
    :class:`~agents.receding.RecedingHorizonPlanner`): ``build_time`` [s] (the coupled NLP,
    built here, once), :meth:`policies`, :meth:`reset`, :meth:`plan`, :meth:`stats`,
    :meth:`overlays`. Each stage record has ``solve_time`` (sum of the IPOPT calls [s]),
    ``iterations``, ``converged`` (the residual check), ``residuals`` (``stationarity``,
    ``feasibility``, ``complementarity`` of the executed point), ``complementarity``, ``eps``,
    ``rounds``, ``status`` (``change``/``l1_next`` are None: no IBR iterations); ``stats()`` adds
    ``n_variables``, ``n_constraints`` and ``level_sizes``."""

    label = "baseline"

    def __init__(self, scenario: Scenario | str, controlled: Sequence[str], config: BaselineConfig = BaselineConfig(),
                 env: Any = None):
        from agents.baseline.kkt import CoupledGame  # CasADi only when a baseline is built

        super().__init__(scenario, controlled, config, env)
        options: dict[str, Any] = {"ipopt.max_iter": config.max_iter}
        if config.warm_duals:
            options["ipopt.warm_start_init_point"] = "yes"
        if config.max_wall_time is not None:
            options["ipopt.max_wall_time"] = float(config.max_wall_time)
        options.update(config.solver_options or {})
        self.game = CoupledGame(self.scenario, self.T, radius=self.radius, width=self.width, rho=config.rho,
                                formulation=config.formulation, options=options)
        self.build_time = self.game.build_time
        self.reset()

    def _reset_state(self) -> None:
        self._w: np.ndarray | None = None
        self._duals: tuple[np.ndarray, np.ndarray] | None = None

    def _extra_stats(self) -> dict[str, Any]:
        return {"n_variables": self.game.nw, "n_constraints": self.game.ng, "level_sizes": self.game.level_sizes}

    def _solve_stage(self, x0: np.ndarray, t: int, observed: np.ndarray) -> StagePlan:
        cfg = self.config
        rounds: list[dict[str, Any]] = []
        best, converged = None, False
        w, duals = self._warm_start(x0, t), self._duals if cfg.warm_duals else None
        scales = self.game.scales(w)
        for eps, pi in cfg.schedule:
            sol = self.game.solve(x0, eps, w, *(duals or (None, None)), pi=pi, scales=scales)
            res = sol.residuals
            rounds.append({"eps": eps, "pi": pi, "status": sol.status, "success": sol.success,
                           "iterations": sol.iterations, "time": sol.time, "stationarity": res.stationarity,
                           "feasibility": res.feasibility, "complementarity": res.complementarity})
            usable = sol.lam_g is not None and (sol.success or res.feasibility <= USABLE_FEASIBILITY)
            if usable and (best is None or _worst(res) < _worst(best.residuals)):
                best = sol
            if usable and res.converged(cfg.tolerance):
                converged = True
                break
            if not sol.success and cfg.stop_on_failure:
                break
            if usable:
                w = sol.w
                duals = (sol.lam_g, sol.lam_x) if cfg.warm_duals else None
        if best is not None:
            X, U, failed = dict(best.X), dict(best.U), []
            self._w, self._duals = best.w, (best.lam_g, best.lam_x)
            notes = [] if converged else [f"all: unconverged solution (KKT residual {_worst(best.residuals):.2g})"]
        else:  # every agent falls back; the base reports it for the controlled ones
            X, U, notes = {}, {}, []
            for a in self.agents:
                if a not in self.controlled:
                    X[a], U[a], _ = self._fallback(a, x0[self._index[a]], t)
            failed = list(self.controlled)
            self._w, self._duals = None, None
        status = rounds[-1]["status"] if rounds else "not solved"
        residuals = None if best is None else {k: float(v) for k, v in vars(best.residuals).items()}
        return StagePlan(
            X=X, U=U, failed=failed, notes=notes,
            predictions={a: X[a][:, :2].tolist() for a in self.agents if a not in self.controlled},
            stats={"solve_time": float(sum(r["time"] for r in rounds)),
                   "iterations": int(sum(r["iterations"] for r in rounds)), "converged": converged,
                   "change": None, "l1_next": None, "level_times": {}, "status": {a: [status] for a in self.controlled},
                   "residuals": residuals,
                   "complementarity": best.complementarity if best is not None else None,
                   "eps": rounds[-1]["eps"] if rounds else None, "rounds": rounds})

    def _warm_start(self, x0: np.ndarray, t: int) -> np.ndarray:
        """The previous stage's solution with its trajectories shifted to step ``t`` and re-rolled
        from ``x0``; the first stage (or after a failed one): zero controls, zero multipliers."""
        if self._w is None or self._plan_step is None:
            return self.game.initial_guess(x0)
        rolled = self.game.initial_guess(x0, {a: self._shifted(a, t) for a in self.agents})
        w = self._w.copy()
        for a in self.agents:
            w[self.game.ix[a]] = rolled[self.game.ix[a]]
            w[self.game.iu[a]] = rolled[self.game.iu[a]]
        return w


def _worst(res: Any) -> float:
    return max(res.stationarity, res.feasibility, res.complementarity)


def make_baseline(env: Any, agents: Sequence[str], option: str | None = None, **options: Any) -> dict[str, Any]:
    """Policy kind ``baseline``: one coupled baseline for all ``agents`` of ``env``; keyword
    options are :class:`BaselineConfig` fields."""
    if option is not None:
        raise ValueError(f"the baseline policy takes no option, got 'baseline:{option}'")
    planner = BaselinePlanner(env.base_scenario, agents, BaselineConfig(**options), env=env)
    return planner.policies()


make_baseline.options = frozenset(f.name for f in fields(BaselineConfig))
