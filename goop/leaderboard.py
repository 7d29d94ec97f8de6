"""The leaderboard (``goop leaderboard``): every entry on every task, on the fixed held-out test
seeds, scored as the field reports it, written to ``docs/leaderboard.md`` and a figure.

    goop leaderboard                                  # every task and entry, 100 episodes each
    goop leaderboard --tasks highway city --entries planner ppo --workers 2
    goop leaderboard --quick                          # 5 episodes, two tasks: a smoke run

A **task** is a built-in scenario (:data:`TASKS`: the paper's ``highway`` and ``city`` and the
levels of :data:`goop_env.scenarios.LEVELS`); an **entry** (:data:`ENTRIES`) is the team that
plays it: who drives the ambulance and who drives the cars (the task's option: scripted cars, the
first yielding, the others keeping their lane, unless the entry drives the cars). A learned entry
names one model file per training seed; each model is played as its own team, and the entry's
scores are interquartile means over its models of their rates over the episodes, with 95 %
two-level bootstrap intervals over models and episodes (:func:`goop.scores.iqm`); an entry with
one model reports that model's rates (its interval from the episodes alone). The **ceiling** is the
ambulance alone at its limits (full throttle, no steering, its top speed): by construction it never
crashes, succeeds and has progress 1; its row gives its time to the goal line over the same
variations.

Episodes are played by :func:`goop.evaluation.evaluate` (one row per episode in
``<output-folder>/<task>/episodes.csv``, resumable: a rerun plays only what is missing, so an
interrupted run keeps what it finished), on ``--workers`` workers of ``--backend`` (a Ray cluster
with ``--backend ray``). Each entry's command, commit and wall time (the sum of its episodes'
wall times) go in ``<output-folder>/entries.json`` and on the page.

Teams are ranked lexicographically: crash rate (collision or off road, any vehicle), then the
ambulance's success rate, then its progress (:func:`goop.scores.rank`).
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from goop.evaluation import HELD_OUT_SEED

__all__ = ["Entry", "ENTRIES", "TASKS", "TEST_SEED", "TEST_EPISODES", "run_leaderboard", "entry_teams", "entry_scores",
           "write_page", "task_table"]

TEST_SEED = HELD_OUT_SEED
"""The first held-out test seed: training never uses it."""

TEST_EPISODES = 100
"""Held-out variations per task and team."""

TASKS = ("highway", "city", "highway-wide", "highway-traffic", "highway-dense")
"""The leaderboard's tasks, the paper's first."""

@dataclass(frozen=True)
class Entry:
    """A leaderboard entry: ``ambulance`` and ``cars`` are policy names (``{model}`` stands for each
    of ``models``, one per training seed); ``note`` says how it was made."""

    name: str
    ambulance: str
    cars: str = "scripted"  # "scripted": car_0 yields, the others keep their lane
    models: tuple[str, ...] = ()
    note: str = ""
    trained_on: str = "highway"

    @property
    def learned(self) -> bool:
        return bool(self.models)


def _five_seeds(first: str) -> tuple[str, ...]:
    """A learned entry's model files: ``first`` (training seed 0) and its ``_seed1`` .. ``_seed4``
    beside it (``models/ambulance_ppo.zip`` -> ``models/ambulance_ppo_seed1.zip``, ...)."""
    path = Path(first)
    return (first, *(str(path.with_name(f"{path.stem}_seed{k}{path.suffix}")) for k in range(1, 5)))


ENTRIES: tuple[Entry, ...] = (
    Entry("ceiling", "ceiling", note="the ambulance alone at its limits (computed, not played)"),
    Entry("scripted", "scripted:lane", note="lane keeping at its top speed behind the car ahead"),
    Entry("scripted-overtake", "scripted:overtake",
          note="lane keeping at its top speed, passing in the oncoming lane once it is clear"),
    Entry("planner", "lexibr", note="lexicographic IBR over time, the scenario's planner settings"),
    Entry("ppo", "sb3:{model}", models=_five_seeds("models/ambulance_ppo.zip"),
          note="goop train --algo ppo --bc-expert scripted:overtake (training seeds 0 to 4)"),
    Entry("ppo-partners", "sb3:{model}", models=_five_seeds("models/ambulance_ppo_partners.zip"),
          note="the ppo recipe, then DAgger among planner cars as well (--bc-partners car_0=lexibr,car_1=lexibr; "
               "training seeds 0 to 4)"),
    Entry("dqn", "sb3:{model}", models=_five_seeds("models/ambulance_dqn.zip"),
          note="goop train --algo dqn, meta-actions (training seeds 0 to 4)"),
    Entry("distilled", "distilled:{model}", models=_five_seeds("models/ambulance_distilled.pt"),
          note="goop distill: the planner distilled into a network (--seed 0, 1500, 3000, 4500, 6000: disjoint episodes)"),
    Entry("planner+ppo-cars", "lexibr", cars="sb3:{model}", models=_five_seeds("models/cars_ppo.zip"),
          note="the planner ambulance among the shared-PPO cars (goop train-shared, training seeds 0 to 4)"),
)
"""The entries, in the page's order."""


