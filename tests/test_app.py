"""The application layer (``goop``): goal reached as the environment says, the resumable CSV, the
planner flags declared once, the train flags derived from TrainConfig, light imports, the one
writer for the Table I outputs."""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from goop.cli import build_parser, main
from goop.results import ResultsCSV

ROOT = Path(__file__).resolve().parents[1]


def _fast_ambulance_scenario(goal_x: float):
    """highway with the ambulance at 25 m/s (2.5 m per step; its top speed the model's, so that
    it keeps 25 m/s) and its goal at ``(goal_x, 0)``."""
    from goop_env.scenarios import get_scenario

    highway = get_scenario("highway")
    ambulance = replace(highway.players[0], velocity=(25.0, 0.0), goal=(goal_x, 0.0), max_speed=None)
    return replace(highway, name="fast-ambulance", players=(ambulance,) + highway.players[1:])


def test_evaluate_takes_goal_reached_and_time_to_goal_from_the_environment(tmp_path):
    from goop.evaluation import evaluate, parse_teams

    scenario = _fast_ambulance_scenario(goal_x=8.75)  # its line between the samples x = 7.5 (step 3) and 10 (step 4)
    tolerance = next(o.params["tolerance"] for o in scenario.players[0].preference.objectives if o.name == "reach_goal")
    assert 1.25 > tolerance  # step 3 is short of the line by more than the tolerance: step 4 crosses it
    teams = parse_teams("constant=all=scripted:constant", scenario.agents)
    (row,) = evaluate(scenario, teams, episodes=1, folder=tmp_path, progress=False)
    assert row["ambulance_goal_reached"] == 1
    assert row["ambulance_time_to_goal"] != "" and float(row["ambulance_time_to_goal"]) == pytest.approx(0.4)
    assert float(row["ambulance_min_goal_distance"]) == 0.0  # the line is behind it
    written = list(csv.DictReader(open(tmp_path / "episodes.csv")))
    assert written[0]["ambulance_goal_reached"] == "1" and written[0]["ambulance_time_to_goal"] == "0.400"


def test_results_csv_appends_resumes_and_drops_failed_rows(tmp_path):
    results = ResultsCSV(tmp_path / "r.csv", ["name", "value", "error"], key=lambda row: row["name"])
    assert results.resume() == {}
    with results.appender() as append:
        append({"name": "a", "value": 1})
        append({"name": "b", "error": "boom"})
    assert [r["name"] for r in results.rows()] == ["a", "b"]
    done = results.resume(keep=lambda row: not row["error"])
    assert list(done) == ["a"] and done["a"]["value"] == "1"
    assert [r["name"] for r in results.rows()] == ["a"]  # the failed row is gone from the file
    with results.appender() as append:
        append({"name": "b", "value": 2})
    assert (tmp_path / "r.csv").read_text().count("name,value,error") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]  # no temporary file left
    with pytest.raises(ValueError, match="other columns"):
        ResultsCSV(tmp_path / "r.csv", ["name", "other"], key=lambda row: row["name"]).rows()


def test_results_csv_drops_a_torn_last_line(tmp_path):
    """A crash in the middle of a write leaves a line without its end: it is not a row, and resuming
    removes it so that the next row starts on a line of its own."""
    path = tmp_path / "r.csv"
    results = ResultsCSV(path, ["name", "value"], key=lambda row: row["name"])
    with results.appender() as append:
        append({"name": "a", "value": "x,\ny"})  # quoted, with a line end inside
    with path.open("a", newline="") as f:
        f.write("b,12")  # torn: no line end
    assert [r["name"] for r in results.rows()] == ["a"]
    assert list(results.resume()) == ["a"]
    with results.appender() as append:
        append({"name": "b", "value": 3})
    assert [(r["name"], r["value"]) for r in results.rows()] == [("a", "x,\ny"), ("b", "3")]


def _actions(command: str) -> dict[str, argparse.Action]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {s: a for a in sub.choices[command]._actions for s in a.option_strings}


def test_planner_flags_are_declared_once():
    from agents.receding import PADDINGS, SOLVERS

    rollout, evaluate, benchmark = _actions("rollout"), _actions("evaluate"), _actions("benchmark")
    for flag in ("--T", "--turn-length", "--L"):
        assert rollout[flag].help == evaluate[flag].help
        assert benchmark[flag].help.startswith(rollout[flag].help)
    for flag in ("--epsilon", "--padding", "--solver"):
        assert rollout[flag].help == evaluate[flag].help and rollout[flag].type == evaluate[flag].type
    assert tuple(rollout["--padding"].choices) == tuple(evaluate["--padding"].choices) == PADDINGS
    assert tuple(rollout["--solver"].choices) == SOLVERS
    assert "T_l" in rollout["--turn-length"].help and "T_g" in benchmark["--game-length"].help
    assert "T [steps]" in rollout["--T"].help and "L" in rollout["--L"].help
    assert benchmark["--L"].nargs == "+" and benchmark["--L"].dest == "L_values"


@pytest.mark.parametrize("argv", [["--padding", "last"], ["--T", "0"], ["--L", "x"], ["--epsilon", "-1"]])
def test_evaluate_validates_planner_flags(argv, tmp_path, capsys):
    assert main(["evaluate", "--policies", "a=all=scripted:lane", "--output-folder", str(tmp_path), *argv]) == 2
    assert argv[0] in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_train_flags_are_the_config_fields():
    from goop.training import FLAGS, TrainConfig, command_line

    train = _actions("train")
    for f in FLAGS:
        assert "--" + f.name.replace("_", "-") in train
    switched_off = {"--no-" + f.name.replace("_", "-") for f in FLAGS if f.default is True}  # on by default
    assert switched_off == {"--no-perturb"}
    assert {s for s in train if s.startswith("--")} - {"--help"} - switched_off == {"--" + f.name.replace("_", "-") for f in FLAGS}
    config = TrainConfig(others="car_0=scripted:yield,car_1=lexibr", timesteps=2048, perturb=True, n_envs=2,
                         progress_shaping=0.05, threads=2)
    args = build_parser().parse_args(shlex.split(command_line(config))[1:])
    again = TrainConfig(**{f.name: getattr(args, f.name) for f in FLAGS})
    assert replace(again, threads=config.threads) == config  # threads does not change the result


