"""The planner among vehicles it does not control: crashes, success and fallbacks per team and task.

Plays every team of :data:`TEAMS` on its tasks over the held-out variations (seeds 10 000 ..,
``--episodes`` of them, perturbed), with the planner's options of ``--label`` (``current``: the
defaults), appending one JSON line per episode to ``--out`` as it ends (a rerun skips the episodes
already there, so an interrupted run resumes), then writes the table of every label in the file
into ``--doc`` (crash and success rates with 95 % Wilson intervals, the ambulance's progress, the
player-stages with a fallback and the planner's CPU per stage):

    python scripts/planner_safety.py --episodes 100
    python scripts/planner_safety.py --episodes 100 --label no-contingency --planner-options '{"contingency": []}'

Another version of the code is measured with ``PYTHONPATH=<its tree>`` and its own ``--label``
(the table of docs/planner-safety.md has the commit before the contingency planner beside the
current one). ``--quick``: 5 episodes per team and task, nothing written to ``--doc``. ``--teams``
(their numbers in :data:`TEAMS`, from 1) and ``--tasks`` play a part of them, e.g. to tune on the
tuning variations (``--first-seed 0``) with their own ``--out`` and ``--doc``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SCRIPTED = "car_0=scripted:yield,car_1=scripted:lane"
TEAMS = {  # name: (assignments, tasks)
    "planner + scripted (yield, lane)": (f"ambulance=lexibr,{SCRIPTED}", ("highway", "city", "overtake")),
    "planner + scripted (lane, lane)": ("ambulance=lexibr,car_0=scripted:lane,car_1=scripted:lane",
                                        ("highway", "city", "overtake")),
    "planner (all)": ("all=lexibr", ("highway", "city", "overtake")),
    "planner + learned cars": ("ambulance=lexibr,car_0=sb3:models/cars_ppo.zip,car_1=sb3:models/cars_ppo.zip",
                               ("highway",)),
    "learned ambulance + planner cars": ("ambulance=sb3:models/ambulance_dqn.zip,car_0=lexibr,car_1=lexibr",
                                         ("highway",)),
    "learned ambulance (PPO) + planner cars": ("ambulance=sb3:models/ambulance_ppo.zip,car_0=lexibr,car_1=lexibr",
                                               ("highway",)),
    "learned ambulance (PPO, DAgger among planner cars) + planner cars": (
        "ambulance=sb3:models/ambulance_ppo_partners.zip,car_0=lexibr,car_1=lexibr", ("highway",)),
}
FIRST_SEED = 10_000  # goop.evaluation.HELD_OUT_SEED (not imported: older trees are measured too)


def _stage_stats(record) -> tuple[int, int, list[float]]:
    """Player-stages, those with a fallback, and the CPU [s] of each stage, of the planners of a record."""
    seen, players, fallen, cpu = set(), 0, 0, []
    for stats in record.policy_stats.values():
        if not isinstance(stats, dict) or "stages" not in stats or tuple(stats["controlled"]) in seen:
            continue
        seen.add(tuple(stats["controlled"]))
        for stage in stats["stages"]:
            players += len(stats["controlled"])
            fallen += len(stage.get("fallbacks") or [])
            cpu.append(float(stage["cpu_time"]))
    return players, fallen, cpu


def run(out: Path, label: str, episodes: int, options: dict, first_seed: int = FIRST_SEED,
        teams: Sequence[str] = tuple(TEAMS), tasks: Sequence[str] | None = None) -> None:
    from agents.base import make_policies, parse_assignments
    from goop.episodes import play
    from goop_env.env import GoopEnv

    done = set()
    if out.exists():
        for line in out.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            done.add((row["label"], row["team"], row["task"], row["seed"]))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    for team in teams:
        assignments, team_tasks = TEAMS[team]
        for task in team_tasks:
            if tasks is not None and task not in tasks:
                continue
            seeds = [s for s in range(first_seed, first_seed + episodes) if (label, team, task, s) not in done]
            if not seeds:
                continue
            env = GoopEnv(task, perturb=True)
            policies = make_policies(env, parse_assignments(assignments, env.possible_agents), **options)
            for episode in play(env, policies, seeds, perturb=True, progress=f"{label}: {team} on {task}"):
                players, fallen, cpu = _stage_stats(episode.record)
                row = dict(label=label, team=team, task=task, seed=episode.seed, outcome=dict(episode.outcome),
                           progress=episode.progress["ambulance"], crashed=episode.crashed,
                           player_stages=players, fallbacks=fallen, cpu_per_stage=sum(cpu) / max(len(cpu), 1),
                           stages=len(cpu), options=options, commit=commit, time=time.time())
                with out.open("a") as f:
                    f.write(json.dumps(row) + "\n")


def table(out: Path) -> str:
    from goop.scores import mean, rate

    rows = [json.loads(line) for line in out.read_text().splitlines() if line.strip()]
    labels = list(dict.fromkeys(r["label"] for r in rows))
    lines = ["| team | task | code | episodes | crash | success (ambulance) | progress | fallbacks / player-stages "
             "| CPU per stage [ms] |", "|---|---|---|---|---|---|---|---|---|"]
    for team, (_, tasks) in TEAMS.items():
        for task in tasks:
            for label in labels:
                mine = [r for r in rows if r["label"] == label and r["team"] == team and r["task"] == task]
                if not mine:
                    continue
                n = len(mine)
                crash = rate(sum(r["crashed"] for r in mine), n)
                success = rate(sum(r["outcome"]["ambulance"] == "success" for r in mine), n)
                progress = mean([r["progress"] for r in mine])
                players, fallen = sum(r["player_stages"] for r in mine), sum(r["fallbacks"] for r in mine)
                stages = sum(r["stages"] for r in mine)
                cpu = sum(r["cpu_per_stage"] * r["stages"] for r in mine) / max(stages, 1)
                lines.append(f"| {team} | {task} | {label} | {n} | {crash.text()} | {success.text()} | "
                             f"{progress.text()} | {fallen} / {players} ({fallen / max(players, 1):.1%}) | "
                             f"{1e3 * cpu:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--label", default="current")
    parser.add_argument("--first-seed", type=int, default=FIRST_SEED,
                        help=f"the first variation (default {FIRST_SEED}, the held-out ones; 0 ..: the tuning ones)")
    parser.add_argument("--planner-options", default="{}", help="JSON: the planners' options (PlannerConfig fields)")
    parser.add_argument("--out", default="results/planner_safety.jsonl")
    parser.add_argument("--doc", default="docs/planner-safety-table.md")
    parser.add_argument("--quick", action="store_true", help="5 episodes per team and task; no table written")
    parser.add_argument("--teams", default=None,
                        help="comma-separated numbers (1 ..) of the teams of TEAMS to play (default: all)")
    parser.add_argument("--tasks", default=None, help="comma-separated tasks to play (default: each team's)")
    args = parser.parse_args(argv)
    names = list(TEAMS)
    teams = names
    if args.teams is not None:
        try:
            teams = [names[int(k) - 1] for k in args.teams.split(",")]
            if any(int(k) < 1 for k in args.teams.split(",")):
                raise IndexError
        except (ValueError, IndexError):
            listing = "; ".join(f"{k}: {n}" for k, n in enumerate(names, 1))
            raise SystemExit(f"--teams must be numbers of teams 1 .. {len(names)} ({listing}), got {args.teams!r}")
    tasks = None if args.tasks is None else args.tasks.split(",")
    try:
        options = json.loads(args.planner_options)
    except json.JSONDecodeError as err:
        raise SystemExit(f"--planner-options must be JSON, got {args.planner_options!r}: {err}")
    if not isinstance(options, dict):
        raise SystemExit(f"--planner-options must be a JSON object, got {args.planner_options!r}")
    out = Path(args.out)
    if args.quick:
        out = out.with_name(out.stem + "_quick.jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    run(out, args.label, 5 if args.quick else args.episodes, options, args.first_seed, teams, tasks)
    text = table(out)
    print(text)
    if not args.quick:
        command = "python scripts/planner_safety.py " + " ".join(argv if argv is not None else sys.argv[1:])
        Path(args.doc).write_text(f"<!-- written by `{command}` from {out} -->\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
