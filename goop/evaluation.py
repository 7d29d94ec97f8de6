"""Teams of policies on the same seeded episodes, compared in one table (``goop evaluate``).

    goop evaluate --scenario highway --perturb --teams standard --output-folder out/eval
    goop evaluate --scenario highway --perturb --output-folder out/eval \\
        --policies "planner=all=lexibr;learned=ambulance=sb3:models/ambulance_ppo.zip,car_0=scripted:yield,car_1=scripted:lane"

A *team* is ``NAME=ASSIGNMENTS`` (the assignments as ``goop rollout --policy`` takes them); teams
are separated by ``;``. ``--teams standard`` is the benchmark's set (:func:`standard_teams`):
``planner`` (every agent lexicographic IBR), ``planner+scripted`` (planner ambulance, scripted
cars), ``learned`` (the learned ambulance ``--ambulance-model``, scripted cars),
``learned+planner`` (learned ambulance, planner cars), ``scripted`` (lane-keeping ambulance,
scripted cars), and with ``--cars-model`` also ``planner+learned`` (planner ambulance, the learned
cars). Scripted cars: the first car yields (``scripted:yield``), the others keep their lane
(``scripted:lane``), as the shipped ambulance was trained. Every model file is checked before
anything runs.

Episode ``i`` of every team uses seed ``--seed + i`` (the same Monte Carlo variation with
``--perturb``), played by :func:`goop.episodes.play`; every agent's outcome (success, collision,
off road, timeout) and progress are the environment's (:mod:`goop_env.outcomes`). Defaults: with ``--perturb``, 50
held-out variations from seed :data:`HELD_OUT_SEED` (the seeds training never uses); without it,
20 episodes of the exact scenario. "Goal reached" and the time to goal are the environment's
(the first step whose segment passes within the goal tolerance, ``record.goal_step``).

Written into ``--output-folder``:

- ``episodes.csv``: one row per (team, episode) (with ``variation``, a fingerprint of the initial
  joint state, equal for every team on one seed), appended as each episode finishes, so an
  interrupted evaluation keeps them; a rerun with the same folder skips the episodes already
  there (same team name, assignments and planner options, scenario, perturb and seed) unless
  ``--overwrite``;
- ``summary.csv`` and ``summary.md``: per team, over its episodes (:func:`team_scores`): the
  crash rate (a collision or a centre beyond the hard limit, any vehicle), the collision and
  off-road rates, every agent's success rate and the ambulance's progress, each with its 95 %
  interval (:mod:`goop.scores`), the ambulance's time to goal [s] (mean over the episodes that
  reached it), every agent's mean per-level violation (summed over an episode, level 1 first), the
  decision time [ms] (wall time of the team's ``act`` calls in one step, all its agents together:
  mean and max over steps) and the planner fallbacks; then the ranking of the teams, crash rate
  first, then the ambulance's success rate, then its progress (never a sum that rewards stopping),
  and a per-agent lexicographic scorecard (crash rate, its success rate, level 1, level 2, ...),
  each compared at the first criterion where they differ by more than 1 % (relative, or 1e-6);
- ``summary.png``: the table as bar charts per team (:func:`goop.figures.evaluation_figure`):
  ambulance goal rate, collision rate, decision time, and every agent's per-level violations.

The Markdown table is also printed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from goop.results import ResultsCSV
from goop.scores import RTOL

__all__ = ["Team", "parse_teams", "standard_teams", "TEAM_PRESETS", "evaluate", "summarize", "scorecard",
           "summary_csv", "HELD_OUT_SEED", "HELD_OUT_EPISODES", "AMBULANCE_MODEL"]

HELD_OUT_SEED = 10_000
"""First seed of the held-out Monte Carlo variations: training seeds stay below it; ``goop train``'s
final evaluation and the published ``goop evaluate`` tables use seeds ``HELD_OUT_SEED, HELD_OUT_SEED + 1, ...``."""

HELD_OUT_EPISODES = 50
"""Held-out variations of a published evaluation (``goop evaluate --perturb``'s default)."""

AMBULANCE_MODEL = "models/ambulance_ppo.zip"
"""The shipped learned ambulance, the ``learned`` teams' default (``--ambulance-model``): PPO
warm-started by cloning ``scripted:overtake`` (docs/learning.md, docs/leaderboard.md)."""

TEAM_PRESETS = ("standard",)

_TEAM_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")


@dataclass(frozen=True)
class Team:
    """A named set of policy assignments (``{agent: "kind[:option]"}``)."""

    name: str
    assignments: dict[str, str]

    @property
    def spec(self) -> str:
        return ",".join(f"{a}={p}" for a, p in self.assignments.items())


def parse_teams(text: str, agents: Sequence[str]) -> list[Team]:
    """``"A=all=lexibr;B=ambulance=sb3:m.zip,car_0=scripted:yield,car_1=scripted:lane"`` -> teams."""
    from agents.base import parse_assignments

    teams: list[Team] = []
    for part in filter(None, (t.strip() for t in text.split(";"))):
        name, sep, spec = part.partition("=")
        name = name.strip()
        if not sep or not spec.strip() or "=" not in spec:
            raise ValueError(f"team {part!r} must look like NAME=AGENT=POLICY,... (e.g. planner=all=lexibr)")
        if not _TEAM_NAME.match(name):
            raise ValueError(f"team name {name!r} must be made of letters, digits and _.+-")
        if any(t.name == name for t in teams):
            raise ValueError(f"team name {name!r} given twice")
        teams.append(Team(name, parse_assignments(spec, list(agents))))
    if not teams:
        raise ValueError(f"--policies {text!r} names no team; expected NAME=AGENT=POLICY,...;NAME=...")
    return teams


def check_model_file(spec: str) -> None:
    """A policy ``spec`` backed by a model file (``sb3:PATH``, ``distilled:PATH``) names one that
    exists (``ValueError`` naming it otherwise); other specs pass. Cheap: nothing is compiled."""
    kind, _, path = spec.partition(":")
    if kind == "sb3" and path:
        from agents.learned import model_file

        model_file(path)
    elif kind == "distilled" and path:
        from agents.distilled import load_model

        load_model(path)  # a few numpy arrays and the config: the model's own checks


def standard_teams(scenario: Any, ambulance_model: str = AMBULANCE_MODEL, cars_model: str | None = None) -> list[Team]:
    """The benchmark's teams on ``scenario`` (module docstring), in the table's order; a model
    file that does not exist raises ``ValueError`` naming it."""
    ambulance = _ambulance(scenario)
    cars = [p.name for p in scenario.players if p.name != ambulance]
    if ambulance is None or not cars:
        raise ValueError(f"--teams standard needs an ambulance and cars; scenario {scenario.name!r} has "
                         f"{[(p.name, p.role) for p in scenario.players]}")
    learned = f"sb3:{ambulance_model}"
    # a goop distill network (.pt), or an SB3 zip
    learned_cars = None if cars_model is None else (
        f"{'distilled' if str(cars_model).endswith('.pt') else 'sb3'}:{cars_model}")
    for flag, spec in (("--ambulance-model", learned), ("--cars-model", learned_cars)):
        if spec is not None:
            try:
                check_model_file(spec)
            except ValueError as err:
                raise ValueError(f"{flag}: {err}") from None
    scripted = {car: "scripted:yield" if k == 0 else "scripted:lane" for k, car in enumerate(cars)}
    planned = {car: "lexibr" for car in cars}
    teams = [("planner", "lexibr", planned), ("planner+scripted", "lexibr", scripted),
             ("learned", learned, scripted), ("learned+planner", learned, planned),
             ("scripted", "scripted:lane", scripted)]
    if learned_cars is not None:
        teams.append(("planner+learned", "lexibr", {car: learned_cars for car in cars}))
    return [Team(name, {ambulance: amb, **others}) for name, amb, others in teams]


def evaluate(
    scenario: Any,
    teams: Sequence[Team],
    *,
    episodes: int,
    seed: int = 0,
    perturb: bool = False,
    folder: Path,
    overwrite: bool = False,
    progress: bool = True,
    policy_options: Mapping[str, Any] | None = None,
    scenario_label: str | None = None,
    workers: int = 1,
    backend: str = "process",
    ray_address: str | None = None,
) -> list[dict[str, Any]]:
    """Play every team on seeds ``seed .. seed + episodes - 1`` (:func:`goop.episodes.play`, on
    ``workers`` workers of ``backend``, :mod:`goop.backends`), appending a row per episode to
    ``folder/episodes.csv`` as it finishes (skipping rows already there); return this
    evaluation's rows, episode by episode, team by team."""
    from goop.backends import check_backend, execute

    check_backend(backend, workers)
    _BUILT.clear()  # (models and files may have changed since the last evaluation in this process)
    for team in teams:  # every model file exists, before any planner is compiled
        for spec in team.assignments.values():
            check_model_file(spec)
    label = scenario_label or scenario.name
    results = ResultsCSV(Path(folder) / "episodes.csv", _fields(scenario), _row_key)
    done = {} if overwrite else results.resume()
    seeds = [seed + i for i in range(episodes)]
    options = {k: v for k, v in dict(policy_options or {}).items() if v is not None}
    spec = {team.name: team.spec + (" " + json.dumps(options, sort_keys=True) if options else "") for team in teams}
    todo = [_Work(scenario, team, label, perturb, i, s, options, spec[team.name]) for i, s in enumerate(seeds)
            for team in teams if _key(team.name, spec[team.name], label, perturb, s) not in done]
    # every team's policies are resolved and built (models loaded, problems compiled) before the
    # first episode, so a bad policy or option costs nothing and writes nothing
    for work in {w.team.name: w for w in todo}.values():
        _built(work)
    if overwrite and results.path.exists():
        results.path.unlink()
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="evaluate", unit="episode")
    with results.appender() as append:
        for row in execute(_play_row, todo, workers=workers, backend=backend, ray_address=ray_address):
            append(row)
            done[_row_key(row)] = row
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return [done[_key(t.name, spec[t.name], label, perturb, s)] for s in seeds for t in teams]


