"""The paper's efficiency study (Table I): the coupled KKT baseline against lexicographic IBR over
time with ``L`` iterations, on ``overtake-k2`` (K = 2) and ``overtake`` (K = 3), over Monte Carlo
variations of the initial states.

A *run* is one closed-loop episode of ``T_g`` steps of one method on one variation, with the
same horizon ``T``, turn length ``T_l`` and game length ``T_g`` for every method. Variation ``v``
is ``Scenario.sample(numpy.random.default_rng([seed, v]))``, the same for every method and both K.
Per run (one row of ``results.csv``):

- ``compile_time`` [s]: building the method's NLPs (the baseline's one coupled NLP; all of IBR's
  (player, level) NLPs), once per run, not part of the solve time;
- ``solve_time`` [s]: the sum over the run's decision stages of the wall time spent inside the
  NLP solver calls (the baseline: every IPOPT call of the relaxation schedule; IBR: every level
  solve of the ``L`` executed iterations), i.e. the time to solve one receding-horizon game;
  ``stage_time_mean``/``stage_time_max`` [s] the same per decision stage; ``wall_time`` [s] the
  whole episode including building and (for IBR) the untimed extra iteration;
- ``l1``: the paper's quality measure, the L1 distance between the solution at iteration ``L``
  and at ``L + 1``: at each decision stage one more IBR iteration is run (untimed, not executed)
  and ``l1_next = |z_L - z_{L+1}|_1 / len(z)`` over the joint trajectory ``z`` (states and
  controls of all players over the horizon), i.e. the mean absolute difference per entry; ``l1``
  is its mean over the run's decision stages, ``l1_median`` its median. Empty for the baseline
  ("--" in the table);
- ``collision`` (any collision in the episode), ``goals_reached`` (number of players within
  their goal tolerance at some step), ``ambulance_progress`` [m] (distance the ambulance came
  closer to its goal), ``overtook`` (the ambulance ends the game ahead of every car, along the
  road), ``converged_stages``/``n_stages`` and ``fallbacks`` (the number of decision stages that
  fell back: the baseline to an unconverged solution, shifted plan or braking);
- the baseline's convergence (:mod:`agents.baseline.planner`): ``converged_stages`` counts the
  stages that pass the reference's test (the largest inner ``lam * h`` at ``eps = 0`` at most
  5e-2 on a solved round); beside it, checked from each executed point at ``eps = 0``
  (:meth:`agents.baseline.kkt.CoupledGame.residuals`): ``stationarity_max``, ``feasibility_max``,
  ``complementarity_max`` and ``inner_max`` the largest over the run's stages, ``stage_residuals``
  the exact residual (the largest of the first three) per stage (``;``-separated, ``inf`` where a
  stage had no solution), ``exact_stages`` the stages whose exact residual is at most 1e-6;
  ``lex_gap_1`` .. ``lex_gap_3``: the lexicographic gap against the sequential solution, per level
  ``k``: each player's level value in the baseline's plan minus its value in the sequential
  lexicographic best response (:class:`agents.lexibr.best_response.LexicographicBestResponse`,
  tolerance 1e-6) to the others' baseline plans from the same state, relative
  (``/ max(1, |sequential|)``), the mean over stages and players (negative: the baseline is better
  at that level, which a lexicographic optimum allows only after a worse higher level);
  ``ibr_distance``: ``|z_base - z_IBR|_1 / len(z)`` against IBR over time with ``L = 20`` solved
  from each stage's state (a fresh planner), the mean over stages.

IBR runs use ``epsilon = 0`` (always exactly ``L`` iterations, as in the paper, where the time
grows in proportion to ``L``) and by default ``skip_tol = 0`` (every level is solved: the closed-loop default
skips a level its start meets within 1e-3, which keeps the iterates ~4e-3 apart at K = 2, see
docs/table1.md). ``results.csv`` is appended to as each run finishes, and a study
resumes: rows already present (keyed by K, method, L, variation) are not run again.
``table1.md`` and ``table1.png`` are written from the CSV at the end (:mod:`goop.table1`); the
``goop benchmark`` command is :mod:`goop.commands.benchmark`.
"""

