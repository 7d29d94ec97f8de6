"""The receding-horizon lexicographic IBR-over-time planner (the paper's Algorithm 1).

One :class:`LexIBRPlanner` serves every agent it controls in an episode. Every ``T_l``
environment steps (a *decision stage*) it measures the joint state (exactly, from the
environment it was built with, whatever the observation type; else decoded from a ``full``
observation: :func:`goop_env.env.measured_state`), predicts every player by shift and pad, runs
IBR over time (:class:`~agents.lexibr.ibr.LexIBR`) and stores the plans; in between, each
controlled agent's policy returns its next control from the stored plan, in the environment's
action type (:func:`goop_env.actions.control_as_action`).

Agents it does not control are predicted from their observed past: their most recent observed
action (the environment's ``last_actions`` when the planner was given the environment, else
inferred from successive observations by the model, ``model.infer_control``)
shifted and padded over the whole horizon, i.e. the null action (``padding="null"``) or that
action repeated (``padding="repeat"``). They are never best-responded for.

Fallbacks (reported in the stage's ``fallbacks``): a controlled agent without a feasible
response executes the least-colliding trajectory of its safety problem (``restore``; the other
players responded to it in IBR); without one, its previous plan shifted by ``T_l`` (re-rolled
from the measured state); without a previous plan, it brakes (see
:class:`~agents.receding.RecedingHorizonPlanner`, which runs the loop).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Sequence

import numpy as np

from goop_env.scenarios import Scenario, contingency_times, hypothesis_names

from agents.lexibr.ibr import LexIBR
from agents.options import PADDINGS, SOLVERS
from agents.receding import FIRST_PREDICTIONS, RecedingConfig, RecedingHorizonPlanner, StagePlan, braking_controls

__all__ = ["PlannerConfig", "LexIBRPlanner", "make_lexibr", "FIRST_PREDICTIONS"]


@dataclass(frozen=True)
class PlannerConfig(RecedingConfig):
    """Planner settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults: ``planner.T``, or ``planner.T_mixed`` when it controls only some of the players);
    ``L`` maximum IBR iterations; ``epsilon`` convergence threshold of the change (see
    :mod:`agents.lexibr.ibr`); ``padding`` ``"null"`` or ``"repeat"``; ``order`` the
    Gauss-Seidel update order (None: the scenario's ``planner.order`` restricted to the controlled
    agents, else the controlled agents in scenario order); ``solver``
    ``"fatrop"`` (default: it exploits the stage structure and is about 3x faster than IPOPT
    here, see ``scripts/bench_planner.py``), ``"ipopt"`` or ``"sqp"``; ``solver_options`` extra CasADi options;
    ``parallel`` Jacobi updates in threads; ``extra_iteration`` one more (untimed, unexecuted)
    iteration per stage to record the L1 distance (Table I); ``rtol``/``atol`` the tolerance
    of the earlier levels' bounds; ``skip_satisfied`` skip levels whose optimum is known to be 0;
    ``warm_duals`` warm-start each level's multipliers from its previous solve;
    ``collision_margin`` [m] kept beyond the scenario's collision radius; ``backup_solver`` a
    second solver tried at a level where ``solver`` fails (e.g. ipopt behind fatrop); ``restore``
    solve a player's least-collision problem when level 1 finds no feasible point (see
    :class:`~agents.lexibr.best_response.LexicographicBestResponse`); ``first_prediction`` how a
    controlled player is predicted at the first stage, before it has a plan (see
    :data:`FIRST_PREDICTIONS`; None: the scenario's ``planner.first_prediction``); ``hypotheses``
    what the agents it does not control may do, each kept clear of (some of
    :data:`goop_env.scenarios.HYPOTHESES`, see :mod:`agents.lexibr.ibr`; None: the scenario's
    ``planner.hypotheses``); ``contingency`` the times [s] after the horizon at which
    every plan's braking contingency is checked against the agents it does not control (empty:
    none; None: the scenario's ``planner.contingency``; see :mod:`agents.lexibr.ibr`); for speed
    (see :class:`~agents.lexibr.best_response.LexicographicBestResponse`): ``restore_first`` a first
    level started infeasible goes straight to the restoration, ``restore_solver`` solves it (None:
    ``backup_solver``, else ``solver``), ``restore_backup`` a second solver tried when that
    restoration still collides, ``restore_iterations`` caps the
    restoration, ``skip_tol`` a level whose start is feasible and violates it by at most this much
    is not solved (its optimum is within the tolerance ``atol`` of it), ``comfort_iterations``
    caps a ``comfort`` level (the cars' last, a tie-break); all but ``skip_tol`` off by default,
    each for a measured reason (docs/planner-safety.md, "Speed")."""

    L: int = 1
    epsilon: float = 1e-3
    padding: str = "null"
    order: tuple[str, ...] | None = None
    solver: str = "fatrop"
    parallel: bool = False
    extra_iteration: bool = False
    rtol: float = 1e-3
    atol: float = 1e-3
    skip_satisfied: bool = True
    warm_duals: bool = False
    backup_solver: str | None = None
    restore: bool = True
    first_prediction: str | None = None
    hypotheses: tuple[str, ...] | None = None
    contingency: tuple[float, ...] | None = None
    restore_first: bool = False
    restore_iterations: int | None = None
    restore_solver: str | None = None
    restore_backup: str | None = None
    skip_tol: float = 1e-3
    comfort_iterations: int | None = None

    def _check(self) -> None:
        self._positive_int("L")
        for name in ("restore_iterations", "comfort_iterations"):
            if getattr(self, name) is not None:
                self._positive_int(name)
        for name in ("epsilon", "rtol", "atol", "skip_tol"):
            self._nonnegative(name)
        self._one_of("padding", PADDINGS)
        self._one_of("solver", SOLVERS)
        self._one_of("backup_solver", (*SOLVERS, None))
        self._one_of("restore_solver", (*SOLVERS, None))
        self._one_of("restore_backup", (*SOLVERS, None))
        self._one_of("first_prediction", (*FIRST_PREDICTIONS, None))
        if self.order is not None:
            object.__setattr__(self, "order", tuple(self.order))
        if self.hypotheses is not None:
            object.__setattr__(self, "hypotheses", hypothesis_names(f"{self.label} 'hypotheses'", self.hypotheses))
        if self.contingency is not None:
            object.__setattr__(self, "contingency", contingency_times(f"{self.label} 'contingency'", self.contingency))


class LexIBRPlanner(RecedingHorizonPlanner):
    """Receding-horizon lexicographic IBR over time for the agents ``controlled``.

    Args:
        scenario: a :class:`Scenario` or a built-in scenario name.
        controlled: the agents it plans for (all of them best-respond in IBR).
        config: a :class:`PlannerConfig`.
        env: the environment (optional): used to read the others' last actions.

    All level problems are built here, once (``build_time`` [s]). ``stats()["stages"]``: see
    :mod:`agents.lexibr`."""

    label = "planner"

    def __init__(self, scenario: Scenario | str, controlled: Sequence[str], config: PlannerConfig = PlannerConfig(),
                 env: Any = None):
        super().__init__(scenario, controlled, config, env)
        order = config.order
        if order is None and self.scenario.planner.order is not None:  # the scenario's, for the agents planned here
            order = [a for a in self.scenario.planner.order if a in self.controlled]
        self.order = list(order) if order is not None else list(self.controlled)
        self.first_prediction = config.first_prediction or self.scenario.planner.first_prediction
        self.ibr = LexIBR(
            self.scenario, self.controlled, self.T, order=self.order, parallel=config.parallel,
            solver=config.solver, options=config.solver_options, rtol=config.rtol, atol=config.atol,
            skip_satisfied=config.skip_satisfied, warm_duals=config.warm_duals,
            collision_margin=config.collision_margin, lateral_margin=config.lateral_margin,
            backup_solver=config.backup_solver, restore=config.restore,
            hypotheses=self.scenario.planner.hypotheses if config.hypotheses is None else config.hypotheses,
            tail_times=self.scenario.planner.contingency if config.contingency is None else config.contingency,
            restore_first=config.restore_first, restore_iterations=config.restore_iterations,
            restore_solver=config.restore_solver, restore_backup=config.restore_backup, zero_tol=config.skip_tol,
            comfort_iterations=config.comfort_iterations)
        self.build_time = self.ibr.build_time
        self.reset()

    @property
    def padding(self) -> str:  # type: ignore[override]
        return self.config.padding

    def close(self) -> None:
        self.ibr.close()

    def _extra_stats(self) -> dict[str, Any]:
        return {"order": list(self.order), "first_prediction": self.first_prediction}

    def _reset_state(self) -> None:
        self.ibr.reset()

    def _solve_stage(self, x0: np.ndarray, t: int, observed: np.ndarray) -> StagePlan:
        cfg = self.config
        U_pred = self._predictions(t, observed, x0)
        others = {a: observed[i] for i, a in enumerate(self.agents) if a not in self.controlled}
        result = self.ibr.solve(x0, U_pred, cfg.L, cfg.epsilon, cfg.extra_iteration, observed=others)
        X, U, notes = dict(result.X), dict(result.U), []
        for a in self.controlled:
            if not result.feasible.get(a, False):
                X[a], U[a], how = self._verified_fallback(a, x0, t, X, U, result.least_violation.get(a, False))
                notes.append(f"{a}: {how}")
        predictions = {a: result.predicted[a][:, :2].tolist() for a in self.agents}  # rolled out in IBR
        return StagePlan(
            X={a: X[a] for a in self.controlled}, U={a: U[a] for a in self.controlled}, notes=notes,
            predictions=predictions,
            stats=dict(iterations=result.iterations, converged=result.converged, change=result.change,
                       l1_next=result.l1_next, level_times=result.level_times, status=result.status,
                       values=result.values, skipped=result.skipped))

    def _verified_fallback(self, agent: str, x0: np.ndarray, t: int, X: dict, U: dict, least_violation: bool
                           ) -> tuple[np.ndarray, np.ndarray, str]:
        """What ``agent`` executes when its stage has no feasible response. The candidates, in
        order: the least-colliding trajectory of its restoration when ``least_violation`` (what its
        teammates responded to in IBR), its previous plan shifted, braking. Each is checked with its
        contingency in the environment's own collision and limit model
        (:meth:`~agents.lexibr.ibr.LexIBR.verify`) against the others' final tracks. With
        teammates, the least-colliding trajectory is kept when it is verified over the ``T_l`` steps executed
        before the next stage re-plans (they responded to it; any other choice breaks Result 1,
        docs/planner-safety.md); else the first verified candidate, else the one whose first
        violation comes latest (then the smallest). Returns ``(X, U, what was executed and how it was verified)``."""
        i, bounds = self._index[agent], self.clip_bounds[agent]
        candidates = [("least-colliding trajectory", X[agent], U[agent])] if least_violation else []
        shifted = self._shifted(agent, t)
        if shifted is not None:
            candidates.append(("shifted previous plan", *self.model.roll_out(x0[i], shifted, bounds)))
        candidates.append(("braking", *self.model.roll_out(x0[i], braking_controls(self.model, x0[i], self.T, bounds),
                                                          bounds)))
        tracks = self.ibr.others_positions(X, agent)
        checked = []
        for k, (how, Xc, Uc) in enumerate(candidates):
            first, worst = self.ibr.verify(agent, Xc, tracks)
            if first is None:
                return Xc, Uc, f"{how} (verified)"
            if least_violation and k == 0 and len(self.controlled) > 1 and first >= self.T_l:
                return Xc, Uc, f"{how} (verified for the {self.T_l} steps executed)"
            checked.append((-first, worst, how, Xc, Uc))
        _, _, how, Xc, Uc = min(checked, key=lambda c: c[:2])
        return Xc, Uc, f"{how} (not verified)"

    def _predictions(self, t: int, observed: np.ndarray, x0: np.ndarray) -> dict[str, np.ndarray]:
        """Every player's predicted controls ``(T, m)`` for the stage at step ``t``: a
        controlled agent's previous plan shifted and padded (at the first stage, with
        ``first_prediction="solo"`` and the joint state ``x0``, its solo plan); any other agent's observed last
        action (``padding="repeat"``) or the null action over the horizon."""
        out = {}
        for i, a in enumerate(self.agents):
            shifted = self._shifted(a, t)
            if shifted is not None:
                out[a] = shifted
            else:  # not controlled (or first stage)
                out[a] = np.tile(observed[i] if self.padding == "repeat" else self._null, (self.T, 1))
                if self.first_prediction == "solo" and a in self.controlled:
                    out[a] = self.ibr.solo(a, x0[i], out[a])
        return out


def make_lexibr(env: Any, agents: Sequence[str], option: str | None = None, **options: Any) -> dict[str, Any]:
    """Policy kind ``lexibr``: one planner for all ``agents`` of ``env``. ``option`` may name the
    solver (``lexibr:fatrop``); keyword options are :class:`PlannerConfig` fields."""
    if option is not None and option not in SOLVERS:
        raise ValueError(f"unknown lexibr option {option!r}; expected a solver name, one of {SOLVERS}")
    if option is not None:
        options.setdefault("solver", option)
    planner = LexIBRPlanner(env.base_scenario, agents, PlannerConfig(**options), env=env)
    return planner.policies()


make_lexibr.options = frozenset(f.name for f in fields(PlannerConfig))
