"""The paper's efficiency study (Table I): the coupled KKT baseline against lexicographic IBR over
time with ``L`` iterations, on ``overtake-k2`` (K = 2) and ``overtake`` (K = 3), over Monte Carlo
variations of the initial states; and the ``goop benchmark`` command.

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
  is its mean over the run's decision stages. Empty for the baseline ("--" in the table);
- ``collision`` (any collision in the episode), ``goals_reached`` (number of players within
  their goal tolerance at some step), ``ambulance_progress`` [m] (distance the ambulance came
  closer to its goal), ``converged_stages``/``n_stages`` and ``fallbacks`` (the number of
  decision stages that fell back: the baseline to a relaxed solution, shifted plan or braking).

IBR runs use ``epsilon = 0`` (always exactly ``L`` iterations, as in the paper, where the time
grows in proportion to ``L``). ``results.csv`` is appended to as each run finishes, and a study
resumes: rows already present (keyed by K, method, L, variation) are not run again.
``table1.md`` and ``table1.png`` are written from the CSV at the end.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

__all__ = ["StudyConfig", "RunSpec", "PAPER", "plan_runs", "run_one", "run_study", "summarize", "write_table",
           "write_plot", "add_parser", "run"]

SCENARIOS_BY_K = {2: "overtake-k2", 3: "overtake"}
FULL_L = (1, 2, 3, 5, 10, 20)
QUICK_L = (1, 2, 3)

# The paper's Table I (t_solve [s], L1 distance) and compile times [s]
PAPER = {
    "solve": {2: {"baseline": 44.51, 1: 0.36, 2: 0.59, 3: 0.85, 5: 1.39, 10: 2.67, 20: 5.40, 1000: 269.4},
              3: {"baseline": 2676.0, 1: 0.32, 2: 0.63, 3: 0.75, 5: 1.20, 10: 2.32, 20: 4.55, 1000: 273.27}},
    "l1": {2: {1: 3.28e-4, 2: 1.22e-5, 3: 4.64e-6, 5: 1.78e-6, 10: 1.71e-6, 20: 1.28e-6, 1000: 2.45e-6},
           3: {1: 5.45e-4, 2: 6.56e-5, 3: 5.66e-5, 5: 4.96e-5, 10: 3.03e-5, 20: 8.51e-5, 1000: 4.14e-5}},
    "compile": {2: {"baseline": 1.50, "ibr": 0.75}, 3: {"baseline": 9.37, "ibr": 1.10}},
}

COLUMNS = ["K", "scenario", "method", "L", "variation", "T", "T_l", "T_g", "compile_time", "solve_time",
           "stage_time_mean", "stage_time_max", "n_stages", "l1", "converged_stages", "fallbacks", "iterations",
           "collision", "goals_reached", "ambulance_progress", "wall_time", "solver", "error"]


@dataclass(frozen=True)
class StudyConfig:
    """A study: ``K_values`` (2 -> ``overtake-k2``, 3 -> ``overtake``), ``variations`` Monte Carlo
    variations, IBR with each of ``L_values``, the baseline if ``baseline``; horizon ``T``, turn
    length ``T_l`` and game length ``T_g`` [steps] shared by every method; ``seed`` of the
    variations; ``ibr_solver`` the NLP solver of IBR's levels (default IPOPT, the baseline's
    solver, so that the two formulations are compared on the same solver; fatrop is about 3x
    faster again, see ``scripts/bench_planner.py``). The defaults (T = 5, T_l = 3, T_g = 15: five decision stages) keep one baseline
    run at K = 3 within minutes on one core; with the scenarios' own planner defaults (T = 10,
    T_l = 5, T_g = 50) a single K = 3 baseline stage took about 7 minutes in our measurements."""

    K_values: tuple[int, ...] = (2, 3)
    variations: int = 20
    L_values: tuple[int, ...] = FULL_L
    baseline: bool = True
    T: int = 5
    T_l: int = 3
    T_g: int = 15
    seed: int = 0
    baseline_max_wall_time: float | None = None
    ibr_solver: str = "ipopt"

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
        if self.ibr_solver not in ("ipopt", "fatrop"):
            raise ValueError(f"study ibr_solver must be 'ipopt' or 'fatrop', got {self.ibr_solver!r}")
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

            planner: Any = BaselinePlanner(scenario, scenario.agents, BaselineConfig(
                T=config.T, T_l=config.T_l, max_wall_time=config.baseline_max_wall_time), env=env)
            row["solver"] = "ipopt"
        elif spec.method == "ibr":
            from agents.lexibr import LexIBRPlanner, PlannerConfig

            planner = LexIBRPlanner(scenario, scenario.agents, PlannerConfig(
                T=config.T, T_l=config.T_l, L=int(spec.L), epsilon=0.0, extra_iteration=True,
                solver=config.ibr_solver), env=env)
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
        )
    except Exception as err:  # reported in the row, the study goes on
        row["error"] = f"{type(err).__name__}: {err}"[:300]
    row["wall_time"] = time.perf_counter() - t0
    return row


# -- the study loop ------------------------------------------------------------------------------


def _read_rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _row_key(row: dict[str, Any]) -> tuple[int, str, int, int]:
    return (int(row["K"]), str(row["method"]), int(row["L"] or 0), int(row["variation"]))


def run_study(config: StudyConfig, output: str | os.PathLike, *, workers: int = 1, backend: str = "process",
              ray_address: str | None = None, progress: bool = True) -> list[dict[str, str]]:
    """Run every run of ``config`` not yet in ``output/results.csv`` (appending each row as it
    finishes), then write ``table1.md`` and ``table1.png``; returns all rows of the CSV."""
    if backend not in ("process", "ray"):
        raise ValueError(f"backend must be 'process' or 'ray', got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    folder = Path(output)
    folder.mkdir(parents=True, exist_ok=True)
    csv_path = folder / "results.csv"
    done = {_row_key(r) for r in _read_rows(csv_path) if not r.get("error")}
    todo = [r for r in plan_runs(config) if r.key not in done]
    if csv_path.exists():  # drop rows of failed runs: they are run again
        kept = [r for r in _read_rows(csv_path) if not r.get("error")]
        _write_all(csv_path, kept)
    new_file = not csv_path.exists()
    from tqdm import tqdm

    bar = tqdm(total=len(todo), desc="table1 runs", unit="run", disable=not progress)
    with csv_path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        if new_file:
            writer.writeheader()
            f.flush()
        for row in _execute(todo, config, workers, backend, ray_address):
            writer.writerow({c: row.get(c, "") for c in COLUMNS})
            f.flush()
            os.fsync(f.fileno())
            bar.set_postfix_str(f"{row['method']} K={row['K']} L={row['L'] or '-'} v={row['variation']}")
            bar.update(1)
    bar.close()
    rows = _read_rows(csv_path)
    write_table(rows, folder / "table1.md", config)
    try:
        write_plot(rows, folder / "table1.png")
    except Exception as err:  # a figure is a convenience: the table and CSV are the results
        print(f"goop benchmark: could not draw table1.png: {err}")
    return rows


def _write_all(path: Path, rows: list[dict[str, str]]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({c: r.get(c, "") for c in COLUMNS})
    os.replace(tmp, path)


def _execute(todo: list[RunSpec], config: StudyConfig, workers: int, backend: str,
             ray_address: str | None) -> Iterable[dict[str, Any]]:
    """Yield the rows of ``todo`` as they finish (any order)."""
    if not todo:
        return
    if backend == "ray":
        yield from _execute_ray(todo, config, workers, ray_address)
        return
    if workers == 1:
        for spec in todo:
            yield run_one(spec, config)
        return
    import functools
    import multiprocessing as mp

    pool = mp.get_context("spawn").Pool(workers)
    try:
        yield from pool.imap_unordered(functools.partial(run_one, config=config), todo)
        pool.close()
    finally:  # an interrupted study stops its workers too
        pool.terminate()
        pool.join()


def _execute_ray(todo: list[RunSpec], config: StudyConfig, workers: int, address: str | None) -> Iterable[dict[str, Any]]:
    try:
        import ray
    except ImportError as err:
        raise ValueError("--backend ray needs Ray: pip install -c constraints.txt 'goop[ray]'") from err
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(run_one)
        pending = [remote.remote(spec, config) for spec in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                yield ray.get(ref)
    finally:
        if started:
            ray.shutdown()


# -- the table and the figure ---------------------------------------------------------------------


def _float(value: Any) -> float | None:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def summarize(rows: Sequence[dict[str, Any]]) -> dict[tuple[int, str], dict[str, Any]]:
    """Means over the runs of each (K, method label) — label ``"baseline"`` or the IBR ``L``:
    ``solve`` [s per run], ``stage`` [s per decision stage], ``compile`` [s], ``l1``, ``n`` runs,
    ``collisions``, ``goals`` (mean players reaching their goal), ``converged`` (fraction of
    converged stages), ``fallbacks`` (total stages that fell back)."""
    import numpy as np

    groups: dict[tuple[int, Any], list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("error"):
            continue
        label: Any = "baseline" if r["method"] == "baseline" else int(r["L"])
        groups.setdefault((int(r["K"]), label), []).append(r)
    out = {}
    for key, rs in groups.items():
        def mean(col: str) -> float | None:
            values = [v for v in (_float(r.get(col)) for r in rs) if v is not None]
            return float(np.mean(values)) if values else None
        stages = sum(int(r["n_stages"]) for r in rs)
        out[key] = {
            "solve": mean("solve_time"), "stage": mean("stage_time_mean"), "compile": mean("compile_time"),
            "l1": mean("l1"), "n": len(rs), "collisions": sum(str(r["collision"]) == "True" for r in rs),
            "goals": mean("goals_reached"), "progress": mean("ambulance_progress"),
            "converged": (sum(int(r["converged_stages"]) for r in rs) / stages) if stages else None,
            "fallbacks": sum(int(r["fallbacks"] or 0) for r in rs),
        }
    return out


def _fmt_time(v: float | None) -> str:
    if v is None:
        return "n/a"
    return f"{v:.3g} s" if v < 100 else f"{v:.0f} s"


def _fmt_sci(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2e}"


def write_table(rows: Sequence[dict[str, Any]], path: str | os.PathLike, config: StudyConfig | None = None) -> str:
    """Write ``table1.md`` (laid out like the paper's Table I, the paper's figures beside ours)
    and return its text."""
    summary = summarize(rows)
    Ks = sorted({k for k, _ in summary}) or [2, 3]
    Ls = sorted({lab for _, lab in summary if lab != "baseline"})
    labels: list[Any] = (["baseline"] if any(lab == "baseline" for _, lab in summary) else []) + Ls
    settings = ""
    if rows:
        r0 = rows[0]
        settings = f"T = {r0['T']}, T_l = {r0['T_l']}, T_g = {r0['T_g']} steps (dt = 0.1 s)"
    lines = ["# Table I: baseline vs lexicographic IBR over time", ""]
    lines.append(
        "Performance comparison between the coupled KKT baseline and IBR over time with iteration limit L, "
        f"for K = 2 (`overtake-k2`) and K = 3 (`overtake`); {settings}. Ours: mean over the runs (n per cell) of "
        "t_solve, the solver wall time of one closed-loop run summed over its decision stages (compile time "
        "excluded), and of the L1 distance between the solution at iteration L and at L + 1, "
        "|z_L - z_{L+1}|_1 / len(z) over the joint trajectory z (states and controls of every player over the "
        "horizon), averaged over the decision stages. Paper: Table I of the paper (Julia/PATH, single core; its "
        "horizon and game length are not stated). IBR runs use epsilon = 0 (exactly L iterations).")
    lines.append("")
    head = "| Method |" + "".join(f" K={K} t_solve | K={K} L1 | paper K={K} t_solve | paper K={K} L1 | n |" for K in Ks)
    lines += [head, "|" + "---|" * (1 + 5 * len(Ks))]
    for lab in labels:
        name = "Baseline" if lab == "baseline" else f"L={lab}"
        cells = [name]
        for K in Ks:
            s = summary.get((K, lab))
            paper_t = PAPER["solve"].get(K, {}).get(lab)
            paper_l1 = PAPER["l1"].get(K, {}).get(lab) if lab != "baseline" else None
            cells += [_fmt_time(s["solve"]) if s else "n/a",
                      "--" if lab == "baseline" else (_fmt_sci(s["l1"]) if s else "n/a"),
                      _fmt_time(paper_t) if paper_t is not None else "n/a",
                      "--" if lab == "baseline" else _fmt_sci(paper_l1),
                      str(s["n"]) if s else "0"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Ratios and growth", ""]
    for K in Ks:
        b, i1 = summary.get((K, "baseline")), summary.get((K, 1))
        if b and i1 and b["solve"] and i1["solve"]:
            paper = PAPER["solve"][K]["baseline"] / PAPER["solve"][K][1]
            lines.append(f"- K = {K}: baseline / IBR(L=1) solve time = {b['solve'] / i1['solve']:.1f} "
                         f"(paper: {paper:.0f})")
    for lab, name in (("baseline", "baseline"), (1, "IBR (L=1)")):
        s2, s3 = summary.get((2, lab)), summary.get((3, lab))
        if s2 and s3 and s2["solve"] and s3["solve"]:
            paper = PAPER["solve"][3][lab] / PAPER["solve"][2][lab]
            lines.append(f"- {name}: solve time K=3 / K=2 = {s3['solve'] / s2['solve']:.2f} (paper: {paper:.2f})")
    b_conv = [v for (K, lab), v in summary.items() if lab == "baseline" and v["converged"] is not None]
    if any(v["converged"] < 1 for v in b_conv):
        lines += ["", "Baseline stages that did not converge (the relaxation schedule stopped at a failed IPOPT round, "
                  "see the converged column below) fell back to the last successful, more relaxed solution: their "
                  "t_solve is a lower bound on the time a converged solve would take."]
    lines += ["", "## Compile time, per-stage time, outcomes", ""]
    lines.append("| Method | K | compile (ours) | compile (paper) | t_solve per stage | converged stages (baseline) | "
                 "stages with fallback | collisions | goals reached (mean players) | ambulance progress [m] | n |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for lab in labels:
        for K in Ks:
            s = summary.get((K, lab))
            if not s:
                continue
            paper_c = PAPER["compile"].get(K, {}).get("baseline" if lab == "baseline" else "ibr")
            name = "Baseline" if lab == "baseline" else f"IBR L={lab}"
            conv = "--" if lab != "baseline" or s["converged"] is None else f"{100 * s['converged']:.0f}%"
            goals = "n/a" if s["goals"] is None else f"{s['goals']:.2f}"
            prog = "n/a" if s["progress"] is None else f"{s['progress']:.1f}"
            lines.append(f"| {name} | {K} | {_fmt_time(s['compile'])} | {_fmt_time(paper_c)} | "
                         f"{_fmt_time(s['stage'])} | {conv} | {s['fallbacks']} | {s['collisions']} | {goals} | "
                         f"{prog} | {s['n']} |")
    errors = [r for r in rows if r.get("error")]
    if errors:
        lines += ["", f"{len(errors)} run(s) failed (see the `error` column of results.csv)."]
    text = "\n".join(lines) + "\n"
    Path(path).write_text(text)
    return text


def write_plot(rows: Sequence[dict[str, Any]], path: str | os.PathLike) -> None:
    """``table1.png``: solve time per run and L1 distance against L, both K (the baseline's time
    as a horizontal line), ours solid and the paper's dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = summarize(rows)
    Ks = sorted({k for k, _ in summary})
    fig, (ax_t, ax_l) = plt.subplots(1, 2, figsize=(10, 4))
    colors = {2: "tab:blue", 3: "tab:red"}
    for K in Ks:
        Ls = sorted(lab for k, lab in summary if k == K and lab != "baseline")
        c = colors.get(K, "k")
        if Ls:
            ax_t.plot(Ls, [summary[(K, L)]["solve"] for L in Ls], "o-", color=c, label=f"IBR, K={K}")
            l1 = [(L, summary[(K, L)]["l1"]) for L in Ls if summary[(K, L)]["l1"]]
            if l1:
                ax_l.plot(*zip(*l1), "o-", color=c, label=f"IBR, K={K}")
            pl = [L for L in Ls if L in PAPER["solve"][K]]
            ax_t.plot(pl, [PAPER["solve"][K][L] for L in pl], "x--", color=c, alpha=0.5, label=f"paper IBR, K={K}")
            ax_l.plot(pl, [PAPER["l1"][K][L] for L in pl], "x--", color=c, alpha=0.5, label=f"paper, K={K}")
        b = summary.get((K, "baseline"))
        if b and b["solve"]:
            ax_t.axhline(b["solve"], color=c, linestyle=":", label=f"baseline, K={K}")
    for ax, title in ((ax_t, "solve time per run [s]"), (ax_l, "L1 distance, iteration L vs L+1")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("IBR iterations L")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- the command ------------------------------------------------------------------------------------


QUICK = {"variations": 2, "L_values": QUICK_L, "T": 4, "T_l": 2, "T_g": 6}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """``goop benchmark``: the Table I study (see :mod:`agents.benchmark`)."""
    p = subparsers.add_parser(
        "benchmark", help="the paper's efficiency study (Table I): baseline vs IBR over time",
        description=__doc__.split("\n\n")[0] + " Writes results.csv (one row per run, resumable), table1.md "
        "and table1.png to --output-folder.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help=f"reduced study: {QUICK['variations']} variations, L in {list(QUICK_L)}, T={QUICK['T']}, "
                        f"T_l={QUICK['T_l']}, T_g={QUICK['T_g']} (flags below override)")
    p.add_argument("--variations", type=int, default=None, help="Monte Carlo variations (default 20; quick 2)")
    p.add_argument("--L", type=int, nargs="+", default=None, dest="L_values",
                   help=f"IBR iteration limits (default {list(FULL_L)})")
    p.add_argument("--with-1000", action="store_true", help="also run IBR with L = 1000 (slow)")
    p.add_argument("--K", type=int, nargs="+", choices=sorted(SCENARIOS_BY_K), default=None, dest="K_values",
                   help="preference levels: 2 = overtake-k2, 3 = overtake (default both)")
    p.add_argument("--no-baseline", action="store_true", help="IBR only")
    p.add_argument("--T", type=int, default=None, help="horizon T [steps] for every method (default 5)")
    p.add_argument("--turn-length", type=int, default=None, dest="T_l", help="turn length T_l [steps] (default 3)")
    p.add_argument("--game-length", type=int, default=None, dest="T_g", help="game length T_g [steps] (default 15)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo variations")
    p.add_argument("--baseline-max-wall-time", type=float, default=None,
                   help="cap [s] on each baseline IPOPT call (a capped call counts as failed)")
    p.add_argument("--ibr-solver", choices=("ipopt", "fatrop"), default="ipopt",
                   help="NLP solver of IBR's levels (ipopt: the baseline's solver)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (local process pool, or Ray CPUs)")
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="local process pool, or a Ray cluster (pip install 'goop[ray]')")
    p.add_argument("--ray-address", default=None, help="Ray cluster address (default: start a local Ray)")
    p.add_argument("--output-folder", default="results/table1", help="where results.csv, table1.md, table1.png go")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write table1.md and table1.png from the results.csv already there")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")
    p.set_defaults(run=run)
    return p


