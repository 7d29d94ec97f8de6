"""goop train -> sb3:PATH policy -> goop rollout / goop evaluate, and the refusals."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from goop.cli import main
from goop.evaluation import HELD_OUT_SEED
from goop.runs import PROVENANCE
from goop.training import VALIDATION_SEED
from goop_env.env import GoopEnv
from goop_env.rollout import rollout
from goop_env.scenarios import get_scenario


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A PPO ambulance trained for 1024 steps (one process, a few seconds)."""
    folder = tmp_path_factory.mktemp("models")
    code = main(["train", "--scenario", "highway", "--agent", "ambulance", "--algo", "ppo", "--others", "scripted:yield",
                 "--timesteps", "1024", "--n-envs", "2", "--eval-freq", "512", "--eval-episodes", "1",
                 "--final-episodes", "3", "--output-folder", str(folder), "--seed", "1", "--perturb", "--quiet"])
    assert code == 0
    return folder / "ambulance_ppo.zip"


def test_train_writes_model_and_config(tiny_model):
    assert tiny_model.is_file() and tiny_model.stat().st_size < 5_000_000
    config = json.loads(tiny_model.with_suffix(".json").read_text())
    assert config["scenario"] == "highway" and config["agent"] == "ambulance" and config["algo"] == "ppo"
    assert config["others"] == "scripted:yield" and config["seed"] == 1 and config["perturb"] is True
    assert config["trained_timesteps"] >= 1024
    assert config["observation"] == "kinematics" and config["action"] == "unit"
    assert config["observation_space"]["shape"] == [37] and config["action_space"]["shape"] == [2]
    model = GoopEnv("highway").model  # the game's control bounds, which the unit actions scale to
    assert config["control_low"] == model.control_low.tolist() and config["control_high"] == model.control_high.tolist()
    assert len(config["obs_normalization"]["mean"]) == 37
    assert [e["timesteps"] for e in config["evaluations"]] == [512, 1024, 1024]  # periodic, then the saved model
    periodic, final = config["evaluations"][:-1], config["evaluations"][-1]
    assert final["final"] is True and final["seeds"] == f"{HELD_OUT_SEED}-{HELD_OUT_SEED + 2}"  # --final-episodes 3
    assert all(e["seeds"] == f"{VALIDATION_SEED}-{VALIDATION_SEED}" for e in periodic)
    for e in config["evaluations"]:
        assert 0 <= e["goal_rate"] <= 1 and 0 <= e["collision_rate"] <= 1 and e["mean_return"] < 0
    rows = list(csv.DictReader(open(tiny_model.with_name("ambulance_ppo_curve.csv"))))
    assert [int(r["timesteps"]) for r in rows] == [512, 1024, 1024] and [r["final"] for r in rows] == ["0", "0", "1"]
    assert float(rows[-1]["mean_return"]) == pytest.approx(final["mean_return"])
    assert tiny_model.with_name("ambulance_ppo_curve.png").stat().st_size > 1000
    assert config["command"].startswith("goop train --scenario highway --agent ambulance --algo ppo")
    assert config["goop_version"]
    assert list(config)[-len(PROVENANCE):] == list(PROVENANCE)  # as train-shared's and distill's configs


def test_loaded_model_acts_deterministically_within_bounds(tiny_model):
    from agents.base import make_policies

    env = GoopEnv("highway", perturb=True)
    assignments = {"ambulance": f"sb3:{tiny_model}", "car_0": "scripted:yield", "car_1": "scripted:lane"}
    first = rollout(env, make_policies(env, assignments), seed=7)
    second = rollout(env, make_policies(env, assignments), seed=7)
    actions = first.actions_array[:, 0, :]
    assert np.all(actions >= env.model.control_low) and np.all(actions <= env.model.control_high)
    np.testing.assert_array_equal(actions, second.actions_array[:, 0, :])
    assert first.policy_stats["ambulance"]["decisions"] == first.steps


def test_model_acts_through_goop_rollout(tiny_model, tmp_path):
    spec = f"ambulance=sb3:{tiny_model},car_0=scripted:yield,car_1=scripted:lane"
    record_path = tmp_path / "run.json"
    code = main(["rollout", "--scenario", "highway", "--policy", spec, "--seed", "0", "--record", str(record_path), "--quiet"])
    assert code == 0
    record = json.loads(record_path.read_text())
    assert record["policies"]["ambulance"] == f"sb3:{tiny_model}"
    assert record["policy_stats"]["ambulance"]["decisions"] == record["steps"] > 0