def entry_teams(entry: Entry, scenario: Any) -> list[Any]:
    """The teams (:class:`goop.evaluation.Team`) that play ``entry`` on ``scenario``: one per
    model (named ``entry[stem@hash]``, the hash of the model file's bytes: a retrained model is a
    new team, not the old one's resumed episodes), or the one team of an entry without models."""
    from goop.evaluation import Team

    cars = [p.name for p in scenario.players if p.role != "ambulance"]
    ambulance = next(p.name for p in scenario.players if p.role == "ambulance")
    teams = []
    for model in entry.models or (None,):
        def fill(spec: str) -> str:
            return spec.replace("{model}", model) if model else spec

        if entry.cars == "scripted":
            car_specs = {c: "scripted:yield" if k == 0 else "scripted:lane" for k, c in enumerate(cars)}
        else:
            car_specs = {c: fill(entry.cars) for c in cars}
        name = entry.name if model is None else f"{entry.name}[{Path(model).stem}@{_fingerprint(model)}]"
        teams.append(Team(name, {ambulance: fill(entry.ambulance), **car_specs}))
    return teams


def run_leaderboard(tasks: Sequence[str] = TASKS, entries: Sequence[str] | None = None, *,
                    episodes: int = TEST_EPISODES, folder: str | Path = "results/leaderboard",
                    page: str | Path | None = "docs/leaderboard.md", workers: int = 1, backend: str = "process",
                    ray_address: str | None = None, progress: bool = True, command: str = "goop leaderboard"
                    ) -> dict[str, list[dict[str, Any]]]:
    """Play (or resume) every entry on every task and write the page (``page``, and its figure
    beside it as ``.png``; None: no page); return per task the entries' scores (rows of
    :func:`entry_scores`)."""
    from goop.evaluation import check_model_file, evaluate
    from goop.scenarios import resolve_scenario
    from goop_env.files import atomic_write_text

    chosen = [e for e in ENTRIES if entries is None or e.name in entries]
    unknown = sorted(set(entries or ()) - {e.name for e in ENTRIES})
    if unknown:
        raise ValueError(f"unknown leaderboard entr{'y' if len(unknown) == 1 else 'ies'} {unknown}; expected "
                         f"{[e.name for e in ENTRIES]}")
    scenarios = {t: resolve_scenario(t) for t in tasks}  # a bad task fails before anything runs
    for entry in chosen:
        for model in entry.models:
            check_model_file(("distilled:" if model.endswith(".pt") else "sb3:") + model)
    folder = Path(folder)
    entries_file = folder / "entries.json"
    recorded = json.loads(entries_file.read_text()) if entries_file.exists() else {}
    out: dict[str, list[dict[str, Any]]] = {}
    for task, scenario in scenarios.items():
        scored = []
        for entry in chosen:
            if entry.name == "ceiling":
                scored.append(_ceiling(entry, scenario, episodes))
                continue
            teams = entry_teams(entry, scenario)
            before = _rows_of(folder / task / "episodes.csv", teams)
            rows = evaluate(scenario, teams, episodes=episodes, seed=TEST_SEED, perturb=True, folder=folder / task,
                            progress=progress, workers=workers, backend=backend, ray_address=ray_address)
            key = f"{task}/{entry.name}"
            if len(rows) > before or key not in recorded:  # this run played (some of) it
                recorded[key] = {"command": command, "commit": _commit(),
                                 "wall_time": sum(float(r["wall_time"]) for r in rows)}
            scored.append({**entry_scores(entry, teams, rows, scenario), **recorded[key]})
        out[task] = scored
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(entries_file, json.dumps(recorded, indent=2, sort_keys=True) + "\n")
    if page is not None:
        write_page(out, Path(page), episodes)
    return out