def team_scores(rows: Sequence[Mapping[str, Any]], scenario: Any) -> dict[str, Any]:
    """The scores of one team's episode rows: ``episodes``; the rates (:func:`goop.scores.rate`,
    with 95 % intervals) of ``crash`` (a collision or a centre beyond the hard limit, any vehicle),
    ``collision`` and ``off_road`` episodes; per agent its ``success`` rate and mean ``progress``
    (:func:`goop.scores.mean`, bootstrap interval); and the ranking's ``crash_rate``,
    ``success_rate`` and ``progress`` (the ambulance's, or the first agent's without one)."""
    from goop.scores import mean, rate

    n = len(rows)
    out: dict[str, Any] = {"episodes": n}
    for what in ("crash", "collision", "off_road"):
        out[what] = rate(sum(int(_f(r[what])) for r in rows), n)
    for a in scenario.agents:
        out[f"{a}_success"] = rate(sum(r[f"{a}_outcome"] == "success" for r in rows), n)
        out[f"{a}_progress"] = mean([_f(r[f"{a}_progress"]) for r in rows])
    main = _ambulance(scenario) or scenario.agents[0]
    out.update(crash_rate=out["crash"], success_rate=out[f"{main}_success"], progress=out[f"{main}_progress"])
    return out


def summarize(rows: Sequence[Mapping[str, Any]], teams: Sequence[Team], scenario: Any,
              command: str | None = None) -> tuple[str, list[dict[str, Any]]]:
    """The comparison table (Markdown text, and rows for ``summary.csv``: point estimates and
    ``_low``/``_high`` interval ends) and the ranking: teams ordered by crash rate, then the
    ambulance's success rate, then its progress (:func:`goop.scores.rank`)."""
    from goop.scores import rank

    agents = scenario.agents
    levels = {p.name: list(p.preference.names) for p in scenario.players}
    ambulance = _ambulance(scenario)
    table: list[dict[str, Any]] = []
    scores: list[dict[str, Any]] = []
    for team in teams:
        mine = [r for r in rows if r["team"] == team.name]
        score = team_scores(mine, scenario)
        scores.append({"team": team.name, **score})
        entry: dict[str, Any] = {"team": team.name, "policies": team.spec, "episodes": len(mine)}
        for key in ("crash", "collision", "off_road"):
            entry.update(_estimate_columns(f"{key}_rate", score[key]))
        for a in agents:
            entry.update(_estimate_columns(f"{a}_success_rate", score[f"{a}_success"]))
            entry.update(_estimate_columns(f"{a}_progress", score[f"{a}_progress"]))
        if ambulance:
            times = [_f(r["ambulance_time_to_goal"]) for r in mine if r["ambulance_time_to_goal"] not in ("", None)]
            entry["ambulance_goal_rate"] = _mean(_f(r[f"{ambulance}_goal_reached"]) for r in mine)
            entry["ambulance_time_to_goal"] = _mean(times) if times else float("nan")
            entry["ambulance_min_goal_distance"] = _mean(_f(r["ambulance_min_goal_distance"]) for r in mine)
        for a in agents:
            for k, name in enumerate(levels[a], 1):
                col = f"{a}_L{k}_{name}"
                entry[col] = _mean(_f(r[col]) for r in mine)
        entry["decide_ms_mean"] = _mean(_f(r["decide_ms_mean"]) for r in mine)
        entry["decide_ms_max"] = max((_f(r["decide_ms_max"]) for r in mine), default=float("nan"))
        entry["fallbacks"] = int(sum(_f(r["fallbacks"]) for r in mine))
        table.append(entry)
    main = ambulance or agents[0]
    lines = []
    if command:
        lines += [f"`{command}`", ""]
    header = ["team", "episodes", "crash rate", "collision", "off road", f"{main} success", f"{main} progress"]
    header += [f"{a} success" for a in agents if a != main]
    if ambulance:
        header += ["amb. time to goal [s]"]
    header += [f"{a} violations ({' / '.join(levels[a])})" for a in agents]
    header += ["decision [ms] mean / max", "fallbacks"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for e, score in zip(table, scores):
        cells = [e["team"], str(e["episodes"]), score["crash"].text(), score["collision"].text(),
                 score["off_road"].text(), score[f"{main}_success"].text(), score[f"{main}_progress"].text()]
        cells += [score[f"{a}_success"].text() for a in agents if a != main]
        if ambulance:
            cells += [_fmt(e["ambulance_time_to_goal"], 2)]
        cells += [" / ".join(_fmt_g(e[f"{a}_L{k}_{n}"]) for k, n in enumerate(levels[a], 1)) for a in agents]
        cells += [f"{_fmt(e['decide_ms_mean'], 2)} / {_fmt(e['decide_ms_max'], 1)}", str(e["fallbacks"])]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Rates with 95 % Wilson intervals, progress with 95 % bootstrap intervals.", "",
              "Policies: " + "; ".join(f"**{t.name}** = `{t.spec}`" for t in teams), ""]
    ranking, decided = rank(scores)
    lines += [f"Ranking (crash rate, then {main} success rate, then {main} progress): **{ranking}** "
              f"(decided by {decided.replace('_', ' ')})", ""]
    lines += ["Lexicographic scorecard (per agent, teams ranked on crash rate, its success rate, then level 1, "
              f"level 2, ...; ties within {RTOL:.0%}):", "", "| agent | ranking | decided at |", "|---|---|---|"]
    for a, (ranking, decided) in scorecard(table, scenario).items():
        lines.append(f"| {a} | {ranking} | {decided} |")
    return "\n".join(lines) + "\n", table