def config_from_args(args: argparse.Namespace) -> StudyConfig:
    base: dict[str, Any] = dict(QUICK) if args.quick else {}
    for name in ("variations", "L_values", "T", "T_l", "T_g", "K_values"):
        value = getattr(args, name, None)
        if value is not None:
            base[name] = tuple(value) if isinstance(value, list) else value
    L_values = tuple(base.get("L_values", FULL_L))
    if args.with_1000 and 1000 not in L_values:
        L_values += (1000,)
    base["L_values"] = L_values
    return StudyConfig(seed=args.seed, baseline=not args.no_baseline,
                       baseline_max_wall_time=args.baseline_max_wall_time,
                       ibr_solver=getattr(args, "ibr_solver", "ipopt"), **base)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    import signal

    previous = signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops the workers and keeps the CSV
    try:
        return _run(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    t0 = time.perf_counter()
    folder = Path(args.output_folder)
    if args.report_only:
        rows = _read_rows(folder / "results.csv")
        if not rows:
            raise ValueError(f"no results to report in {str(folder / 'results.csv')!r}")
        write_table(rows, folder / "table1.md", config)
        write_plot(rows, folder / "table1.png")
    else:
        run_study(config, folder, workers=args.workers, backend=args.backend, ray_address=args.ray_address,
                  progress=not args.quiet)
    if not args.quiet:
        print((folder / "table1.md").read_text())
        print(f"study settings: {asdict(config)}; {time.perf_counter() - t0:.1f} s")
    print(f"wrote {folder / 'results.csv'}, {folder / 'table1.md'}, {folder / 'table1.png'}")
    return 0
