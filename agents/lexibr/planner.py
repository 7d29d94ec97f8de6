"""The receding-horizon lexicographic IBR-over-time planner (the paper's Algorithm 1).

One :class:`LexIBRPlanner` serves every agent it controls in an episode. Every ``T_l``
environment steps (a *decision stage*) it reads the joint state from an observation
(:func:`goop_env.env.joint_state`), predicts every player by shift and pad, runs IBR over time
(:class:`~agents.lexibr.ibr.LexIBR`) and stores the plans; in between, each controlled agent's
policy returns its next control from the stored plan.

Agents it does not control are predicted from their observed past: their most recent observed
action (the environment's ``last_actions`` when the planner was given the environment, else
inferred from successive observations for the double integrator, ``u = (v' - v) / dt``)
shifted and padded over the whole horizon, i.e. the null action (``padding="null"``) or that
action repeated (``padding="repeat"``). They are never best-responded for.

Fallbacks (reported in the stage's ``fallbacks``): a controlled agent without a feasible
response executes the least-colliding trajectory of its safety problem (``restore``; the other
players responded to it in IBR); without one (or when a stage raised) its previous plan
shifted by ``T_l`` (re-rolled from the measured state); without a previous plan, it brakes.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from goop_env.env import joint_state as decode_joint_state
from goop_env.scenarios import Scenario, get_scenario

from agents.receding import PlannerPolicy, braking_controls, shift_and_pad

from agents.lexibr.ibr import LexIBR
from agents.receding import PADDINGS, SOLVERS

__all__ = ["PlannerConfig", "LexIBRPlanner", "LexIBRPolicy", "make_lexibr"]


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings. ``T`` horizon and ``T_l`` turn length [steps] (None: the scenario's
    defaults); ``L`` maximum IBR iterations; ``epsilon`` convergence threshold of the change
    (see :mod:`agents.lexibr.ibr`); ``padding`` ``"null"`` or ``"repeat"``; ``order`` the
    Gauss-Seidel update order (None: the controlled agents in scenario order); ``solver``
    ``"fatrop"`` (default: it exploits the stage structure and is about 3x faster than IPOPT
    here, see ``scripts/bench_planner.py``), ``"ipopt"`` or ``"sqp"``; ``solver_options`` extra CasADi options;
    ``parallel`` Jacobi updates in threads; ``extra_iteration`` one more (untimed, unexecuted)
    iteration per stage to record the L1 distance (Table I); ``rtol``/``atol`` the tolerance
    of the earlier levels' bounds; ``skip_satisfied`` skip levels whose optimum is known to be 0;
    ``warm_duals`` warm-start each level's multipliers from its previous solve;
    ``collision_margin`` [m] kept beyond the scenario's collision radius; ``backup_solver`` a
    second solver tried at a level where ``solver`` fails (e.g. ipopt behind fatrop); ``restore``
    solve a player's least-collision problem when level 1 finds no feasible point (see
    :class:`~agents.lexibr.best_response.LexicographicBestResponse`)."""

    T: int | None = None
    T_l: int | None = None
    L: int = 1
    epsilon: float = 1e-3
    padding: str = "null"
    order: tuple[str, ...] | None = None
    solver: str = "fatrop"
    solver_options: Mapping[str, Any] | None = None
    parallel: bool = False
    extra_iteration: bool = False
    rtol: float = 1e-3
    atol: float = 1e-3
    skip_satisfied: bool = True
    warm_duals: bool = False
    collision_margin: float = 0.2
    backup_solver: str | None = None
    restore: bool = True

    def __post_init__(self) -> None:
        for name in ("T", "T_l"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ValueError(f"planner config {name!r} must be a positive integer or None, got {value!r}")
        if self.T is not None and self.T_l is not None and self.T_l > self.T:
            raise ValueError(f"planner config 'T_l' must be <= T = {self.T}, got {self.T_l!r}")
        if isinstance(self.L, bool) or not isinstance(self.L, int) or self.L < 1:
            raise ValueError(f"planner config 'L' must be a positive integer, got {self.L!r}")
        for name in ("epsilon", "rtol", "atol", "collision_margin"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                raise ValueError(f"planner config {name!r} must be a non-negative number, got {value!r}")
        if self.padding not in PADDINGS:
            raise ValueError(f"planner config 'padding' must be one of {PADDINGS}, got {self.padding!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"planner config 'solver' must be one of {SOLVERS}, got {self.solver!r}")
        if self.backup_solver is not None and self.backup_solver not in SOLVERS:
            raise ValueError(f"planner config 'backup_solver' must be one of {SOLVERS} or None, got {self.backup_solver!r}")
        if self.order is not None:
            object.__setattr__(self, "order", tuple(self.order))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["solver_options"] = dict(self.solver_options) if self.solver_options else None
        d["order"] = list(self.order) if self.order is not None else None
        return d


class LexIBRPlanner:
    """Receding-horizon lexicographic IBR over time for the agents ``controlled``.

    Args:
        scenario: a :class:`Scenario` or a built-in scenario name.
        controlled: the agents it plans for (all of them best-respond in IBR).
        config: a :class:`PlannerConfig`.
        env: the environment (optional): used to read the others' last actions.

    All level problems are built here, once (``build_time`` [s])."""

    def __init__(self, scenario: Scenario | str, controlled: Sequence[str], config: PlannerConfig = PlannerConfig(),
                 env: Any = None):
        self.scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
        self.config = config
        self.env = env
        self.agents = self.scenario.agents
        controlled = list(controlled)
        if not controlled:
            raise ValueError("the planner needs at least one controlled agent")
        for a in controlled:
            if a not in self.agents:
                raise ValueError(f"unknown agent {a!r}; scenario {self.scenario.name!r} has {self.agents}")
        self.controlled = [a for a in self.agents if a in controlled]
        self.T = config.T if config.T is not None else self.scenario.planner.T
        self.T_l = config.T_l if config.T_l is not None else min(self.scenario.planner.T_l, self.T)
        if self.T_l > self.T:
            raise ValueError(f"planner T_l = {self.T_l} must be <= T = {self.T}")
        self.ibr = LexIBR(
            self.scenario, self.controlled, self.T, order=config.order, parallel=config.parallel,
            solver=config.solver, options=config.solver_options, rtol=config.rtol, atol=config.atol,
            skip_satisfied=config.skip_satisfied, warm_duals=config.warm_duals,
            collision_margin=config.collision_margin, backup_solver=config.backup_solver, restore=config.restore)
        self.build_time = self.ibr.build_time
        self.model = self.ibr.model
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._null = np.clip(np.zeros(self.model.control_dim), self.model.control_low, self.model.control_high)
        self._policies = {a: LexIBRPolicy(self, a) for a in self.controlled}
        self.reset()

    # -- public API --------------------------------------------------------------------------

    def policies(self) -> dict[str, "LexIBRPolicy"]:
        """``{agent: Policy}`` for every controlled agent (they share this planner)."""
        return dict(self._policies)

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (the planner is deterministic; ``seed`` is unused)."""
        self._plan_X: dict[str, np.ndarray] = {}
        self._plan_U: dict[str, np.ndarray] = {}
        self._plan_step: int | None = None
        self._prev_state: np.ndarray | None = None
        self._prev_step: int | None = None
        self._stages: list[dict[str, Any]] = []
        self._overlays: dict[str, dict[str, list]] = {"plans": {}, "predictions": {}}
        self.ibr.reset()

    def plan(self, joint_state: np.ndarray, t: int, observed_actions: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Run one decision stage from the joint state ``(N, n)`` at step ``t``; store and return
        the plans ``{agent: (T + 1, n) states}`` of the controlled agents. ``observed_actions``
        ``(N, m)``: the last applied actions, to predict the agents it does not control."""
        t0, c0 = time.perf_counter(), time.process_time()
        x0 = np.asarray(joint_state, float)
        if x0.shape != (len(self.agents), self.model.state_dim) or not np.all(np.isfinite(x0)):
            raise ValueError(f"joint state must be a finite array of shape {(len(self.agents), self.model.state_dim)}, "
                             f"got {x0!r}")
        cfg = self.config
        observed = np.zeros((len(self.agents), self.model.control_dim)) if observed_actions is None else \
            np.asarray(observed_actions, float)
        U_pred = self._predictions(t, observed)
        fallbacks: list[str] = []
        stage: dict[str, Any] = {"step": int(t)}
        try:
            result = self.ibr.solve(x0, U_pred, cfg.L, cfg.epsilon, cfg.extra_iteration)
            X, U = result.X, result.U
            stage.update(iterations=result.iterations, converged=result.converged, change=result.change,
                         l1_next=result.l1_next, level_times=result.level_times, status=result.status,
                         values=result.values, skipped=result.skipped)
            failed = [a for a in self.controlled if not result.feasible.get(a, False)]
            result_least_violation = result.least_violation
        except Exception as err:  # never crash a rollout: report and fall back
            X, U = {}, {}
            stage.update(iterations=0, converged=False, change=float("inf"), l1_next=None,
                         level_times={a: [] for a in self.controlled}, status={a: [f"error: {err!r}"] for a in self.controlled},
                         values={}, skipped={})
            failed = list(self.controlled)
            result_least_violation = {}
        for a in failed:
            if a in X and result_least_violation.get(a, False):
                fallbacks.append(f"{a}: least-colliding trajectory")  # what the others responded to
                continue
            X[a], U[a], how = self._fallback(a, x0[self._index[a]], t)
            fallbacks.append(f"{a}: {how}")
        for a in self.controlled:
            self._plan_X[a], self._plan_U[a] = X[a], U[a]
        self._plan_step = int(t)
        stage["fallbacks"] = fallbacks
        stage["time"] = time.perf_counter() - t0
        stage["cpu_time"] = time.process_time() - c0  # CPU time of this process (all threads) [s]
        self._stages.append(stage)
        predictions = {a: self.model.roll_out(x0[self._index[a]], U_pred[a])[0][:, :2].tolist() for a in self.agents}
        self._overlays = {"plans": {a: X[a][:, :2].tolist() for a in self.controlled}, "predictions": predictions}
        return {a: X[a].copy() for a in self.controlled}

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        """The control of ``agent`` for the step of ``observation`` (re-plans at decision stages)."""
        if agent not in self._policies:
            raise ValueError(f"agent {agent!r} is not controlled by this planner (controlled: {self.controlled})")
        x = decode_joint_state(observation, agent, self.agents, self.model.state_dim)
        t = int(round(float(np.asarray(observation)[-1]) / self.scenario.dt))
        if self._plan_step is None or t >= self._plan_step + self.T_l or t < self._plan_step:
            self.plan(x, t, self._observed_actions(x, t))
        if self._prev_step != t:
            self._prev_state, self._prev_step = x, t
        k = t - self._plan_step
        U = self._plan_U[agent]
        if 0 <= k < U.shape[0]:
            return U[k].copy()
        return self.model.braking_control(x[self._index[agent]])

    def stats(self) -> dict[str, Any]:
        """Statistics of the episode so far (see the module docstring of ``agents.lexibr``)."""
        return {"build_time": self.build_time, "config": {**self.config.to_dict(), "T": self.T, "T_l": self.T_l},
                "controlled": list(self.controlled), "stages": list(self._stages)}

    def overlays(self) -> dict[str, dict[str, list]]:
        """``{"plans": {agent: [[x, y], ...]}, "predictions": {...}}`` of the latest stage (the
        same object until the next stage)."""
        return self._overlays

    def close(self) -> None:
        self.ibr.close()

    # -- helpers ------------------------------------------------------------------------------

    def _predictions(self, t: int, observed: np.ndarray) -> dict[str, np.ndarray]:
        """Every player's predicted controls ``(T, m)`` for the stage at step ``t``."""
        pad = self.config.padding
        out = {}
        for i, a in enumerate(self.agents):
            if a in self._plan_U and self._plan_step is not None:
                out[a] = shift_and_pad(self._plan_U[a], t - self._plan_step, pad, self._null)
            else:  # not controlled (or first stage): the observed last action, padded over the horizon
                out[a] = np.tile(observed[i] if pad == "repeat" else self._null, (self.T, 1))
        return out

    def _observed_actions(self, x: np.ndarray, t: int) -> np.ndarray:
        """The last applied actions ``(N, m)``: the environment's ``last_actions`` when it is at
        step ``t``, else inferred from the previous observation (double integrator), else zeros."""
        env = self.env
        if env is not None and getattr(env, "t", None) == t and hasattr(env, "last_actions"):
            return np.asarray(env.last_actions, float).copy()
        m = self.model.control_dim
        if self._prev_state is not None and self._prev_step == t - 1 and self.model.name == "double_integrator":
            return (x[:, 2:4] - self._prev_state[:, 2:4]) / self.model.dt
        return np.zeros((len(self.agents), m))

    def _fallback(self, agent: str, x0: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray, str]:
        if agent in self._plan_U and self._plan_step is not None:
            U = shift_and_pad(self._plan_U[agent], t - self._plan_step, self.config.padding, self._null)
            X, U = self.model.roll_out(x0, U)
            return X, U, "shifted previous plan"
        X, U = self.model.roll_out(x0, braking_controls(self.model, x0, self.T))
        return X, U, "braking"


class LexIBRPolicy(PlannerPolicy):
    """The ``Policy`` of one agent controlled by a planner; all of its policies share its plans."""


def make_lexibr(env: Any, agents: Sequence[str], option: str | None = None, *, T: int | None = None,
                T_l: int | None = None, L: int | None = None, epsilon: float | None = None,
                padding: str | None = None, solver: str | None = None, **ignored: Any) -> dict[str, LexIBRPolicy]:
    """Policy kind ``lexibr``: one planner for all ``agents`` of ``env``. ``option`` may name the
    solver (``lexibr:fatrop``); None values and options that are not the planner's are ignored."""
    if option is not None and option not in SOLVERS:
        raise ValueError(f"unknown lexibr option {option!r}; expected a solver name, one of {SOLVERS}")
    given = {"T": T, "T_l": T_l, "L": L, "epsilon": epsilon, "padding": padding, "solver": solver or option}
    fields = set(PlannerConfig.__dataclass_fields__)
    extra = {k: v for k, v in ignored.items() if k in fields and k not in given}
    config = PlannerConfig(**{k: v for k, v in {**given, **extra}.items() if v is not None})
    planner = LexIBRPlanner(env.base_scenario, agents, config, env=env)
    return planner.policies()