from __future__ import annotations

import functools

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from agents.options import SLACKS, WARM_STARTS
from goop.results import ResultsCSV

__all__ = ["StudyConfig", "RunSpec", "SCENARIOS_BY_K", "FULL_L", "QUICK", "COLUMNS", "plan_runs", "run_one",
           "run_study", "results_csv", "variation_scenario"]

SCENARIOS_BY_K = {2: "overtake-k2", 3: "overtake"}
FULL_L = (1, 2, 3, 5, 10, 20)  # and 1000 with --with-1000
QUICK = {"variations": 2, "L_values": (1, 2, 3), "T": 5, "T_l": 3, "T_g": 45}  # goop benchmark --quick

COLUMNS = ["K", "scenario", "method", "L", "variation", "T", "T_l", "T_g", "compile_time", "solve_time",
           "stage_time_mean", "stage_time_max", "n_stages", "l1", "l1_median", "converged_stages", "fallbacks", "iterations",
           "collision", "goals_reached", "ambulance_progress", "overtook", "stationarity_max", "feasibility_max",
           "complementarity_max", "inner_max", "exact_stages", "stage_residuals", "lex_gap_1", "lex_gap_2",
           "lex_gap_3", "ibr_distance", "wall_time", "solver", "error"]
EXACT = 1e-6  # an exact residual at most this: ``exact_stages``


@dataclass(frozen=True)
class StudyConfig:
    """A study: ``K_values`` (2 -> ``overtake-k2``, 3 -> ``overtake``), ``variations`` Monte Carlo
    variations, IBR with each of ``L_values``, the baseline if ``baseline``; horizon ``T``, turn
    length ``T_l`` and game length ``T_g`` [steps] shared by every method; ``seed`` of the
    variations; ``ibr_solver`` the NLP solver of IBR's levels (default IPOPT, the baseline's
    solver, so that the two formulations are compared on the same solver; fatrop is about 3x
    faster again, see ``scripts/bench_planner.py``); ``ibr_skip_tol`` IBR's ``skip_tol`` (0: every
    level solved; the closed-loop default is 1e-3); ``baseline_max_wall_time`` [s] caps each
    baseline IPOPT call (None: no cap). The defaults T = 5, T_l = 3, T_g = 45 (4.5 s, fifteen
    decision stages) are a game in which the ambulance overtakes both cars (at T_g = 36 it had
    in 7 of 10 variations with IBR, K = 3; at 45 in all we tried) while a K = 3 baseline run
    stays within minutes on one core."""

    K_values: tuple[int, ...] = (2, 3)
    variations: int = 20
    L_values: tuple[int, ...] = FULL_L
    baseline: bool = True
    T: int = 5
    T_l: int = 3
    T_g: int = 45
    seed: int = 0
    baseline_max_wall_time: float | None = None
    ibr_solver: str = "ipopt"
    ibr_skip_tol: float = 0.0
    baseline_warm_start: str = "shifted"
    baseline_slacks: str = "squared"
    baseline_inner_collisions: bool = True

    def __post_init__(self) -> None:
        for K in self.K_values:
            if K not in SCENARIOS_BY_K:
                raise ValueError(f"study K must be one of {sorted(SCENARIOS_BY_K)}, got {K!r}")
        for name in ("variations", "T", "T_l", "T_g"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"study {name!r} must be a positive integer, got {value!r}")
        if self.T_l > self.T:
            raise ValueError(f"study T_l must be <= T = {self.T}, got {self.T_l!r}")
        if self.baseline_warm_start not in WARM_STARTS:
            raise ValueError(f"study baseline_warm_start must be one of {WARM_STARTS}, got {self.baseline_warm_start!r}")
        if not (isinstance(self.ibr_skip_tol, (int, float)) and self.ibr_skip_tol >= 0):
            raise ValueError(f"study ibr_skip_tol must be a non-negative number, got {self.ibr_skip_tol!r}")
        if self.baseline_slacks not in SLACKS:
            raise ValueError(f"study baseline_slacks must be one of {SLACKS}, got {self.baseline_slacks!r}")
        if self.ibr_solver not in ("ipopt", "fatrop"):
            raise ValueError(f"study ibr_solver must be 'ipopt' or 'fatrop', got {self.ibr_solver!r}")
        if self.baseline_max_wall_time is not None and not (
                isinstance(self.baseline_max_wall_time, (int, float)) and self.baseline_max_wall_time > 0):
            raise ValueError(f"study baseline_max_wall_time must be positive, got {self.baseline_max_wall_time!r}")
        if not self.K_values or not self.L_values and not self.baseline:
            raise ValueError(f"study has nothing to run: K {self.K_values!r}, L {self.L_values!r}, no baseline")
        for L in self.L_values:
            if isinstance(L, bool) or not isinstance(L, int) or L < 1:
                raise ValueError(f"study L values must be positive integers, got {L!r}")