def scorecard(table: Sequence[Mapping[str, Any]], scenario: Any) -> dict[str, tuple[str, str]]:
    """Per agent: the teams ranked lexicographically (``"A > B = C"``) on crash rate, the agent's
    success rate, then its levels' mean violations, and the criterion that separated the first
    two (``"crash rate"``, ``"success"``, ``"L1 reach_goal"``, ... or ``"tie"``)."""
    from goop.scores import rank

    out: dict[str, tuple[str, str]] = {}
    for p in scenario.players:
        criteria = [("crash rate", "crash_rate", "min"), ("success", f"{p.name}_success_rate", "max")] + [
            (f"L{k} {n}", f"{p.name}_L{k}_{n}", "min") for k, n in enumerate(p.preference.names, 1)]
        ranking, decided = rank(table, [(col, better) for _, col, better in criteria])
        out[p.name] = (ranking, next((label for label, col, _ in criteria if col == decided), "tie"))
    return out


def summary_csv(table: Sequence[Mapping[str, Any]]) -> str:
    """The rows of :func:`summarize`'s table as CSV text (``summary.csv``)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(table[0]) if table else ["team"])
    writer.writeheader()
    writer.writerows(table)
    return buffer.getvalue()


# -- helpers --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Work:
    """One episode to play: the team on ``seed`` (episode ``index``), as :func:`evaluate` plays it."""

    scenario: Any
    team: Team
    label: str
    perturb: bool
    index: int
    seed: int
    options: Mapping[str, Any]
    spec: str  # the team's assignments with the planner options, as its rows record them


_BUILT: dict[tuple[str, str], tuple[Any, dict[str, Any]]] = {}  # per process: (scenario, team) -> (env, policies)


def _built(work: _Work) -> tuple[Any, dict[str, Any]]:
    """The environment and the team's policies of ``work``, built once per process."""
    from agents.base import make_policies
    from goop_env.env import GoopEnv

    key = (json.dumps(work.scenario.to_dict(), sort_keys=True), work.spec)
    if key not in _BUILT:
        env = GoopEnv(work.scenario, perturb=work.perturb)
        _BUILT[key] = (env, make_policies(env, work.team.assignments, **work.options))
    return _BUILT[key]


