"""Table I of the paper from the study's rows (``results.csv``, see :mod:`goop.benchmark`):
``table1.md``, laid out like the paper's table with the paper's figures beside ours, and
``table1.png``, solve time and L1 distance against L."""

from __future__ import annotations

import math
import os
from typing import Any, Sequence

from goop_env.files import atomic_output, atomic_write_text

__all__ = ["PAPER", "summarize", "write_table", "write_plot"]

# The paper's Table I (t_solve [s], L1 distance) and compile times [s]
PAPER = {
    "solve": {2: {"baseline": 44.51, 1: 0.36, 2: 0.59, 3: 0.85, 5: 1.39, 10: 2.67, 20: 5.40, 1000: 269.4},
              3: {"baseline": 2676.0, 1: 0.32, 2: 0.63, 3: 0.75, 5: 1.20, 10: 2.32, 20: 4.55, 1000: 273.27}},
    "l1": {2: {1: 3.28e-4, 2: 1.22e-5, 3: 4.64e-6, 5: 1.78e-6, 10: 1.71e-6, 20: 1.28e-6, 1000: 2.45e-6},
           3: {1: 5.45e-4, 2: 6.56e-5, 3: 5.66e-5, 5: 4.96e-5, 10: 3.03e-5, 20: 8.51e-5, 1000: 4.14e-5}},
    "compile": {2: {"baseline": 1.50, "ibr": 0.75}, 3: {"baseline": 9.37, "ibr": 1.10}},
}


def summarize(rows: Sequence[dict[str, Any]]) -> dict[tuple[int, str], dict[str, Any]]:
    """Means over the runs of each (K, method label) — label ``"baseline"`` or the IBR ``L``:
    ``solve`` [s per run], ``stage`` [s per decision stage], ``compile`` [s], ``l1``, ``n`` runs,
    ``collisions``, ``overtakes`` (runs whose ambulance ends ahead of every car), ``goals`` (mean
    players reaching their goal), ``converged`` (fraction of converged stages: the reference's test
    for the baseline), ``exact`` (the baseline's fraction of stages with an exact residual <= 1e-6),
    ``fallbacks`` (total stages that fell back), the means of ``l1_median``, ``inner_max``,
    ``lex_gap_1`` .. ``lex_gap_3`` and ``ibr_distance`` (see :mod:`goop.benchmark`)."""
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
            "overtakes": sum(str(r.get("overtook")) == "True" for r in rs),
            "goals": mean("goals_reached"), "progress": mean("ambulance_progress"),
            "converged": (sum(int(r["converged_stages"]) for r in rs) / stages) if stages else None,
            "exact": (sum(int(r.get("exact_stages") or 0) for r in rs) / stages) if stages else None,
            "fallbacks": sum(int(r["fallbacks"] or 0) for r in rs),
            **{col: mean(col) for col in ("l1_median", "inner_max", "lex_gap_1", "lex_gap_2", "lex_gap_3",
                                          "ibr_distance")},
        }
    return out