@dataclass(frozen=True)
class RunSpec:
    """One run: ``method`` ``"baseline"`` or ``"ibr"`` (with ``L``), on variation ``variation`` of K."""

    K: int
    method: str
    L: int | None
    variation: int

    @property
    def key(self) -> tuple[int, str, int, int]:
        return (self.K, self.method, self.L or 0, self.variation)


def plan_runs(config: StudyConfig) -> list[RunSpec]:
    """Every run of the study, variation by variation (so an interrupted study has whole
    variations), the baseline first within each."""
    runs = []
    for v in range(config.variations):
        for K in config.K_values:
            if config.baseline:
                runs.append(RunSpec(K, "baseline", None, v))
            runs += [RunSpec(K, "ibr", L, v) for L in config.L_values]
    return runs


def variation_scenario(K: int, variation: int, seed: int):
    """The Monte Carlo variation ``variation`` of the K-level scenario."""
    import numpy as np

    from goop_env.scenarios import get_scenario

    return get_scenario(SCENARIOS_BY_K[K]).sample(np.random.default_rng([seed, variation]))


def run_one(spec: RunSpec, config: StudyConfig) -> dict[str, Any]:
    """Play one run and return its row (see the module docstring). A run that raises is returned
    as a row with ``error`` set (never raised), so that one failure does not stop a study."""
    import numpy as np

    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    row: dict[str, Any] = {c: "" for c in COLUMNS}
    row.update(K=spec.K, scenario=SCENARIOS_BY_K[spec.K], method=spec.method, L=spec.L or "",
               variation=spec.variation, T=config.T, T_l=config.T_l, T_g=config.T_g)
    t0 = time.perf_counter()
    try:
        scenario = variation_scenario(spec.K, spec.variation, config.seed)
        env = GoopEnv(scenario, max_cycles=config.T_g)
        if spec.method == "baseline":
            from agents.baseline import BaselineConfig, BaselinePlanner

            wall = {} if config.baseline_max_wall_time is None else {"max_wall_time": config.baseline_max_wall_time}
            planner: Any = BaselinePlanner(scenario, scenario.agents, BaselineConfig(
                T=config.T, T_l=config.T_l, warm_start=config.baseline_warm_start, slacks=config.baseline_slacks,
                inner_collisions=config.baseline_inner_collisions, **wall), env=env)
            row["solver"] = "semismooth newton"
        elif spec.method == "ibr":
            planner = _ibr(scenario, config, int(spec.L), env, extra_iteration=True)
            row["solver"] = config.ibr_solver
        else:
            raise ValueError(f"unknown study method {spec.method!r}; expected 'baseline' or 'ibr'")
        record = rollout(env, planner.policies(), seed=spec.variation, perturb=False)
        stats = planner.stats()
        stages = stats["stages"]
        if spec.method == "baseline":
            times = [float(s["solve_time"]) for s in stages]
            l1 = ""
        else:
            times = [float(sum(sum(v) for v in s["level_times"].values())) for s in stages]
            values = [s["l1_next"] for s in stages if s.get("l1_next") is not None]
            l1 = float(np.mean(values)) if values else ""
            row["l1_median"] = float(np.median(values)) if values else ""
        amb = next(p.name for p in scenario.players if p.role == "ambulance")
        start = np.asarray(record.states[0][scenario.agents.index(amb)][:2])
        goal = np.asarray(scenario.player(amb).goal)
        row.update(
            compile_time=float(stats["build_time"]), solve_time=float(sum(times)),
            stage_time_mean=float(np.mean(times)) if times else "", stage_time_max=float(max(times)) if times else "",
            n_stages=len(stages), l1=l1, converged_stages=sum(bool(s.get("converged")) for s in stages),
            fallbacks=sum(bool(s.get("fallbacks")) for s in stages),
            iterations=sum(int(s.get("iterations") or 0) for s in stages),
            collision=bool(any(record.collision.values())), goals_reached=sum(record.goal_reached.values()),
            ambulance_progress=float(np.linalg.norm(goal - start) - record.min_goal_distance[amb]),
            overtook=_overtook(scenario, record.states[-1], amb),
        )
        if spec.method == "baseline":
            row.update(_residual_columns(stages))
            row.update(_against_sequential(scenario, planner, config))
    except Exception as err:  # reported in the row, the study goes on
        row["error"] = f"{type(err).__name__}: {err}"[:300]
    row["wall_time"] = time.perf_counter() - t0
    return row


