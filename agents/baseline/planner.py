"""The coupled KKT baseline as a receding-horizon agent (the paper's Algorithm 1 with the MCP
solved in its standard, coupled form).

Every ``T_l`` steps (a decision stage) the joint state is measured and the coupled game
(:class:`~agents.baseline.kkt.CoupledGame`, built once) is solved for *every* player of the
scenario, with the relaxation schedule of the reference code: ``eps = eps0 * kappa**r`` for
rounds ``r = 0 .. max_rounds - 1``, each round warm-started from the last successful one; the
schedule stops early once the exact complementarity residual (the largest ``lam * h``) is below
``tolerance``. A failed round ends the schedule (``stop_on_failure``, the default: on these
problems a round that fails at one ``eps`` has, in our runs, failed at every smaller one too);
with ``stop_on_failure=False`` it is skipped and the next ``eps`` starts from the last good point,
as in the reference code. The first round of a stage starts from the previous stage's solution with
the trajectories shifted by ``T_l`` (null-padded) and re-rolled from the measured state.

A stage is *converged* when a round succeeded and either met ``tolerance`` or was the last
(smallest) ``eps`` of the schedule. Otherwise the stage says so in its statistics and falls back:
to the last successful (more relaxed) round if there is one, else to the previous plan shifted by
``T_l``, else to braking. A solver failure never raises out of :meth:`BaselinePlanner.plan`
(the loop is :class:`~agents.receding.RecedingHorizonPlanner`'s).

The baseline models every player as playing the game (agents it does not control are still
solved for, as part of the equilibrium); only the controlled agents execute its plans.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Sequence

import numpy as np

from goop_env.scenarios import Scenario

from agents.receding import RecedingConfig, RecedingHorizonPlanner, StagePlan

__all__ = ["BaselineConfig", "BaselinePlanner", "make_baseline"]


@dataclass(frozen=True)
class BaselineConfig(RecedingConfig):
    """Baseline settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults); the relaxation schedule ``eps0`` (1.1, as the reference code), ``kappa`` (0.1) and
    ``max_rounds`` (6: eps down to 1.1e-5), early stop below ``tolerance`` (largest exact
    complementarity product); ``rho`` weight of the proximal term; ``collision_margin`` [m] kept
    beyond the scenario's collision radius (the planner's default, so both keep the same
    distance); ``max_iter`` IPOPT iterations per round; ``max_wall_time`` [s] per round (None:
    unlimited); ``warm_duals`` pass IPOPT's multipliers from round to round and stage to stage
    (IPOPT's ``warm_start_init_point``; off by default, as the reference restarts PATH's duals);
    ``stop_on_failure`` end a stage's schedule at the first failed round (see the module doc);
    ``solver_options`` extra CasADi/IPOPT options."""

    eps0: float = 1.1
    kappa: float = 0.1
    max_rounds: int = 6
    tolerance: float = 1e-4
    rho: float = 1e-4
    max_iter: int = 1000
    max_wall_time: float | None = None
    warm_duals: bool = False
    stop_on_failure: bool = True

    label: ClassVar[str] = "baseline config"

    def _check(self) -> None:
        for name in ("eps0", "kappa", "tolerance", "rho"):
            self._nonnegative(name)
        if not 0 < self.kappa < 1:
            raise ValueError(f"baseline config 'kappa' must be in (0, 1), got {self.kappa!r}")
        for name in ("max_rounds", "max_iter"):
            self._positive_int(name)
        if self.max_wall_time is not None and not (self.max_wall_time > 0):
            raise ValueError(f"baseline config 'max_wall_time' must be positive or None, got {self.max_wall_time!r}")

    @property
    def schedule(self) -> list[float]:
        """The relaxations ``eps0 * kappa**r``, ``r = 0 .. max_rounds - 1``."""
        return [self.eps0 * self.kappa**r for r in range(self.max_rounds)]


class BaselinePlanner(RecedingHorizonPlanner):
    """Receding-horizon coupled KKT baseline for the agents ``controlled`` of ``scenario``.

    Same interface as :class:`agents.lexibr.LexIBRPlanner` (both are
    :class:`~agents.receding.RecedingHorizonPlanner`): ``build_time`` [s] (the coupled NLP,
    built here, once), :meth:`policies`, :meth:`reset`, :meth:`plan`, :meth:`stats`,
    :meth:`overlays`. Each stage record has ``solve_time`` (sum of the IPOPT calls [s]),
    ``iterations``, ``converged``, ``complementarity``, ``eps``, ``rounds``, ``status``
    (``change``/``l1_next`` are None: no IBR iterations); ``stats()`` adds ``n_variables``,
    ``n_constraints`` and ``level_sizes``."""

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
        self.game = CoupledGame(self.scenario, self.T, radius=self.radius, rho=config.rho, options=options)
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
        schedule = cfg.schedule
        for r, eps in enumerate(schedule):
            sol = self.game.solve(x0, eps, w, *(duals or (None, None)))
            rounds.append({"eps": eps, "status": sol.status, "success": sol.success, "iterations": sol.iterations,
                           "time": sol.time, "complementarity": sol.complementarity})
            if not sol.success:
                if cfg.stop_on_failure:
                    break
                continue
            best, w = sol, sol.w
            duals = (sol.lam_g, sol.lam_x) if cfg.warm_duals else None
            if sol.complementarity <= cfg.tolerance or r == len(schedule) - 1:
                converged = True
                break
        if best is not None:
            X, U, failed = dict(best.X), dict(best.U), []
            self._w, self._duals = best.w, ((best.lam_g, best.lam_x) if best.lam_g is not None else None)
            notes = [] if converged else [f"all: relaxed solution (eps = {rounds[-1]['eps']:.3g} not solved)"]
        else:  # every agent falls back; the base reports it for the controlled ones
            X, U, notes = {}, {}, []
            for a in self.agents:
                if a not in self.controlled:
                    X[a], U[a], _ = self._fallback(a, x0[self._index[a]], t)
            failed = list(self.controlled)
            self._w, self._duals = None, None
        status = rounds[-1]["status"] if rounds else "not solved"
        return StagePlan(
            X=X, U=U, failed=failed, notes=notes,
            predictions={a: X[a][:, :2].tolist() for a in self.agents if a not in self.controlled},
            stats={"solve_time": float(sum(r["time"] for r in rounds)),
                   "iterations": int(sum(r["iterations"] for r in rounds)), "converged": converged,
                   "change": None, "l1_next": None, "level_times": {}, "status": {a: [status] for a in self.controlled},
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


def make_baseline(env: Any, agents: Sequence[str], option: str | None = None, **options: Any) -> dict[str, Any]:
    """Policy kind ``baseline``: one coupled baseline for all ``agents`` of ``env``; keyword
    options are :class:`BaselineConfig` fields."""
    if option is not None:
        raise ValueError(f"the baseline policy takes no option, got 'baseline:{option}'")
    planner = BaselinePlanner(env.base_scenario, agents, BaselineConfig(**options), env=env)
    return planner.policies()


make_baseline.options = frozenset(f.name for f in fields(BaselineConfig))
