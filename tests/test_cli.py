"""The ``goop`` CLI, invoked in-process through ``goop.cli.main`` (and via ``python -m goop``):
rollouts write videos, figures and records that ``replay`` renders again; bad input is one line
on stderr, exit status 2 and no files."""

import json
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
import pytest

from goop.cli import main
from goop_env.env import GoopEnv
from goop_env.scenarios import get_scenario
from goop_env.scenarios import SCENARIOS, load_scenario

FAST = ["--policy", "all=scripted:yield", "--quiet"]


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _mp4(path: Path) -> tuple[int, float, np.ndarray]:
    reader = imageio.get_reader(path)
    fps = reader.get_meta_data()["fps"]
    frames = [f for f in reader]
    reader.close()
    return len(frames), fps, frames[0]


def test_rollout_writes_video_figure_record_and_replay_renders_it(in_tmp, capsys):
    argv = ["rollout", "--scenario", "highway", "-n", "12", "--seed", "3", *FAST,
            "--video", "out/h.mp4", "--plot", "out/h.png", "--record", "out/h.json"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "ambulance" in out and "scripted:yield" in out and "reach_goal" in out and "collision" in out

    record = json.loads(Path("out/h.json").read_text())
    assert record["steps"] == 12 and len(record["states"]) == 13 and record["seed"] == 3
    frames, fps, first = _mp4(Path("out/h.mp4"))
    assert frames == record["steps"] + 1  # the reset frame and one per step
    assert fps == pytest.approx(GoopEnv("highway").metadata["render_fps"]) == pytest.approx(1 / record["dt"])
    assert first.ndim == 3 and first.std() > 20
    figure = iio.imread("out/h.png")
    assert figure.ndim == 3 and figure.shape[0] > 400 and figure.std() > 20

    assert main(["replay", "out/h.json", "--video", "out/replay.gif", "--plot", "out/replay.png", "--quiet"]) == 0
    gif = iio.imread("out/replay.gif")
    assert gif.shape[0] == 13 and gif.shape[1:] == first.shape
    assert iio.immeta("out/replay.gif")["duration"] == pytest.approx(1000 * record["dt"])
    assert main(["replay", "out/h.json", "--video", "out/replay.mp4", "--quiet"]) == 0
    assert _mp4(Path("out/replay.mp4"))[:2] == (13, fps)
    assert sorted(_files(in_tmp)) == ["out", "out/h.json", "out/h.mp4", "out/h.png", "out/replay.gif",
                                      "out/replay.mp4", "out/replay.png"]


def test_output_folder_defaults_and_no_render(in_tmp):
    assert main(["rollout", "--scenario", "overtake", "-n", "4", *FAST, "--output-folder", "res"]) == 0
    assert _files(in_tmp / "res") == ["overtake-seed0.json", "overtake-seed0.mp4", "overtake-seed0.png"]
    assert main(["rollout", "--scenario", "city", "-n", "4", "--perturb", *FAST, "--output-folder", "res",
                 "--no-render", "--plot", "city.svg"]) == 0
    assert "city-seed0-perturbed.mp4" not in _files(in_tmp / "res")
    assert "city-seed0-perturbed.json" in _files(in_tmp / "res") and Path("city.svg").exists()


def test_perturb_changes_the_initial_states_by_seed(in_tmp):
    for seed in (0, 1):
        assert main(["rollout", "-n", "1", *FAST, "--perturb", "--seed", str(seed), "--record", f"r{seed}.json"]) == 0
    assert main(["rollout", "-n", "1", *FAST, "--record", "plain.json"]) == 0
    first = [json.loads(Path(f).read_text())["states"][0] for f in ("r0.json", "r1.json", "plain.json")]
    assert first[0] != first[1] and first[0] != first[2]
    assert first[2] == GoopEnv("highway").joint_state().tolist()


def test_scenarios_table_and_toml_round_trip(in_tmp, capsys):
    assert main(["scenarios"]) == 0
    table = capsys.readouterr().out
    for name, s in SCENARIOS.items():
        assert name in table and " > ".join(s.players[0].preference.names) in table
    assert "T_g" in table and "planner" in table
    assert main(["scenarios", "--show", "city"]) == 0
    Path("city.toml").write_text(capsys.readouterr().out)
    assert load_scenario("city.toml").to_dict() == SCENARIOS["city"].to_dict()
    assert main(["rollout", "--scenario-file", "city.toml", "-n", "3", *FAST, "--record", "c.json"]) == 0
    assert json.loads(Path("c.json").read_text())["scenario"]["name"] == "city"


def test_progress_bar_and_quiet(capsys):
    assert main(["rollout", "-n", "3", "--policy", "all=scripted:lane", "--progress"]) == 0
    assert "rollout highway" in capsys.readouterr().err
    assert main(["rollout", "-n", "3", *FAST]) == 0
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("command", ["scenarios", "rollout", "replay"])
def test_every_help_shows_an_example(command, capsys):
    assert main([command, "--help"]) == 0
    text = capsys.readouterr().out
    assert "examples:" in text and f"goop {command}" in text
    assert main(["--help"]) == 0
    assert "goop rollout" in capsys.readouterr().out


BAD_INPUTS = [
    (["rollout", "--scenario", "motorway"], ["'motorway'", "'highway'", "'overtake'"]),
    (["rollout", "--policy", "all=autopilot"], ["'autopilot'", "'scripted'"]),
    (["rollout", "--policy", "all=scripted:fly"], ["'fly'", "'yield'"]),
    (["rollout", "--policy", "truck=scripted"], ["'truck'", "'ambulance'", "'all'"]),
    (["rollout", "--policy", "ambulance=scripted"], ["'car_0'"]),
    (["rollout", "--T", "0"], ["--T", "'0'", "positive integer"]),
    (["rollout", "-n", "many"], ["--n-steps", "'many'"]),
    (["rollout", "--epsilon", "-1"], ["--epsilon", "'-1'"]),
    (["rollout", "--padding", "zero"], ["'zero'", "'null'", "'repeat'"]),
    (["rollout", "--video", "out/h.avi"], ["'.avi'", "'.mp4'", "'.gif'"]),
    (["rollout", "--video", "out/h"], ["(no suffix)", "'.mp4'"]),
    (["rollout", "--plot", "out/h.jpg"], ["'.jpg'", "'.png'"]),
    (["rollout", "--record", "out/h.txt"], ["'.txt'", "'.json'"]),
    (["rollout", "--video", "/proc/goop-test.mp4"], ["'/proc/goop-test.mp4'", "not writable"]),
    (["rollout", "--record", "blocker/h.json"], ["'blocker/h.json'", "not a folder"]),
    (["rollout", "--video", "v.mp4", "--no-render"], ["--no-render", "'v.mp4'"]),
    (["rollout", "--scenario-file", "missing.toml"], ["'missing.toml'"]),
    (["rollout", "--scenario-file", "blocker"], ["'blocker'", "TOML"]),
    (["rollout", "--bogus-flag"], ["--bogus-flag"]),
    (["scenarios", "--show", "motorway"], ["'motorway'", "'city'"]),
    (["replay", "missing.json", "--video", "r.mp4"], ["'missing.json'"]),
    (["replay", "blocker", "--video", "r.mp4"], ["'blocker'"]),
    (["replay", "missing.json"], ["--video", "--plot"]),
    (["replay", "missing.json", "--video", "r.webm"], ["'.webm'", "'.mp4'"]),
]


@pytest.mark.parametrize("argv, expected", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_is_one_line_exit_2_and_no_files(argv, expected, in_tmp, capsys):
    Path("blocker").write_text("not a folder, not TOML, not JSON {")
    before = _files(in_tmp)
    outputs = ["--video", "out/h.mp4", "--plot", "out/h.png", "--record", "out/h.json"]
    extra = outputs if argv[0] == "rollout" and not any(o in argv for o in outputs[::2]) else []
    assert main([*argv, *extra, "-n", "3"] if argv[0] == "rollout" and "-n" not in argv else argv + extra) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("goop: error: "), err
    for text in expected:
        assert text in lines[0]
    assert _files(in_tmp) == before  # nothing written, not even a temporary file


def test_a_failing_episode_leaves_no_half_written_files(in_tmp, monkeypatch, capsys):
    from agents import base

    class Crash:
        def __init__(self):
            self.steps = 0

        def reset(self, seed=None):
            self.steps = 0

        def act(self, obs):
            self.steps += 1
            if self.steps > 4:
                raise ValueError("planner exploded at step 5")
            return np.zeros(2)

    monkeypatch.setitem(base.POLICY_KINDS, "crash", base.PolicyKind(lambda env, agents, option, **kw: {a: Crash() for a in agents}))
    argv = ["rollout", "--policy", "all=crash", "--quiet", "--video", "out/h.mp4", "--plot", "out/h.png",
            "--record", "out/h.json"]
    assert main(argv) == 2
    assert "planner exploded" in capsys.readouterr().err
    assert [p for p in in_tmp.rglob("*") if p.is_file()] == []


def test_lexibr_rollout_records_and_draws_plans_and_predictions(in_tmp, capsys):
    from agents.base import POLICY_KINDS

    if "lexibr" not in POLICY_KINDS:
        pytest.skip("the lexibr planner is not registered")
    argv = ["rollout", "--scenario", "highway", "--policy", "ambulance=lexibr,car_0=scripted:yield,car_1=scripted:lane",
            "-n", "6", "--T", "8", "--turn-length", "3", "--L", "2", "--epsilon", "0.01", "--padding", "repeat", "--first-prediction", "solo", "--quiet", "--video", "l.mp4",
            "--record", "l.json"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "planner time per decision stage" in out and "lexibr (ambulance)" in out
    record = json.loads(Path("l.json").read_text())
    stages = record["policy_stats"]["ambulance"]["stages"]
    assert [s["step"] for s in stages] == [0, 3]
    config = record["policy_stats"]["ambulance"]["config"]
    assert (config["T"], config["T_l"], config["L"], config["epsilon"], config["padding"]) == (8, 3, 2, 0.01, "repeat")
    assert config["first_prediction"] == "solo"
    assert all(o["plans"].get("ambulance") for o in record["overlays"])
    assert _mp4(Path("l.mp4"))[0] == 7


def test_padding_choices_are_the_planners():
    from goop.commands.common import PADDINGS

    from agents.lexibr import PlannerConfig

    ibr = pytest.importorskip("agents.lexibr.ibr")
    assert PADDINGS == ibr.PADDINGS
    for padding in PADDINGS:  # every choice the CLI offers is one the planner takes
        assert PlannerConfig(padding=padding).padding == padding


def test_solver_choices_are_the_planners():
    from goop.commands.common import SOLVERS

    from agents.lexibr import PlannerConfig
    from agents.lexibr.problem import LevelProblem
    from agents.pieces import player_pieces

    problem = pytest.importorskip("agents.lexibr.problem")
    assert set(SOLVERS) == set(problem.SOLVERS)
    sc = get_scenario("overtake-k2")
    model = sc.make_model()
    pieces = player_pieces(model, sc.contexts(model)["ambulance"], sc.player("ambulance").preference, 3, 2, 2.5)
    for solver in SOLVERS:  # every choice the CLI offers builds a level problem
        assert PlannerConfig(solver=solver).solver == solver
        assert LevelProblem(pieces, 0, solver).solver is not None


def test_python_dash_m_goop(in_tmp):
    ok = subprocess.run([sys.executable, "-m", "goop", "scenarios", "--show", "highway"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and 'name = "highway"' in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "goop", "rollout", "--policy", "all=scripted", "--video", "x.mkv"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "goop: error: unsupported video format '.mkv' in 'x.mkv'; expected one of ['.mp4', '.gif']"
    ]
    assert _files(in_tmp) == []


def test_rollout_compare_writes_one_stacked_figure(in_tmp, capsys):
    assert main(["rollout", "--compare", "highway,city", "--policy", "all=scripted:lane", "-n", "5",
                 "--plot", "cmp.png", "--quiet"]) == 0
    image = imageio.imread("cmp.png")
    assert image.ndim == 3 and image.shape[0] > image.shape[1] / 2  # two road panels stacked
    out = capsys.readouterr().out
    assert "highway (seed 0)" in out and "city (seed 0)" in out


def test_rollout_compare_takes_scenario_files(in_tmp, capsys):
    from goop_env.scenarios import get_scenario

    Path("narrow-city.toml").write_text(get_scenario("city").to_toml().replace("lane_width = 2.2", "lane_width = 2.0"))
    assert "lane_width = 2.0" in Path("narrow-city.toml").read_text()
    assert main(["rollout", "--compare", "highway,narrow-city.toml", "--policy", "all=scripted:lane", "-n", "3",
                 "--plot", "cmp.png", "--quiet"]) == 0
    assert imageio.imread("cmp.png").ndim == 3
    assert "city (seed 0)" in capsys.readouterr().out
    assert main(["rollout", "--compare", "highway,missing.toml", "--plot", "c.png"]) == 2
    err = capsys.readouterr().err
    assert "missing.toml" in err and len(err.strip().splitlines()) == 1 and not Path("c.png").exists()


@pytest.mark.parametrize("extra, message", [
    ([], "give --plot"),
    (["--plot", "c.png", "--video", "c.mp4"], "drop --video"),
    (["--plot", "c.png", "--scenario", "city"], "not allowed with argument"),
])
def test_rollout_compare_bad_input_is_one_line(in_tmp, capsys, extra, message):
    assert main(["rollout", "--compare", "highway,city", "--policy", "all=scripted:lane", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not Path("c.png").exists() and not Path("c.mp4").exists()


def test_rollout_with_observation_and_action_types(in_tmp, capsys):
    argv = ["rollout", "--scenario", "overtake", "--policy", "all=scripted:yield", "--observation", "kinematics",
            "--action", "discrete", "-n", "5", "--quiet", "--record", "t.json"]
    assert main(argv) == 0
    assert json.loads(Path("t.json").read_text())["steps"] == 5
    assert main(["rollout", "--observation", "lidar", "--quiet"]) == 2
    assert "lidar" in capsys.readouterr().err