def results_csv(folder: str | os.PathLike) -> ResultsCSV:
    """The study's ``results.csv`` in ``folder``, its rows keyed by (K, method, L, variation)."""
    return ResultsCSV(Path(folder) / "results.csv", COLUMNS, _row_key)


def run_study(config: StudyConfig, output: str | os.PathLike, *, workers: int = 1, backend: str = "process",
              ray_address: str | None = None, progress: bool = True,
              stop: Callable[[], bool] | None = None) -> list[dict[str, str]]:
    """Run every run of ``config`` not yet in ``output/results.csv`` (appending each row as it
    finishes; rows of failed runs are dropped and run again), then write ``table1.md`` and
    ``table1.png``; returns all rows of the CSV. ``stop()`` true when a row finishes ends the study
    with ``KeyboardInterrupt`` and that row is not written (an interrupt raised inside a solver call
    is turned by CasADi into a failed solve or an error, so the caller's signal handler also sets a
    flag, and the run it hit is run again on resume)."""
    from tqdm import tqdm

    from goop.backends import check_backend, execute
    from goop.table1 import write_plot, write_table

    check_backend(backend, workers)
    folder = Path(output)
    results = results_csv(folder)
    done = results.resume(keep=lambda row: not row.get("error"))
    todo = [r for r in plan_runs(config) if r.key not in done]
    bar = tqdm(total=len(todo), desc="table1 runs", unit="run", disable=not progress)
    with results.appender() as append:
        for row in execute(functools.partial(run_one, config=config), todo, workers=workers, backend=backend,
                           ray_address=ray_address):
            if stop is not None and stop():  # the run in flight saw the interrupt: not a result, run it again
                raise KeyboardInterrupt
            append(row)
            bar.set_postfix_str(f"{row['method']} K={row['K']} L={row['L'] or '-'} v={row['variation']}")
            bar.update(1)
    bar.close()
    rows = results.rows()
    write_table(rows, folder / "table1.md")
    try:
        write_plot(rows, folder / "table1.png")
    except Exception as err:  # a figure is a convenience: the table and CSV are the results
        print(f"goop benchmark: could not draw table1.png: {err}")
    return rows


# -- helpers ---------------------------------------------------------------------------------------