def test_import_goop_and_parsing_stay_light():
    code = ("import sys, goop, goop.cli; goop.cli.build_parser(); "
            "print(sorted(m for m in ('casadi', 'stable_baselines3', 'matplotlib', 'torch') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_the_application_lives_in_goop():
    """The one-way imports themselves are held by tests/test_architecture.py."""
    assert not any((ROOT / "goop_env" / name).exists() for name in ("cli.py", "commands", "video.py", "figures.py",
                                                                    "__main__.py"))
    assert not any((ROOT / "agents" / f"{name}.py").exists() for name in ("benchmark", "evaluation", "training"))


def test_no_module_of_goop_imports_a_private_name_of_another():
    import ast

    private = []
    for path in sorted((ROOT / "goop").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                private += [f"{path.relative_to(ROOT)}:{node.lineno} imports {node.module}.{alias.name}"
                            for alias in node.names if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert not private, "\n".join(private)


def test_goop_train_takes_the_ppo_defaults():
    from goop.training import PPO_DEFAULTS, TrainConfig, hyperparameters

    assert hyperparameters(TrainConfig(timesteps=4096), 16) == {"n_steps": 128, "batch_size": 256, "n_epochs": 5,
                                                                **PPO_DEFAULTS}
    assert PPO_DEFAULTS == {"gamma": 0.99, "gae_lambda": 0.95, "learning_rate": 3e-4, "ent_coef": 0.0,
                            "clip_range": 0.2}


def test_benchmark_writes_through_the_one_writer(tmp_path):
    from goop.table1 import write_plot, write_table

    rows = [dict(K=2, scenario="x", method="ibr", L=1, variation=0, T=3, T_l=3, T_g=3, compile_time=1.0,
                 solve_time=0.1, stage_time_mean=0.1, n_stages=1, l1=1e-3, converged_stages=1, fallbacks=0,
                 iterations=1, collision=False, goals_reached=0, ambulance_progress=1.0, wall_time=1.0, error="")]
    write_table(rows, tmp_path / "t.md")
    write_plot(rows, tmp_path / "t.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.md", "t.png"]
    assert np.frombuffer((tmp_path / "t.png").read_bytes()[:8], np.uint8).tolist()[1:4] == list(b"PNG")


def test_train_refuses_to_overwrite_a_model_without_overwrite(tmp_path, capsys):
    from goop.cli import main

    (tmp_path / "ambulance_ppo.zip").write_bytes(b"a shipped model")
    assert main(["train", "--output-folder", str(tmp_path), "--timesteps", "64", "--quiet"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (tmp_path / "ambulance_ppo.zip").read_bytes() == b"a shipped model"


def test_trained_steps_count_whole_rollouts():
    from goop.training import _trained_steps

    assert _trained_steps(20000, 512 * 4) == 20480 and _trained_steps(2048, 2048) == 2048 and _trained_steps(5, 1) == 5


def test_evaluate_builds_every_policy_before_writing_anything(tmp_path, capsys):
    from goop.cli import main

    out = tmp_path / "eval"
    teams = "ok=all=scripted:lane;bad=ambulance=sb3:no/such/model.zip,car_0=scripted:lane,car_1=scripted:lane"
    assert main(["evaluate", "--policies", teams, "--episodes", "2", "--output-folder", str(out), "--quiet"]) == 2
    assert "no/such/model.zip" in capsys.readouterr().err
    assert not (out / "episodes.csv").exists()


def test_the_submodules_users_reach_for_come_with_the_package():
    import subprocess
    import sys

    code = "import goop_env; goop_env.wrappers.SingleAgentEnv; goop_env.rollout.rollout; goop_env.scenarios.get_scenario"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_leaderboard_writes_its_page_records_provenance_and_resumes(tmp_path):
    """goop leaderboard on one task, two entries, two episodes: the page (table, ranking, the
    command), its figure and entries.json (command, commit, wall time); a rerun plays nothing."""
    from goop.cli import main

    argv = ["leaderboard", "--tasks", "highway", "--entries", "ceiling", "scripted", "--episodes", "2",
            "--output-folder", str(tmp_path / "r"), "--page", str(tmp_path / "lb.md"), "--quiet"]
    assert main(argv) == 0
    page = (tmp_path / "lb.md").read_text()
    assert "## highway" in page and "Ranking: **ceiling > scripted**" in page and "`goop leaderboard" in page
    assert (tmp_path / "lb.png").stat().st_size > 0
    recorded = json.loads((tmp_path / "r" / "entries.json").read_text())
    assert set(recorded["highway/scripted"]) == {"command", "commit", "wall_time"}
    rows = list(csv.DictReader(open(tmp_path / "r" / "highway" / "episodes.csv")))
    assert len(rows) == 2 and all(r["ambulance_outcome"] == "timeout" for r in rows)  # it follows car_0
    assert main(argv) == 0
    assert len(list(csv.DictReader(open(tmp_path / "r" / "highway" / "episodes.csv")))) == 2
    assert main(["leaderboard", "--entries", "nobody", "--output-folder", str(tmp_path / "x")]) == 2