def _play_row(work: _Work) -> dict[str, Any]:
    """Play one episode of :func:`evaluate` and return its row."""
    from goop.episodes import play

    env, policies = _built(work)
    (episode,) = play(env, policies, [work.seed], perturb=work.perturb, names=work.team.assignments)
    row = _row(work.scenario, episode, work.team, work.label, work.perturb, work.index)
    row["policies"] = work.spec  # with the planner options, if any
    return row


def _ambulance(scenario: Any) -> str | None:
    return next((p.name for p in scenario.players if p.role == "ambulance"), None)


def _fields(scenario: Any) -> list[str]:
    fields = ["team", "policies", "scenario", "perturb", "episode", "seed", "variation", "steps", "crash", "collision",
              "off_road", "terminated"]
    for a in scenario.agents:
        fields += [f"{a}_outcome", f"{a}_progress", f"{a}_return", f"{a}_goal_reached"]
    fields += ["ambulance_time_to_goal", "ambulance_min_goal_distance"]
    fields += [f"{p.name}_L{k}_{n}" for p in scenario.players for k, n in enumerate(p.preference.names, 1)]
    return fields + ["decide_ms_mean", "decide_ms_max", "fallbacks", "wall_time"]


def _key(team: str, spec: str, scenario: str, perturb: Any, seed: Any) -> tuple[str, ...]:
    """An episode's identity: team name, assignments with planner options, scenario, perturb, seed."""
    return (str(team), str(spec), str(scenario), str(perturb), str(seed))