def entry_scores(entry: Entry, teams: Sequence[Any], rows: Sequence[dict[str, Any]], scenario: Any) -> dict[str, Any]:
    """An entry's scores on one task from its teams' episode rows: ``crash_rate``,
    ``success_rate``, ``progress`` (the ambulance's), ``cars_success`` (every car succeeded), each
    a :class:`goop.scores.Estimate` (the IQM over the entry's models, :func:`goop.scores.iqm`), and
    ``models``, ``episodes``."""
    from goop.scores import iqm

    ambulance = next(p.name for p in scenario.players if p.role == "ambulance")
    cars = [p.name for p in scenario.players if p.role != "ambulance"]
    per_team = [[r for r in rows if r["team"] == t.name] for t in teams]
    n = min(len(t) for t in per_team)

    def matrix(value: Any) -> np.ndarray:
        return np.array([[float(value(r)) for r in team[:n]] for team in per_team])

    return {
        "entry": entry.name, "note": entry.note, "models": len(entry.models), "episodes": n,
        "zero_shot": entry.learned and entry.trained_on != scenario.name,
        "crash_rate": iqm(matrix(lambda r: int(r["crash"]))),
        "success_rate": iqm(matrix(lambda r: r[f"{ambulance}_outcome"] == "success")),
        "progress": iqm(matrix(lambda r: r[f"{ambulance}_progress"])),
        "cars_success": iqm(matrix(lambda r: all(r[f"{c}_outcome"] == "success" for c in cars))),
        "time_to_goal": _mean_time(r["ambulance_time_to_goal"] for team in per_team for r in team[:n]),
    }


