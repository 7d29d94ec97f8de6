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
``T_l``, else to braking. A solver failure never raises out of :meth:`BaselinePlanner.plan`.

The baseline models every player as playing the game (agents it does not control are still
solved for, as part of the equilibrium); only the controlled agents execute its plans.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from goop_env.env import joint_state as decode_joint_state
from goop_env.scenarios import Scenario, get_scenario

from agents.receding import PlannerPolicy, braking_controls, shift_and_pad

__all__ = ["BaselineConfig", "BaselinePlanner", "BaselinePolicy", "make_baseline"]


@dataclass(frozen=True)
class BaselineConfig:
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

    T: int | None = None
    T_l: int | None = None
    eps0: float = 1.1
    kappa: float = 0.1
    max_rounds: int = 6
    tolerance: float = 1e-4
    rho: float = 1e-4
    collision_margin: float = 0.2
    max_iter: int = 1000
    max_wall_time: float | None = None
    warm_duals: bool = False
    stop_on_failure: bool = True
    solver_options: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        for name in ("T", "T_l"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ValueError(f"baseline config {name!r} must be a positive integer or None, got {value!r}")
        if self.T is not None and self.T_l is not None and self.T_l > self.T:
            raise ValueError(f"baseline config 'T_l' must be <= T = {self.T}, got {self.T_l!r}")
        for name in ("eps0", "kappa", "tolerance", "rho", "collision_margin"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                raise ValueError(f"baseline config {name!r} must be a non-negative number, got {value!r}")
        if not 0 < self.kappa < 1:
            raise ValueError(f"baseline config 'kappa' must be in (0, 1), got {self.kappa!r}")
        for name in ("max_rounds", "max_iter"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"baseline config {name!r} must be a positive integer, got {value!r}")
        if self.max_wall_time is not None and not (self.max_wall_time > 0):
            raise ValueError(f"baseline config 'max_wall_time' must be positive or None, got {self.max_wall_time!r}")

    @property
    def schedule(self) -> list[float]:
        """The relaxations ``eps0 * kappa**r``, ``r = 0 .. max_rounds - 1``."""
        return [self.eps0 * self.kappa**r for r in range(self.max_rounds)]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["solver_options"] = dict(self.solver_options) if self.solver_options else None
        return d


class BaselinePlanner:
    """Receding-horizon coupled KKT baseline for the agents ``controlled`` of ``scenario``.

    Same interface as :class:`agents.lexibr.LexIBRPlanner`: ``build_time`` [s] (the coupled NLP,
    built here, once), :meth:`policies`, :meth:`reset`, :meth:`plan`, :meth:`stats`,
    :meth:`overlays`."""

    def __init__(self, scenario: Scenario | str, controlled: Sequence[str], config: BaselineConfig = BaselineConfig(),
                 env: Any = None):
        from agents.baseline.kkt import CoupledGame  # CasADi only when a baseline is built

        self.scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
        self.config, self.env = config, env
        self.agents = self.scenario.agents
        controlled = list(controlled)
        if not controlled:
            raise ValueError("the baseline needs at least one controlled agent")
        for a in controlled:
            if a not in self.agents:
                raise ValueError(f"unknown agent {a!r}; scenario {self.scenario.name!r} has {self.agents}")
        self.controlled = [a for a in self.agents if a in controlled]
        self.T = config.T if config.T is not None else self.scenario.planner.T
        self.T_l = config.T_l if config.T_l is not None else min(self.scenario.planner.T_l, self.T)
        if self.T_l > self.T:
            raise ValueError(f"baseline T_l = {self.T_l} must be <= T = {self.T}")
        options: dict[str, Any] = {"ipopt.max_iter": config.max_iter}
        if config.warm_duals:
            options["ipopt.warm_start_init_point"] = "yes"
        if config.max_wall_time is not None:
            options["ipopt.max_wall_time"] = float(config.max_wall_time)
        options.update(config.solver_options or {})
        self.game = CoupledGame(self.scenario, self.T, radius=self.scenario.collision_radius + config.collision_margin,
                                rho=config.rho, options=options)
        self.build_time = self.game.build_time
        self.model = self.game.model
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._policies = {a: BaselinePolicy(self, a) for a in self.controlled}
        self.reset()

    # -- public API --------------------------------------------------------------------------

    def policies(self) -> dict[str, "BaselinePolicy"]:
        return dict(self._policies)

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (deterministic; ``seed`` is unused)."""
        self._plan_U: dict[str, np.ndarray] = {}
        self._all_U: dict[str, np.ndarray] = {}
        self._plan_step: int | None = None
        self._w: np.ndarray | None = None
        self._duals: tuple[np.ndarray, np.ndarray] | None = None
        self._stages: list[dict[str, Any]] = []
        self._overlays: dict[str, dict[str, list]] = {"plans": {}, "predictions": {}}

    def plan(self, joint_state: np.ndarray, t: int) -> dict[str, np.ndarray]:
        """Run one decision stage from the joint state ``(N, n)`` at step ``t``; store and return
        the plans ``{agent: (T + 1, n) states}`` of the controlled agents."""
        t0 = time.perf_counter()
        x0 = np.asarray(joint_state, float)
        if x0.shape != (len(self.agents), self.model.state_dim) or not np.all(np.isfinite(x0)):
            raise ValueError(f"joint state must be a finite array of shape {(len(self.agents), self.model.state_dim)}, "
                             f"got {x0!r}")
        cfg = self.config
        rounds: list[dict[str, Any]] = []
        best = None
        converged = False
        try:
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
        except Exception as err:  # never crash a rollout: report and fall back
            rounds.append({"eps": None, "status": f"error: {err!r}", "success": False, "iterations": 0,
                           "time": 0.0, "complementarity": None})
        fallbacks: list[str] = []
        if best is not None:
            X = {a: best.X[a] for a in self.agents}
            U = {a: best.U[a] for a in self.agents}
            self._w, self._duals = best.w, ((best.lam_g, best.lam_x) if best.lam_g is not None else None)
            if not converged:
                fallbacks.append(f"all: relaxed solution (eps = {rounds[-1]['eps']:.3g} not solved)")
        else:
            X, U = {}, {}
            for a in self.agents:
                X[a], U[a], how = self._fallback(a, x0[self._index[a]], t)
                if a in self.controlled:
                    fallbacks.append(f"{a}: {how}")
            self._w, self._duals = None, None
        for a in self.controlled:
            self._plan_U[a] = U[a]
        self._all_U = U
        self._plan_step = int(t)
        status = rounds[-1]["status"] if rounds else "not solved"
        self._stages.append({
            "step": int(t), "time": time.perf_counter() - t0,
            "solve_time": float(sum(r["time"] for r in rounds)),
            "iterations": int(sum(r["iterations"] for r in rounds)), "converged": converged,
            "change": None, "l1_next": None, "level_times": {}, "status": {a: [status] for a in self.controlled},
            "complementarity": best.complementarity if best is not None else None,
            "eps": rounds[-1]["eps"] if rounds else None, "rounds": rounds, "fallbacks": fallbacks,
        })
        self._overlays = {"plans": {a: X[a][:, :2].tolist() for a in self.controlled},
                          "predictions": {a: X[a][:, :2].tolist() for a in self.agents if a not in self.controlled}}
        return {a: X[a].copy() for a in self.controlled}

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        """The control of ``agent`` for the step of ``observation`` (re-plans at decision stages)."""
        if agent not in self._policies:
            raise ValueError(f"agent {agent!r} is not controlled by this baseline (controlled: {self.controlled})")
        x = decode_joint_state(observation, agent, self.agents, self.model.state_dim)
        t = int(round(float(np.asarray(observation)[-1]) / self.scenario.dt))
        if self._plan_step is None or t >= self._plan_step + self.T_l or t < self._plan_step:
            self.plan(x, t)
        k = t - self._plan_step
        U = self._plan_U[agent]
        if 0 <= k < U.shape[0]:
            return U[k].copy()
        return self.model.braking_control(x[self._index[agent]])

    def stats(self) -> dict[str, Any]:
        """``{"build_time", "config", "controlled", "level_sizes", "stages": [...]}``; each stage has
        ``step``, ``time`` (wall time of the stage [s]), ``solve_time`` (sum of the IPOPT calls),
        ``iterations``, ``converged``, ``complementarity``, ``eps``, ``rounds``, ``status``,
        ``fallbacks`` (``change``/``l1_next`` are None: no IBR iterations)."""
        return {"build_time": self.build_time, "config": {**self.config.to_dict(), "T": self.T, "T_l": self.T_l},
                "controlled": list(self.controlled), "n_variables": self.game.nw, "n_constraints": self.game.ng,
                "level_sizes": self.game.level_sizes, "stages": list(self._stages)}

    def overlays(self) -> dict[str, dict[str, list]]:
        return self._overlays

    # -- helpers ------------------------------------------------------------------------------

    def _warm_start(self, x0: np.ndarray, t: int) -> np.ndarray:
        """The previous stage's solution with its trajectories shifted to step ``t`` and re-rolled
        from ``x0``; the first stage: zero controls, zero multipliers."""
        if self._w is None or self._plan_step is None:
            return self.game.initial_guess(x0)
        shifted = {a: shift_and_pad(self._all_U[a], t - self._plan_step, "null") for a in self.agents}
        rolled = self.game.initial_guess(x0, shifted)
        w = self._w.copy()
        for a in self.agents:
            w[self.game.ix[a]] = rolled[self.game.ix[a]]
            w[self.game.iu[a]] = rolled[self.game.iu[a]]
        return w

    def _fallback(self, agent: str, x0: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray, str]:
        if self._plan_step is not None and agent in self._all_U:
            U = shift_and_pad(self._all_U[agent], t - self._plan_step, "null")
            X, U = self.model.roll_out(x0, U)
            return X, U, "shifted previous plan"
        X, U = self.model.roll_out(x0, braking_controls(self.model, x0, self.T))
        return X, U, "braking"


class BaselinePolicy(PlannerPolicy):
    """The ``Policy`` of one agent controlled by a baseline; all of its policies share its plans."""


def make_baseline(env: Any, agents: Sequence[str], option: str | None = None, *, T: int | None = None,
                  T_l: int | None = None, **ignored: Any) -> dict[str, BaselinePolicy]:
    """Policy kind ``baseline``: one coupled baseline for all ``agents`` of ``env``. ``T``/``T_l``
    and any :class:`BaselineConfig` field may be given; None values and options that are not the
    baseline's (``L``, ``epsilon``, ``padding``, ...) are ignored."""
    if option is not None:
        raise ValueError(f"the baseline policy takes no option, got 'baseline:{option}'")
    fields = set(BaselineConfig.__dataclass_fields__)
    given = {"T": T, "T_l": T_l, **{k: v for k, v in ignored.items() if k in fields}}
    config = BaselineConfig(**{k: v for k, v in given.items() if v is not None})
    planner = BaselinePlanner(env.base_scenario, agents, config, env=env)
    return planner.policies()
