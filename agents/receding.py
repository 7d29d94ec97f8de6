"""The receding-horizon pieces both planners (lexicographic IBR and the coupled baseline) share.

Light on purpose (numpy only): the CLI reads :data:`SOLVERS` and :data:`PADDINGS` from here
without loading CasADi.

- :data:`SOLVERS`, :data:`PADDINGS`: the NLP solvers a planner's problems can use and the ways a
  shifted plan is padded (defined in :mod:`agents.options`);
- :func:`shift_and_pad`: the previous stage's controls shifted by the steps since and padded;
- :func:`braking_controls`: the last-resort fallback, slowing down as hard as the model allows;
- :class:`PlannerPolicy`: the ``Policy`` of one agent of a planner that serves several agents;
- :class:`RecedingConfig`, :class:`RecedingHorizonPlanner`, :class:`StagePlan`: the settings and
  the loop both planners share (validation, ``act``, re-planning every ``T_l`` steps, fallbacks,
  statistics); a planner supplies only its stage solve and its own state.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from goop_env.actions import control_as_action
from goop_env.env import measured_state
from goop_env.scenarios import FIRST_PREDICTIONS  # how a planned player is predicted at the first stage

from agents.options import PADDINGS, SOLVERS

__all__ = ["SOLVERS", "PADDINGS", "FIRST_PREDICTIONS", "shift_and_pad", "braking_controls", "PlannerPolicy", "RecedingConfig",
           "RecedingHorizonPlanner", "StagePlan"]


def shift_and_pad(U: np.ndarray, shift: int, padding: str, null_action: np.ndarray | None = None) -> np.ndarray:
    """Controls ``U`` ``(T, m)`` shifted by ``shift`` steps (``U[shift:]``) and padded back to
    ``T`` rows with the null action (``padding="null"``; zeros unless ``null_action`` is given)
    or the last action ``U[-1]`` (``padding="repeat"``)."""
    U = np.asarray(U, float)
    if U.ndim != 2 or U.shape[0] < 1:
        raise ValueError(f"controls to shift must have shape (T, m) with T >= 1, got {U.shape}")
    if padding not in PADDINGS:
        raise ValueError(f"padding must be one of {PADDINGS}, got {padding!r}")
    if not (isinstance(shift, (int, np.integer)) and shift >= 0):
        raise ValueError(f"shift must be a non-negative integer, got {shift!r}")
    T, m = U.shape
    pad_row = U[-1] if padding == "repeat" else (np.zeros(m) if null_action is None else np.asarray(null_action, float))
    kept = U[min(shift, T):]
    return np.vstack([kept, np.tile(pad_row, (T - kept.shape[0], 1))])


def braking_controls(model: Any, x0: np.ndarray, T: int, bounds: tuple[np.ndarray, np.ndarray] | None = None
                     ) -> np.ndarray:
    """``T`` braking controls ``(T, m)`` from the state ``x0`` (``model.braking_control`` of the
    state each previous one reaches, clipped to ``bounds``, see ``model.clip_state``)."""
    U = np.empty((T, model.control_dim))
    x = np.asarray(x0, float)
    for k in range(T):
        U[k] = model.braking_control(x)
        x = model.clip_state(np.asarray(model.step(x, U[k]), float), bounds)
    return U


class PlannerPolicy:
    """The ``Policy`` of one controlled agent; all of a planner's policies share its plans.

    ``planner`` provides ``reset(seed)``, ``act(agent, observation)``, ``stats()`` and
    ``overlays()``."""

    def __init__(self, planner: Any, agent: str):
        self.planner, self.agent = planner, agent

    def reset(self, seed: int | None = None) -> None:
        self.planner.reset(seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        return self.planner.act(self.agent, observation)

    def stats(self) -> dict[str, Any]:
        return self.planner.stats()

    def overlays(self) -> dict[str, dict[str, list]]:
        return self.planner.overlays()


# -- the planner base --------------------------------------------------------------------------


@dataclass(frozen=True)
class RecedingConfig:
    """Settings every receding-horizon planner has: horizon ``T`` and turn length ``T_l``
    [steps] (None: the scenario's defaults; ``planner.T_mixed``, if set, when it controls only
    some of the players), ``collision_margin`` and ``lateral_margin`` [m] kept
    beyond the scenario's collision ellipse along and across the road (so a plan on the
    constraint's boundary is no collision for the environment; ``lateral_margin`` None: the same
    as along) and ``solver_options`` (extra CasADi options). Subclasses add their own fields
    and checks (``_check``); ``to_dict`` is JSON-serialisable."""

    T: int | None = None
    T_l: int | None = None
    collision_margin: float = 0.2
    lateral_margin: float | None = None
    solver_options: Mapping[str, Any] | None = None

    label: ClassVar[str] = "planner config"  # how errors name the config

    def __post_init__(self) -> None:
        for name in ("T", "T_l"):
            self._positive_int(name, optional=True)
        if self.T is not None and self.T_l is not None and self.T_l > self.T:
            raise ValueError(f"{self.label} 'T_l' must be <= T = {self.T}, got {self.T_l!r}")
        self._nonnegative("collision_margin")
        if self.lateral_margin is not None:
            self._nonnegative("lateral_margin")
        self._check()

    def _check(self) -> None:
        """The subclass's own checks (``ValueError`` naming the field and the value)."""

    def _positive_int(self, name: str, optional: bool = False) -> None:
        value = getattr(self, name)
        if optional and value is None:
            return
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{self.label} {name!r} must be a positive integer{' or None' if optional else ''}, "
                             f"got {value!r}")

    def _nonnegative(self, name: str) -> None:
        value = getattr(self, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise ValueError(f"{self.label} {name!r} must be a non-negative number, got {value!r}")

    def _one_of(self, name: str, choices: Sequence[Any]) -> None:
        value = getattr(self, name)
        if value not in choices:
            raise ValueError(f"{self.label} {name!r} must be one of {tuple(choices)}, got {value!r}")

    def _one_of_each(self, name: str, value: Any, choices: Sequence[Any]) -> None:
        if value not in choices:
            raise ValueError(f"{self.label} {name!r} entries must be among {tuple(choices)}, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["solver_options"] = dict(self.solver_options) if self.solver_options else None
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclass
class StagePlan:
    """What a planner's stage solve returns: ``X[agent]`` ``(T + 1, n)`` and ``U[agent]``
    ``(T, m)`` for every agent it solved for (at least those that need no fallback), ``failed``
    the controlled agents without a usable plan (the base falls back for them), ``notes`` extra
    fallback lines (e.g. ``"all: relaxed solution"``), ``predictions`` ``{agent: (T + 1, 2)}``
    positions to draw dashed, and ``stats`` the planner's own entries of the stage record."""

    X: dict[str, np.ndarray]
    U: dict[str, np.ndarray]
    failed: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    predictions: dict[str, list] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)


class RecedingHorizonPlanner:
    """The receding-horizon loop (the paper's Algorithm 1) for the agents ``controlled`` of
    ``scenario``: every ``T_l`` steps :meth:`plan` measures the joint state, calls the
    subclass's :meth:`_solve_stage` and stores the plans; in between, :meth:`act` returns each
    controlled agent's next control from its stored plan.

    A subclass builds its problems (once) in its ``__init__`` after calling this one, sets
    ``build_time`` [s], and supplies ``_solve_stage`` (and, if it keeps state across stages,
    ``_reset_state``). Fallbacks, applied here to the agents a stage solve reports as failed:
    the agent's previous plan shifted to the current step (padded with ``padding``, re-rolled
    from the measured state), else braking. A solver failure is reported by the solve and
    falls back; any other exception (a bug) propagates.

    ``stats()["stages"]``: one record per decision stage with ``step``, ``time`` (wall time of
    the whole stage [s]), ``cpu_time`` [s] (this process, all threads), ``fallbacks``
    (``"agent: what it executed"``) and the subclass's entries.
    """

    config: RecedingConfig
    build_time: float = 0.0

    def __init__(self, scenario: Any, controlled: Sequence[str], config: RecedingConfig, env: Any = None):
        if isinstance(scenario, str):
            from goop_env.scenarios import get_scenario

            scenario = get_scenario(scenario)
        self.scenario, self.config, self.env = scenario, config, env
        self.agents = list(scenario.agents)
        controlled = list(controlled)
        if not controlled:
            raise ValueError(f"the {self.label} needs at least one controlled agent")
        for a in controlled:
            if a not in self.agents:
                raise ValueError(f"unknown agent {a!r}; scenario {scenario.name!r} has {self.agents}")
        self.controlled = [a for a in self.agents if a in controlled]
        mixed = scenario.planner.T_mixed is not None and len(self.controlled) < len(self.agents)
        self.T = config.T if config.T is not None else scenario.planner.T_mixed if mixed else scenario.planner.T
        self.T_l = config.T_l if config.T_l is not None else min(scenario.planner.T_l, self.T)
        if self.T_l > self.T:
            raise ValueError(f"{self.label} T_l = {self.T_l} must be <= T = {self.T}")
        self.model = scenario.make_model()
        self.clip_bounds = {a: ctx.clip_bounds() for a, ctx in scenario.contexts(self.model).items()}
        self.radius, self.width = scenario.collision_shape(config.collision_margin, config.lateral_margin)
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._null = self.model.clip_control(np.zeros(self.model.control_dim))
        self._policies = {a: PlannerPolicy(self, a) for a in self.controlled}

    label = "planner"  # how errors name the planner
    padding = "null"  # how a previous plan is padded when it is shifted (fallback, warm start)

    # -- public API --------------------------------------------------------------------------

    def policies(self) -> dict[str, PlannerPolicy]:
        """``{agent: Policy}`` for every controlled agent (they share this planner)."""
        return dict(self._policies)

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (the planners are deterministic; ``seed`` is unused)."""
        self._plan_X: dict[str, np.ndarray] = {}
        self._plan_U: dict[str, np.ndarray] = {}  # every agent the last stage solved for
        self._plan_step: int | None = None
        self._prev_state: np.ndarray | None = None
        self._prev_step: int | None = None
        self._stages: list[dict[str, Any]] = []
        self._overlays: dict[str, dict[str, list]] = {"plans": {}, "predictions": {}}
        self._reset_state()

    def plan(self, joint_state: np.ndarray, t: int, observed_actions: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Run one decision stage from the joint state ``(N, n)`` at step ``t``; store and return
        the plans ``{agent: (T + 1, n) states}`` of the controlled agents. ``observed_actions``
        ``(N, m)``: the last applied actions (to predict agents the planner does not control)."""
        t0, c0 = time.perf_counter(), time.process_time()
        x0 = np.asarray(joint_state, float)
        shape = (len(self.agents), self.model.state_dim)
        if x0.shape != shape or not np.all(np.isfinite(x0)):
            raise ValueError(f"joint state must be a finite array of shape {shape}, got {x0!r}")
        observed = np.zeros((len(self.agents), self.model.control_dim)) if observed_actions is None else \
            np.asarray(observed_actions, float)
        result = self._solve_stage(x0, int(t), observed)
        X, U, fallbacks = dict(result.X), dict(result.U), list(result.notes)
        for a in result.failed:
            X[a], U[a], how = self._fallback(a, x0[self._index[a]], int(t))
            fallbacks.append(f"{a}: {how}")
        self._plan_X, self._plan_U, self._plan_step = X, U, int(t)
        stage = {"step": int(t), **result.stats, "fallbacks": fallbacks, "time": time.perf_counter() - t0,
                 "cpu_time": time.process_time() - c0}
        self._stages.append(stage)
        self._overlays = {"plans": {a: X[a][:, :2].tolist() for a in self.controlled},
                          "predictions": result.predictions}
        return {a: X[a].copy() for a in self.controlled}

    def act(self, agent: str, observation: np.ndarray) -> Any:
        """The action of ``agent`` for the step of ``observation`` (re-plans at decision stages).

        The game is one of complete information: with the environment it was built with
        (``env``) the planner reads the exact joint state and step from it, whatever the
        observation type; without one it decodes a ``full`` observation
        (:func:`goop_env.env.measured_state`). The plan's control is returned in the
        environment's action type (``env.action_type.from_control``: itself for continuous
        actions, mapped to ``[-1, 1]`` for unit actions, the nearest meta-action for discrete
        ones, which is lossy), in control units without an environment."""
        if agent not in self._policies:
            raise ValueError(f"agent {agent!r} is not controlled by this {self.label} (controlled: {self.controlled})")
        x, t = measured_state(self.env, observation, agent, self.agents, self.model.state_dim, self.scenario.dt)
        if self._plan_step is None or t >= self._plan_step + self.T_l or t < self._plan_step:
            self.plan(x, t, self._observed_actions(x, t))
        if self._prev_step != t:
            self._prev_state, self._prev_step = x, t
        k = t - self._plan_step
        U = self._plan_U[agent]
        u = U[k].copy() if 0 <= k < U.shape[0] else self.model.braking_control(x[self._index[agent]])
        return control_as_action(self.env, agent, u)

    def stats(self) -> dict[str, Any]:
        """``build_time`` [s], ``config`` (with the resolved ``T`` and ``T_l``), ``controlled``,
        ``stages`` (see the class docstring) and the subclass's :meth:`_extra_stats`."""
        return {"build_time": self.build_time, "config": {**self.config.to_dict(), "T": self.T, "T_l": self.T_l},
                "controlled": list(self.controlled), **self._extra_stats(), "stages": list(self._stages)}

    def last_plan(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The latest stage's plans of every agent it solved for: states ``(T + 1, n)`` and controls
        ``(T, m)`` by agent (copies)."""
        return ({a: X.copy() for a, X in self._plan_X.items()}, {a: U.copy() for a, U in self._plan_U.items()})

    def overlays(self) -> dict[str, dict[str, list]]:
        """``{"plans": {agent: [[x, y], ...]}, "predictions": {...}}`` of the latest stage (the
        same object until the next stage)."""
        return self._overlays

    def close(self) -> None:
        """Release resources (threads); the planner is not used afterwards."""

    # -- what a subclass supplies ------------------------------------------------------------

    def _solve_stage(self, x0: np.ndarray, t: int, observed: np.ndarray) -> StagePlan:
        raise NotImplementedError

    def _reset_state(self) -> None:
        """Forget the subclass's state of the previous episode."""

    def _extra_stats(self) -> dict[str, Any]:
        return {}

    # -- helpers -----------------------------------------------------------------------------

    def _shifted(self, agent: str, t: int) -> np.ndarray | None:
        """The previous stage's controls of ``agent`` shifted to step ``t`` (None if there are none)."""
        if self._plan_step is None or agent not in self._plan_U:
            return None
        return shift_and_pad(self._plan_U[agent], t - self._plan_step, self.padding, self._null)

    def _fallback(self, agent: str, x0: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray, str]:
        shifted, bounds = self._shifted(agent, t), self.clip_bounds[agent]
        if shifted is not None:
            X, U = self.model.roll_out(x0, shifted, bounds)
            return X, U, "shifted previous plan"
        X, U = self.model.roll_out(x0, braking_controls(self.model, x0, self.T, bounds), bounds)
        return X, U, "braking"

    def _observed_actions(self, x: np.ndarray, t: int) -> np.ndarray:
        """The last applied actions ``(N, m)``: the environment's ``last_actions`` when it is at
        step ``t``, else inferred from the previous observation by the model, else zeros."""
        env = self.env
        if env is not None and getattr(env, "t", None) == t and hasattr(env, "last_actions"):
            return np.asarray(env.last_actions, float).copy()
        if self._prev_state is not None and self._prev_step == t - 1:
            return np.array([self.model.infer_control(p, q) for p, q in zip(self._prev_state, x)])
        return np.zeros((len(self.agents), self.model.control_dim))