def write_page(scores: dict[str, list[dict[str, Any]]], page: Path, episodes: int) -> None:
    """``page`` (Markdown) and its figure (``page`` with ``.png``)."""
    from goop.figures import leaderboard_figure, save_figure
    from goop.scores import rank
    from goop_env.files import atomic_write_text

    lines = ["# Leaderboard", "",
             f"Every entry on every task, on the {episodes} held-out test variations (seeds {TEST_SEED}.."
             f"{TEST_SEED + episodes - 1}, `perturb=True`), made by `goop leaderboard` (`goop/leaderboard.py`). "
             "Teams are ranked by crash rate (a collision or a centre beyond the hard limit, any vehicle), then the "
             "ambulance's success rate (it crosses its goal line without a crash), then its progress (0..1, the "
             "distance it gains over what it alone at its limits gains). Learned entries: interquartile mean over "
             "their models (training seeds) of the per-model rates, 95 % two-level bootstrap intervals; other "
             "entries: one team, intervals over the episodes. The cars are scripted (car_0 yields, the others keep "
             "their lane) unless the entry drives them.", "",
             f"![leaderboard]({page.with_suffix('.png').name})", "", "## Tasks", ""]
    lines += task_table({task: rows for task, rows in scores.items()})
    lines += ["", "Success: the ambulance crosses its goal line within the game without a crash; a car does not "
              "crash and keeps its top preference level throughout (`goop_env.outcomes`). Headroom: the planner "
              "ambulance with the scripted cars below the ceiling (success under 1 or crashes).", ""]
    for task, rows in scores.items():
        ranking, decided = rank([{**r, "team": r["entry"]} for r in rows])
        lines += [f"## {task}", "", f"Ranking: **{ranking}** (decided by {decided.replace('_', ' ')}).", "",
                  "| entry | models | crash rate | ambulance success | ambulance progress | cars succeed | "
                  "time to goal [s] | how it was made | commit | wall time [s] |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        commands = []
        for r in rows:
            made = r["note"] + (" (zero-shot: trained on highway)" if r.get("zero_shot") else "")
            if "command" in r and r["command"] not in commands:
                commands.append(r["command"])
            commit, wall = (r["commit"], f"{r['wall_time']:.0f}") if "command" in r else ("–", "–")
            lines.append(f"| {r['entry']} | {r['models'] or '–'} | {r['crash_rate'].text()} | "
                         f"{r['success_rate'].text()} | {r['progress'].text()} | {r['cars_success'].text()} | "
                         f"{_fmt(r['time_to_goal'])} | {made} | {commit} | {wall} |")
        lines += ["", "Made by " + ", ".join(f"`{c}`" for c in commands) + ".", ""]
    atomic_write_text(page, "\n".join(lines))
    save_figure(leaderboard_figure(scores), page.with_suffix(".png"))


def task_table(scores: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The tasks' Markdown table: ID, road, players, game length, preference orders, the ceiling's
    time to the goal line and whether the planner with scripted cars leaves headroom."""
    from goop.scenarios import resolve_scenario
    from goop_env import REGISTERED_IDS

    ids = {v: k for k, v in REGISTERED_IDS.items()}
    lines = ["| task | ID | road | players | game [s] | ambulance's order | cars' order | ceiling: time to goal [s] "
             "| headroom |", "|---|---|---|---|---|---|---|---|---|"]
    for task, rows in scores.items():
        s = resolve_scenario(task)
        cars = [p for p in s.players if p.role == "car"]
        road = (f"{s.road.layout.replace('_', '-')}, {s.road.lane_width:g} m lanes, verge {s.road.verge:g} m"
                + (f", pavement {s.road.pavement:g} m" if s.road.pavement else ""))
        by = {r["entry"]: r for r in rows}
        ceiling, planner = by.get("ceiling"), by.get("planner")
        headroom = "–" if planner is None else (
            "yes" if planner["success_rate"].value < 1.0 or planner["crash_rate"].value > 0.0 else "no")
        lines.append(f"| {task} | `{ids.get(task, '–')}` | {road} | ambulance + {len(cars)} cars | {s.T_g * s.dt:g} | "
                     f"{' > '.join(s.player('ambulance').preference.names)} | {' > '.join(cars[0].preference.names)} | "
                     f"{_fmt(ceiling['time_to_goal']) if ceiling else '–'} | {headroom} |")
    return lines


# -- helpers --------------------------------------------------------------------------------


def _ceiling(entry: Entry, scenario: Any, episodes: int) -> dict[str, Any]:
    """The ceiling's row: no crash, success and progress 1 by construction (every built-in task's
    goal is reachable, ``tests/test_scenarios.py``); its time to the goal line on each variation."""
    from goop.scores import Estimate
    from goop_env.env import seeded_rng
    from goop_env.outcomes import remaining
    from goop_env.preferences import goal_test

    model = scenario.make_model()
    road = scenario.make_road()
    p = scenario.player("ambulance")
    direction = float(road.directions[p.lane])
    times = []
    for seed in range(TEST_SEED, TEST_SEED + episodes):
        varied = scenario.sample(seeded_rng(seed)).player("ambulance")
        start = model.state_from_velocity(*varied.position, *varied.velocity)
        tolerance = p.preference.goal_tolerance
        need = remaining(goal_test(float(start[0]), p.goal[0], direction, tolerance)[0], tolerance)
        steps = next(k for k in range(scenario.T_g + 1)
                     if model.full_throttle_travel(float(model.speed(start)), k, p.max_speed) >= need)
        times.append(steps * scenario.dt)
    one, zero = Estimate(1.0, 1.0, 1.0), Estimate(0.0, 0.0, 0.0)
    return {"entry": entry.name, "note": entry.note, "models": 0, "episodes": episodes, "zero_shot": False,
            "crash_rate": zero, "success_rate": one, "progress": one, "cars_success": Estimate(*(float("nan"),) * 3),
            "time_to_goal": float(np.mean(times))}


def _fingerprint(model: str) -> str:
    """The first 8 hex digits of the SHA-1 of the model file (``.zip`` may be left out)."""
    import hashlib

    from agents.learned import model_file

    path = Path(model) if model.endswith(".pt") else model_file(model)
    return hashlib.sha1(path.read_bytes()).hexdigest()[:8]


def _rows_of(path: Path, teams: Sequence[Any]) -> int:
    """How many episode rows of ``teams`` the evaluation file ``path`` already holds."""
    import csv

    if not path.exists():
        return 0
    names = {t.name for t in teams}
    with path.open(newline="") as f:
        return sum(row.get("team") in names for row in csv.DictReader(f))


def _mean_time(values: Any) -> float:
    times = [float(v) for v in values if v not in ("", None)]
    return float(np.mean(times)) if times else float("nan")


def _fmt(value: float) -> str:
    return "–" if value != value else f"{value:.1f}"


def _commit() -> str:
    """The short commit of the working tree (``+`` when it has uncommitted changes), or ``?``."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
                                cwd=Path(__file__).parent).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True, cwd=Path(__file__).parent).stdout.strip()
        return commit + ("+" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "?"