def write_table(rows: Sequence[dict[str, Any]], path: str | os.PathLike) -> str:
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
        "Performance comparison between the coupled baseline (the reference's mixed complementarity problem, "
        "solved by semismooth Newton over the reference's relaxation schedule) and IBR over time with iteration limit L, "
        f"for K = 2 (`overtake-k2`) and K = 3 (`overtake`); {settings}. Ours: mean over the runs (n per cell) of "
        "t_solve, the solver wall time of one closed-loop run summed over its decision stages (compile time "
        "excluded), and of the L1 distance between the solution at iteration L and at L + 1, "
        "|z_L - z_{L+1}|_1 / len(z) over the joint trajectory z (states and controls of every player over the "
        "horizon), averaged over the decision stages. Paper: Table I of the paper (Julia/PATH, single core; its "
        "horizon and game length are not stated). IBR runs use epsilon = 0 (exactly L iterations) and solve every "
        "level (skip_tol = 0).")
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
    lines += ["", "## Convergence", ""]
    lines.append("The baseline: *converged* is the reference's test (the largest inner-level complementarity product "
                 "at eps = 0 at most 5e-2, on a round solved to 5e-2); *exact* the stages whose every residual at eps = 0 "
                 "(stationarity, feasibility, complementarity) is at most 1e-6; the lexicographic gap per level the baseline's "
                 "level value minus the sequential lexicographic best response's to the same others from the same state, "
                 "relative; the distance to IBR |z_base - z_IBR|_1 / len(z) against IBR (L = 20) from the same states. "
                 "IBR: the L1 distance (iteration L vs L + 1) as mean and median over the decision stages.")
    lines.append("")
    lines.append("| Method | K | converged stages | exact stages | largest inner product (mean over runs) | "
                 "lex gap level 1 | lex gap level 2 | lex gap level 3 | distance to IBR (L=20) | L1 mean | L1 median | n |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for lab, K, s in _cells(summary, labels, Ks):
        base = lab == "baseline"
        cells = ["Baseline" if base else f"IBR L={lab}", str(K),
                 _fmt_pct(s["converged"]) if base else "--", _fmt_pct(s["exact"]) if base else "--",
                 _fmt_sci(s["inner_max"]) if base else "--",
                 *[(_fmt_sci(s[f"lex_gap_{k}"]) if base and k <= K else "--") for k in (1, 2, 3)],
                 _fmt_sci(s["ibr_distance"]) if base else "--",
                 "--" if base else _fmt_sci(s["l1"]), "--" if base else _fmt_sci(s["l1_median"]), str(s["n"])]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Compile time, per-stage time, outcomes", ""]
    lines.append("| Method | K | compile (ours) | compile (paper) | t_solve per stage | "
                 "stages with fallback | collisions | overtakes | goals reached (mean players) | ambulance progress [m] | n |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for lab, K, s in _cells(summary, labels, Ks):
        paper_c = PAPER["compile"].get(K, {}).get("baseline" if lab == "baseline" else "ibr")
        name = "Baseline" if lab == "baseline" else f"IBR L={lab}"
        goals = "n/a" if s["goals"] is None else f"{s['goals']:.2f}"
        prog = "n/a" if s["progress"] is None else f"{s['progress']:.1f}"
        lines.append(f"| {name} | {K} | {_fmt_time(s['compile'])} | {_fmt_time(paper_c)} | "
                     f"{_fmt_time(s['stage'])} | {s['fallbacks']} | {s['collisions']} | {s['overtakes']} | {goals} | "
                     f"{prog} | {s['n']} |")
    lines += ["", "Made by `nice goop benchmark --workers 2 --output-folder results/table1` (resumable: it runs only the "
              "rows not yet in results.csv; `--with-1000` adds L = 1000; `--quick` is the reduced study; "
              "`--report-only` rewrites this table from the CSV). Every column is defined in `goop/benchmark.py`; "
              "why IBR's L1 distance levels off with the closed-loop settings: [planner.md](planner.md#convergence-of-ibr-over-time)."]
    errors = [r for r in rows if r.get("error")]
    if errors:
        lines += ["", f"{len(errors)} run(s) failed (see the `error` column of results.csv)."]
    text = "\n".join(lines) + "\n"
    atomic_write_text(path, text)
    return text


def write_plot(rows: Sequence[dict[str, Any]], path: str | os.PathLike) -> None:
    """``table1.png``: solve time per run and L1 distance against L, both K (the baseline's time
    as a horizontal line), ours solid and the paper's dashed."""
    from matplotlib.figure import Figure

    summary = summarize(rows)
    Ks = sorted({k for k, _ in summary})
    fig = Figure(figsize=(10, 4), layout="tight")
    ax_t, ax_l = fig.subplots(1, 2)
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
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=120)


# -- helpers ---------------------------------------------------------------------------------------


def _cells(summary: dict, labels: Sequence[Any], Ks: Sequence[int]):
    """``(label, K, summary)`` of every method and K with runs, methods first."""
    for lab in labels:
        for K in Ks:
            if summary.get((K, lab)):
                yield lab, K, summary[(K, lab)]


def _float(value: Any) -> float | None:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def _fmt_time(v: float | None) -> str:
    if v is None:
        return "n/a"
    return f"{v:.3g} s" if v < 100 else f"{v:.0f} s"


def _fmt_sci(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2e}"


def _fmt_pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.0f}%"