def _row_key(row: Mapping[str, Any]) -> tuple[str, ...]:
    return _key(row["team"], row["policies"], row["scenario"], row["perturb"], row["seed"])


def _row(scenario: Any, episode: Any, team: Team, label: str, perturb: bool, index: int) -> dict[str, Any]:
    record = episode.record
    row: dict[str, Any] = {
        "team": team.name, "policies": team.spec, "scenario": label, "perturb": str(bool(perturb)),
        "episode": index, "seed": episode.seed, "variation": episode.variation, "steps": episode.steps,
        "crash": int(episode.crashed), "collision": int(episode.collision), "off_road": int(episode.off_road),
        "terminated": int(record.terminated),
    }
    for a in record.agents:
        row[f"{a}_outcome"] = episode.outcome[a]
        row[f"{a}_progress"] = f"{episode.progress[a]:.6g}"
        row[f"{a}_return"] = f"{episode.return_[a]:.6g}"
        row[f"{a}_goal_reached"] = int(record.goal_reached[a])
    row["ambulance_time_to_goal"], row["ambulance_min_goal_distance"] = "", ""
    amb = _ambulance(scenario)
    if amb:
        time_to_goal = episode.time_to_goal.get(amb)
        row["ambulance_time_to_goal"] = "" if time_to_goal is None else f"{time_to_goal:.3f}"
        row["ambulance_min_goal_distance"] = f"{episode.closest[amb]:.3f}"
    for a, totals in episode.violations.items():
        for k, (name, v) in enumerate(zip(record.preferences[a], totals), 1):
            row[f"{a}_L{k}_{name}"] = f"{v:.6g}"
    row["decide_ms_mean"], row["decide_ms_max"] = (f"{v:.4f}" for v in episode.decide_ms)
    row["fallbacks"] = episode.fallbacks
    row["wall_time"] = f"{episode.wall_time:.3f}"
    return row


def _estimate_columns(name: str, estimate: Any) -> dict[str, float]:
    """``{name: value, name_low: low, name_high: high}`` of a :class:`goop.scores.Estimate`."""
    return {name: estimate.value, f"{name}_low": estimate.low, f"{name}_high": estimate.high}


def _f(value: Any) -> float:
    return float(value) if value not in ("", None) else float("nan")


def _mean(values: Any) -> float:
    values = list(values)
    return sum(values) / len(values) if values else float("nan")


def _fmt(value: float, digits: int) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _fmt_g(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.4g}"