@pytest.mark.filterwarnings("ignore:.*has no config")
def test_mismatching_model_is_refused(tiny_model, tmp_path):
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.learned import make_sb3

    highway = get_scenario("highway")
    two_players = replace(highway, name="highway-2", players=highway.players[:2], planner=replace(highway.planner, order=None))
    env = GoopEnv(two_players)

    class FullObservations(gym.Env):  # a model of the three-player game's full observation
        observation_space = gym.spaces.Box(-np.inf, np.inf, (18,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    path = tmp_path / "full.zip"
    PPO("MlpPolicy", FullObservations(), n_steps=64, device="cpu").save(str(path))
    with pytest.raises(ValueError) as err:
        make_sb3(env, ["ambulance"], str(path))
    message = str(err.value)
    assert str(path) in message and "(18,)" in message and "(13,)" in message
    # the kinematics model has fixed slots: it fits a game of another N (and warns that it is another game)
    with pytest.warns(UserWarning, match="another game"):
        policy = make_sb3(env, ["ambulance"], str(tiny_model))["ambulance"]
    assert policy.act(env.reset(seed=0)[0]["ambulance"]).shape == (2,)


@pytest.mark.filterwarnings("ignore:.*has no config")
def test_model_with_another_action_box_is_refused(tmp_path):
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.learned import make_sb3

    class Probe(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (18,), np.float32)
        action_space = gym.spaces.Box(-2.0, 2.0, (2,), np.float32)

    path = tmp_path / "odd.zip"
    PPO("MlpPolicy", Probe(), n_steps=64, device="cpu").save(str(path))
    with pytest.raises(ValueError, match=r"odd\.zip.*does not fit scenario 'highway'.*action shape \(2,\)"):
        make_sb3(GoopEnv("highway"), ["ambulance"], str(path))


def test_missing_model_is_a_clear_error(tmp_path, capsys):
    from agents.learned import make_sb3

    missing = tmp_path / "nope.zip"
    with pytest.raises(ValueError, match="nope.zip.*not found"):
        make_sb3(GoopEnv("highway"), ["ambulance"], str(missing))
    with pytest.raises(ValueError, match="needs a model path"):
        make_sb3(GoopEnv("highway"), ["ambulance"], None)
    assert main(["evaluate", "--policies", f"a=all=sb3:{missing}", "--episodes", "1",
                 "--output-folder", str(tmp_path / "e"), "--quiet"]) == 2
    assert "nope.zip" in capsys.readouterr().err


def test_evaluate_two_teams_writes_table_and_resumes(tiny_model, tmp_path, capsys):
    out = tmp_path / "eval"
    teams = (f"learned=ambulance=sb3:{tiny_model},car_0=scripted:yield,car_1=scripted:lane;"
             "scripted=all=scripted:yield")
    argv = ["evaluate", "--scenario", "highway", "--policies", teams, "--episodes", "2", "--perturb",
            "--output-folder", str(out), "--quiet"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| learned |" in printed and "| scripted |" in printed and "scorecard" in printed
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [(r["team"], r["seed"]) for r in rows] == [("learned", "10000"), ("scripted", "10000"), ("learned", "10001"),
                                                     ("scripted", "10001")]  # the held-out seeds by default
    assert rows[0]["variation"] == rows[1]["variation"] != rows[2]["variation"] == rows[3]["variation"]
    summary = list(csv.DictReader(open(out / "summary.csv")))
    assert [s["team"] for s in summary] == ["learned", "scripted"]
    assert float(summary[1]["collision_rate"]) == np.mean([float(r["collision"]) for r in rows if r["team"] == "scripted"])
    assert (out / "summary.md").read_text().startswith("`goop evaluate")
    assert main(argv) == 0  # resume: nothing to redo
    assert len(list(csv.DictReader(open(out / "episodes.csv")))) == 4


def test_evaluate_bad_teams_exit_2(tmp_path, capsys):
    for bad in ["planner", "a=all=scripted:lane;a=all=scripted:yield", "a=car_9=scripted:lane"]:
        assert main(["evaluate", "--policies", bad, "--episodes", "1", "--output-folder", str(tmp_path), "--quiet"]) == 2
        assert "goop: error:" in capsys.readouterr().err


_TEAM = "car_0=lexibr,car_1=lexibr"
_BAD_PARTNERS = ([["--bc-partners", _TEAM]]  # no --bc-expert to label
                 + [["--bc-expert", "scripted:overtake", "--bc-partners", team] for team in (";", "car_9=lexibr", "car_0=fly",
                                                                                           "car_0=lexibr")]
                 + [["--bc-expert", "scripted:overtake", "--bc-partners", _TEAM, *extra] for extra in (
                     ["--bc-partner-rounds", "-1"], ["--bc-partner-episodes", "0"],
                     ["--bc-partner-episodes", "2000"])])  # the last reaches the held-out variations


def test_train_bad_input_exit_2(tmp_path, capsys):
    for extra in (["--algo", "a2c"], ["--agent", "truck"], ["--timesteps", "0"], ["--others", "nope"],
                  ["--observation", "pixels"], ["--action", "keyboard"], ["--algo", "dqn", "--action", "unit"],
                  ["--algo", "sac", "--action", "discrete"], ["--seed", str(HELD_OUT_SEED)], ["--final-episodes", "0"],
                  ["--final-episodes", "1001"], ["--keep", "first"], ["--bc-expert", "lexibr"],
                  ["--bc-expert", "scripted:fly"], ["--bc-expert", "scripted:overtake", "--algo", "dqn"],
                  ["--bc-expert", "scripted:overtake", "--vec", "dummy"], ["--bc-expert", "scripted", "--bc-std", "0"],
                  ["--bc-expert", "scripted", "--bc-rounds", "-1"], ["--bc-expert", "scripted", "--bc-steps", "0"],
                  *_BAD_PARTNERS):
        assert main(["train", "--output-folder", str(tmp_path), "--quiet", *extra]) == 2
        assert "goop: error:" in capsys.readouterr().err


def test_sac_trains_and_acts(tmp_path):
    from goop.training import TrainConfig, train

    path, config = train(TrainConfig(algo="sac", timesteps=300, eval_freq=300, eval_episodes=1, final_episodes=1,
                                     output_folder=str(tmp_path), quiet=True, others="scripted:lane"))
    assert path.name == "ambulance_sac.zip" and config["algo"] == "sac" and config["n_envs"] == 1
    env = GoopEnv("highway")
    from agents.base import make_policies

    record = rollout(env, make_policies(env, {"ambulance": f"sb3:{path}", "car_0": "scripted:lane", "car_1": "scripted:lane"}), seed=0)
    actions = record.actions_array[:, 0]
    assert record.steps > 0 and np.all(actions >= env.model.control_low) and np.all(actions <= env.model.control_high)


def test_model_without_config_loads_with_a_warning(tiny_model, tmp_path):
    import shutil

    from agents.learned import make_sb3

    bare = tmp_path / "bare.zip"
    shutil.copy(tiny_model, bare)
    with pytest.warns(UserWarning, match="no config"):  # (its observation type is not recorded: the game's)
        policy = make_sb3(GoopEnv("highway", observation="kinematics"), ["ambulance"], str(bare))["ambulance"]
    assert policy.config == {} and policy.unit_actions


def test_evaluate_keys_rows_by_planner_options(tmp_path):
    from goop.evaluation import evaluate, parse_teams

    scenario = get_scenario("highway")
    teams = parse_teams("s=all=scripted:lane", scenario.agents)
    first = evaluate(scenario, teams, episodes=1, folder=tmp_path, progress=False)
    again = evaluate(scenario, teams, episodes=1, folder=tmp_path, progress=False, policy_options={"L": None})
    other = evaluate(scenario, teams, episodes=1, folder=tmp_path, progress=False, policy_options={"L": 3})
    assert first[0]["policies"] == again[0]["policies"] == "ambulance=scripted:lane,car_0=scripted:lane,car_1=scripted:lane"
    assert other[0]["policies"].endswith('{"L": 3}')
    assert len(list(csv.DictReader(open(tmp_path / "episodes.csv")))) == 2


def test_a_model_warns_when_loaded_into_another_game(tiny_model):
    import warnings
    from dataclasses import replace

    from agents.base import make_policies

    team = {"ambulance": f"sb3:{tiny_model}", "car_0": "scripted:lane", "car_1": "scripted:lane"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the game it learned: no warning
        make_policies(GoopEnv("highway"), team)
    other = replace(get_scenario("highway"), collision_radius=3.0)
    with pytest.warns(UserWarning, match=r"another game.*collision_radius"):
        make_policies(GoopEnv(other), team)


def test_held_out_evaluation_of_training_equals_goop_evaluate(tiny_model, tmp_path):
    """The final evaluation goop train records (batched, the model's kinematics observations) is
    goop evaluate's on the same seeds (single games observing the full state, the policy computing
    its own kinematics view)."""
    config = json.loads(tiny_model.with_suffix(".json").read_text())
    team = f"learned=ambulance=sb3:{tiny_model},car_0=scripted:yield"
    assert main(["evaluate", "--policies", team + ",car_1=scripted:yield", "--episodes", "3", "--seed", str(HELD_OUT_SEED),
                 "--perturb", "--output-folder", str(tmp_path), "--quiet"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "episodes.csv")))
    final = config["evaluations"][-1]
    assert final["collision_rate"] == pytest.approx(np.mean([float(r["collision"]) for r in rows]))
    assert final["goal_rate"] == pytest.approx(np.mean([float(r["ambulance_goal_reached"]) for r in rows]))
    assert final["mean_length"] == pytest.approx(np.mean([float(r["steps"]) for r in rows]))


def test_dqn_on_meta_actions_trains_and_drives_a_continuous_game(tmp_path):
    """DQN learns on the meta-actions (its own controller; the cars drive in control units) and
    acts through the same controller in a game of continuous actions."""
    from agents.base import make_policies
    from goop.training import TrainConfig, train

    path, config = train(TrainConfig(algo="dqn", timesteps=400, n_envs=2, eval_freq=400, eval_episodes=2,
                                     final_episodes=2, output_folder=str(tmp_path), quiet=True,
                                     others="car_0=scripted:yield,car_1=scripted:lane"))
    assert path.name == "ambulance_dqn.zip" and config["action"] == "discrete" and config["action_space"]["n"] == 5
    env = GoopEnv("highway")
    assert env.action_type.name == "continuous"
    team = {"ambulance": f"sb3:{path}", "car_0": "scripted:yield", "car_1": "scripted:lane"}
    first, second = (rollout(env, make_policies(env, team), seed=3) for _ in range(2))
    assert first.policies and first.steps > 0
    actions = first.actions_array[:, 0, :]
    assert np.all(actions >= env.model.control_low) and np.all(actions <= env.model.control_high)
    assert np.abs(actions).sum() > 0
    np.testing.assert_array_equal(actions, second.actions_array[:, 0, :])  # the controller reset per episode


def test_tensorboard_without_the_package_is_a_clear_error(tmp_path):
    import importlib.util

    from goop.training import TrainConfig, train

    if importlib.util.find_spec("tensorboard") is not None:
        pytest.skip("tensorboard is installed")
    with pytest.raises(ValueError, match=r"--tensorboard .*tensorboard package"):
        train(TrainConfig(timesteps=64, tensorboard=str(tmp_path / "tb"), output_folder=str(tmp_path / "m"), quiet=True))
    assert not (tmp_path / "m").exists()  # refused before anything was written


def test_perturb_is_the_default_and_no_perturb_replays():
    import shlex

    from goop.cli import build_parser
    from goop.training import FLAGS, TrainConfig, command_line

    args = build_parser().parse_args(["train"])
    assert args.perturb is True
    exact = TrainConfig(perturb=False)
    assert "--no-perturb" in command_line(exact)
    again = build_parser().parse_args(shlex.split(command_line(exact))[1:])
    assert TrainConfig(**{f.name: getattr(again, f.name) for f in FLAGS}) == exact


def test_keep_best_saves_the_best_validation_checkpoint(tmp_path):
    from goop.training import TrainConfig, train

    path, config = train(TrainConfig(timesteps=1536, n_envs=2, eval_freq=512, eval_episodes=2, final_episodes=2,
                                     keep="best", output_folder=str(tmp_path), quiet=True))
    periodic = [e for e in config["evaluations"] if not e.get("final")]
    best = max(periodic, key=lambda e: (e["goal_rate"] - e["collision_rate"], e["mean_return"]))
    assert config["selected_timesteps"] == best["timesteps"] and config["trained_timesteps"] >= 1536
    final = config["evaluations"][-1]
    assert final["final"] and final["selected_timesteps"] == best["timesteps"]
    assert json.loads(path.with_suffix(".json").read_text())["keep"] == "best"
    with pytest.raises(ValueError, match="--keep"):
        train(TrainConfig(keep="first", output_folder=str(tmp_path / "x")))


def test_standard_teams_are_the_benchmark_set_and_missing_models_fail_first(tiny_model, tmp_path, capsys):
    from goop.evaluation import standard_teams

    teams = standard_teams(get_scenario("highway"), str(tiny_model), cars_model=str(tiny_model))
    assert [t.name for t in teams] == ["planner", "planner+scripted", "learned", "learned+planner", "scripted",
                                       "planner+learned"]
    spec = {t.name: t.assignments for t in teams}
    scripted = {"car_0": "scripted:yield", "car_1": "scripted:lane"}
    assert spec["planner"] == {"ambulance": "lexibr", "car_0": "lexibr", "car_1": "lexibr"}
    assert spec["learned"] == {"ambulance": f"sb3:{tiny_model}", **scripted}
    assert spec["learned+planner"] == {"ambulance": f"sb3:{tiny_model}", "car_0": "lexibr", "car_1": "lexibr"}
    assert spec["scripted"] == {"ambulance": "scripted:lane", **scripted} and spec["planner+scripted"]["car_0"] == "scripted:yield"
    assert spec["planner+learned"]["car_1"] == f"sb3:{tiny_model}"
    out = tmp_path / "eval"
    for argv, message in [(["--teams", "standard", "--ambulance-model", "no/such.zip"], "--ambulance-model: sb3 model file 'no/such.zip' not found"),
                          (["--teams", "standard", "--ambulance-model", str(tiny_model), "--cars-model", "gone.zip"], "--cars-model"),
                          (["--teams", "standard", "--ambulance-model", str(tiny_model), "--cars-model", "gone.pt"],
                           "--cars-model: distilled model file 'gone.pt' not found"),
                          (["--policies", "a=all=scripted:lane;b=ambulance=distilled:gone.pt,all=scripted:lane"], "distilled model file 'gone.pt' not found"),
                          (["--policies", "a=all=scripted:lane", "--cars-model", str(tiny_model)], "go with --teams standard"),
                          (["--teams", "best"], "invalid choice: 'best'"),
                          (["--teams", "standard", "--policies", "a=all=lexibr"], "not allowed with argument")]:
        assert main(["evaluate", "--perturb", "--output-folder", str(out), "--quiet", *argv]) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()


def test_evaluate_defaults_to_50_held_out_variations_and_draws_the_bar_chart(tmp_path, capsys, monkeypatch):
    import goop.evaluation as evaluation
    from goop.evaluation import HELD_OUT_EPISODES, HELD_OUT_SEED

    assert HELD_OUT_EPISODES == 50 and HELD_OUT_SEED == 10_000
    monkeypatch.setattr(evaluation, "HELD_OUT_EPISODES", 4)  # the default as read at run time; 4 keep the test fast
    out = tmp_path / "eval"
    assert main(["evaluate", "--policies", "lane=all=scripted:lane;yield=ambulance=scripted:lane,all=scripted:yield",
                 "--perturb", "--output-folder", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert len(rows) == 2 * 4
    assert sorted({int(r["seed"]) for r in rows}) == list(range(HELD_OUT_SEED, HELD_OUT_SEED + 4))
    assert (out / "summary.png").read_bytes()[1:4] == b"PNG"
    assert f"--episodes 4 --seed {HELD_OUT_SEED}" in (out / "summary.md").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["episodes.csv", "summary.csv", "summary.md", "summary.png"]


def test_init_fine_tunes_a_saved_model_on_another_task(tiny_model, tmp_path):
    """--init starts from a saved model's weights and observation statistics (a curriculum: here
    from highway to highway-wide) and records it; a model of another algorithm is refused first."""
    import stable_baselines3
    import torch

    from goop.training import TrainConfig, train

    config = TrainConfig(scenario="highway-wide", others="scripted:yield", timesteps=256, n_envs=2, eval_freq=10_000,
                         eval_episodes=1, final_episodes=1, init=str(tiny_model), output_folder=str(tmp_path),
                         hyperparameters={"learning_rate": 0.0}, quiet=True)
    path, data = train(config)
    assert data["init"] == str(tiny_model) and data["scenario"] == "highway-wide"
    before = stable_baselines3.PPO.load(str(tiny_model), device="cpu").policy.state_dict()
    after = stable_baselines3.PPO.load(str(path), device="cpu").policy.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # learning rate 0: the weights it started from
    with pytest.raises(ValueError, match="--init.*algo 'ppo'.*'dqn'"):
        train(TrainConfig(algo="dqn", init=str(tiny_model), output_folder=str(tmp_path / "d")))


def test_behaviour_cloning_warm_starts_ppo_from_the_overtaking_driver(tmp_path):
    """goop train --bc-expert: the scripted overtaking ambulance drives the training games, then
    the policy in a DAgger round; the policy's mean is fitted to its actions (the loss falls well
    below a fresh policy's), the evaluation after cloning is the curve's first row, the JSON says
    what was cloned, and PPO goes on from there."""
    code = main(["train", "--scenario", "highway", "--others", "car_0=scripted:yield,car_1=scripted:lane",
                 "--timesteps", "512", "--n-envs", "16", "--eval-freq", "512", "--eval-episodes", "1",
                 "--final-episodes", "1", "--output-folder", str(tmp_path), "--bc-expert", "scripted:overtake",
                 "--bc-steps", "3200", "--bc-rounds", "1", "--bc-epochs", "40", "--bc-std", "0.3", "--quiet"])
    assert code == 0
    config = json.loads((tmp_path / "ambulance_ppo.json").read_text())
    cloned = config["behaviour_cloning"]
    assert cloned["expert"] == "scripted:overtake" and cloned["rounds"] == 1 and cloned["std"] == 0.3
    assert cloned["samples"] == 2 * 3200  # the expert's round and one DAgger round, 200 steps of 16 games each
    assert cloned["action_loss"] < 0.3 * cloned["initial_action_loss"]
    assert config["evaluations"][0]["timesteps"] == 0 and config["evaluations"][-1]["final"] is True
    assert "--bc-expert scripted:overtake" in config["command"]


def test_dagger_among_partners_labels_the_games_among_planner_cars(tmp_path):
    """goop train --bc-partners: after training, single games among the training cars and among
    planner cars. With no round after the driver's own, the overtaking driver drives and passes
    among the planner cars; with one more, the policy drives. The JSON says what was played and
    fitted."""
    from goop.imitation import PARTNER_SEED

    base = ["train", "--scenario", "highway", "--others", "car_0=scripted:yield,car_1=scripted:lane",
            "--timesteps", "256", "--n-envs", "8", "--eval-freq", "256", "--eval-episodes", "1", "--final-episodes", "1",
            "--bc-expert", "scripted:overtake", "--bc-steps", "800", "--bc-rounds", "0", "--bc-epochs", "2",
            "--bc-partners", _TEAM, "--bc-partner-episodes", "2", "--quiet"]
    for rounds in (0, 1):
        folder = tmp_path / str(rounds)
        assert main([*base, "--bc-partner-rounds", str(rounds), "--output-folder", str(folder)]) == 0
        config = json.loads((folder / "ambulance_ppo.json").read_text())
        partners = config["dagger_among_partners"]
        assert partners["teams"] == ["car_0=scripted:yield,car_1=scripted:lane", _TEAM]
        assert (partners["rounds"], partners["episodes"], partners["first_seed"]) == (rounds, 2, PARTNER_SEED)
        assert partners["samples"] >= 2 * (rounds + 1) * 2 * 10 and np.isfinite(partners["action_loss"])
        driver = "expert" if rounds == 0 else "policy"
        assert all(r["driver"] == driver and r["episodes"] == 2 for r in partners["last_round"].values())
        if rounds == 0:  # the overtaking driver among planner cars: it passes, nobody crashes
            assert partners["last_round"][_TEAM] == {"success_rate": 1.0, "crash_rate": 0.0, "episodes": 2,
                                                     "driver": "expert"}
        assert f"--bc-partners {_TEAM}" in config["command"]
