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

from goop_env.scenarios import Scenario

from agents.lexibr.ibr import LexIBR
from agents.receding import FIRST_PREDICTIONS, PADDINGS, SOLVERS, RecedingConfig, RecedingHorizonPlanner, StagePlan

__all__ = ["PlannerConfig", "LexIBRPlanner", "make_lexibr", "FIRST_PREDICTIONS"]


@dataclass(frozen=True)
class PlannerConfig(RecedingConfig):
    """Planner settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults); ``L`` maximum IBR iterations; ``epsilon`` convergence threshold of the change
    (see :mod:`agents.lexibr.ibr`); ``padding`` ``"null"`` or ``"repeat"``; ``order`` the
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
    :data:`FIRST_PREDICTIONS`; None: the scenario's ``planner.first_prediction``)."""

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

    def _check(self) -> None:
        self._positive_int("L")
        for name in ("epsilon", "rtol", "atol"):
            self._nonnegative(name)
        self._one_of("padding", PADDINGS)
        self._one_of("solver", SOLVERS)
        self._one_of("backup_solver", (*SOLVERS, None))
        self._one_of("first_prediction", (*FIRST_PREDICTIONS, None))
        if self.order is not None:
            object.__setattr__(self, "order", tuple(self.order))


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
            collision_margin=config.collision_margin, backup_solver=config.backup_solver, restore=config.restore)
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
        result = self.ibr.solve(x0, U_pred, cfg.L, cfg.epsilon, cfg.extra_iteration)
        failed, notes = [], []
        for a in self.controlled:
            if result.feasible.get(a, False):
                continue
            if result.least_violation.get(a, False):
                notes.append(f"{a}: least-colliding trajectory")  # what the others responded to
            else:
                failed.append(a)
        planned = [a for a in self.controlled if a not in failed]
        predictions = {a: result.predicted[a][:, :2].tolist() for a in self.agents}  # rolled out in IBR
        return StagePlan(
            X={a: result.X[a] for a in planned}, U={a: result.U[a] for a in planned}, failed=failed, notes=notes,
            predictions=predictions,
            stats=dict(iterations=result.iterations, converged=result.converged, change=result.change,
                       l1_next=result.l1_next, level_times=result.level_times, status=result.status,
                       values=result.values, skipped=result.skipped))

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