def _overtook(scenario: Any, final: Any, ambulance: str) -> bool:
    """Whether ``ambulance`` is ahead of every car (larger position along the road, +x) in the
    final joint state ``final`` ``(N, n)``."""
    x = {a: float(final[i][0]) for i, a in enumerate(scenario.agents)}
    return all(x[ambulance] > x[a] for a in scenario.agents if a != ambulance)


def _ibr(scenario: Any, config: StudyConfig, L: int, env: Any = None, extra_iteration: bool = False) -> Any:
    """The study's IBR-over-time planner for every player (see the module docstring)."""
    from agents.lexibr import LexIBRPlanner, PlannerConfig

    return LexIBRPlanner(scenario, scenario.agents, PlannerConfig(
        T=config.T, T_l=config.T_l, L=L, epsilon=0.0, skip_tol=config.ibr_skip_tol, extra_iteration=extra_iteration,
        solver=config.ibr_solver), env=env)


def _residual_columns(stages: list[dict[str, Any]]) -> dict[str, Any]:
    """The baseline's residual columns from its stage records (see the module docstring)."""
    inf = float("inf")
    keys = ("stationarity", "feasibility", "complementarity", "inner")
    per = [s.get("residuals") or dict.fromkeys((*keys, "exact"), inf) for s in stages]
    out: dict[str, Any] = {f"{k}_max": max((r[k] for r in per), default="") for k in keys}
    exact = [r["exact"] for r in per]  # Residuals.exact, recorded by the baseline
    out["exact_stages"] = sum(e <= EXACT for e in exact)
    out["stage_residuals"] = ";".join(f"{e:.2e}" for e in exact)
    return out


def _against_sequential(scenario: Any, baseline: Any, config: StudyConfig, levels: int = 3) -> dict[str, Any]:
    """``lex_gap_k`` and ``ibr_distance`` of a baseline run (see the module docstring), from the
    plans it executed (``baseline.history``)."""
    import numpy as np

    from agents.lexibr.best_response import LexicographicBestResponse
    from goop_env.preferences import trajectory_violation

    model = scenario.make_model()
    contexts = scenario.contexts(model)
    agents, T = scenario.agents, config.T
    responders = {a: LexicographicBestResponse(model, contexts[a], scenario.player(a).preference, T, len(agents) - 1,
                                               baseline.radius, width=baseline.width, rtol=1e-6, atol=1e-6)
                  for a in agents}
    ibr = _ibr(scenario, config, 20)

    def values(a: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        return np.array([trajectory_violation(o, contexts[a], X[1:].T, U.T)
                         for o in scenario.player(a).preference.objectives])

    gaps: list[list[float]] = [[] for _ in range(levels)]
    distances = []
    for stage in baseline.history:
        x0, X, U = stage["x0"], stage["X"], stage["U"]
        for i, a in enumerate(agents):
            others = np.array([X[b][1:, :2] for b in agents if b != a]).reshape(len(agents) - 1, T, 2)
            br = responders[a].respond(x0[i], others, U[a])
            seq = values(a, br.X, br.U)
            for k, gap in enumerate((values(a, X[a], U[a]) - seq) / np.maximum(1.0, np.abs(seq))):
                gaps[k].append(float(gap))
        ibr.reset()
        ibr.plan(x0, stage["step"])
        Xi, Ui = ibr.last_plan()
        z_base = np.concatenate([np.concatenate([X[a].ravel(), U[a].ravel()]) for a in agents])
        z_ibr = np.concatenate([np.concatenate([Xi[a].ravel(), Ui[a].ravel()]) for a in agents])
        distances.append(float(np.abs(z_base - z_ibr).sum() / z_base.size))
    out: dict[str, Any] = {f"lex_gap_{k + 1}": float(np.mean(g)) if g else "" for k, g in enumerate(gaps)}
    out["ibr_distance"] = float(np.mean(distances)) if distances else ""
    return out


def _row_key(row: dict[str, Any]) -> tuple[int, str, int, int]:
    return (int(row["K"]), str(row["method"]), int(row["L"] or 0), int(row["variation"]))
