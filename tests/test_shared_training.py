"""Parameter sharing: the shared learner view (goop_env.vector.GoopSharedVecEnv), goop train-shared,
one sb3 model driving several agents, and the shipped cars model."""

import json
from pathlib import Path

import numpy as np
import pytest

from goop.cli import main
from goop.runs import PROVENANCE
from goop.training import PPO_DEFAULTS
from goop.shared_training import SharedTrainConfig, train_shared
from goop_env.scenarios import get_scenario
from goop_env.vector import GoopSharedVecEnv, GoopVectorEnv

MODELS = Path(__file__).resolve().parents[1] / "models"


def lane_ambulance(game):
    """The ambulance keeps straight at zero control: a batched ``others``."""
    return {"ambulance": np.zeros((game.num_envs, 2))}


def test_shared_view_spaces_reset_and_step():
    env = GoopSharedVecEnv("highway", ["car_0", "car_1"], lane_ambulance, 3, observation="kinematics")
    assert env.num_envs == 6 and env.games == 3 and env.learners == 2
    assert env.single_observation_space == env.game.observation_space("car_1")
    assert env.single_action_space.shape == (2,) and np.allclose(env.single_action_space.high, 1.0)
    obs, infos = env.reset(seed=5)
    assert obs.shape == (6,) + env.single_observation_space.shape and obs.dtype == np.float32
    K = env.game.scenario.player("car_0").preference.K  # the cars' levels (both cars share them)
    assert env.game.scenario.player("car_1").preference.K == K
    assert infos["violations"].shape == (6, K)
    # entry g * 2 + j is learner j of game g: the same as the batched game's own observations
    game = GoopVectorEnv("highway", 3, perturb=True, observation="kinematics")
    ref, _ = game.reset(seed=5)
    np.testing.assert_array_equal(obs[1::2], ref["car_1"])
    actions = np.zeros((6, 2))
    obs, rewards, term, trunc, infos = env.step(actions)
    ref, ref_rewards, _, _, _ = game.step({"ambulance": np.zeros((3, 2)), "car_0": np.zeros((3, 2)),
                                          "car_1": np.zeros((3, 2))})
    np.testing.assert_array_equal(obs[0::2], ref["car_0"])
    np.testing.assert_allclose(rewards[1::2], ref_rewards["car_1"])
    assert term.shape == trunc.shape == (6,) and env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="leading axis of 6"):
        env.step(np.zeros((3, 2)))


def test_shared_view_same_step_autoreset_gives_final_obs():
    env = GoopSharedVecEnv("highway", ["car_0", "car_1"], lane_ambulance, 2, max_cycles=3, autoreset_mode="same_step")
    env.reset(seed=0)
    for _ in range(3):
        obs, rewards, term, trunc, infos = env.step(np.zeros((4, 2)))
    assert trunc.all() and infos["_final_obs"].all() and infos["final_obs"].shape == obs.shape
    assert infos["final_info"]["violations"].shape == (4, env.game.scenario.player("car_0").preference.K)


@pytest.mark.parametrize("agents", [[], ["car_0", "car_0"], ["truck"]])
def test_shared_view_refuses_bad_learners(agents):
    with pytest.raises(ValueError, match="learner agents"):
        GoopSharedVecEnv("highway", agents, lane_ambulance, 1)


def test_shared_view_needs_others_for_the_rest():
    with pytest.raises(ValueError, match="ambulance"):
        GoopSharedVecEnv("highway", ["car_0", "car_1"], None, 1)


@pytest.fixture(scope="module")
def tiny_cars(tmp_path_factory):
    """Both cars, one PPO policy, a few thousand steps: a cheap curriculum (scripted, then the planner)."""
    folder = tmp_path_factory.mktemp("cars")
    code = main(["train-shared", "--pretrain-others", "ambulance=scripted:lane", "--pretrain-timesteps", "256",
                 "--others", "ambulance=lexibr", "--timesteps", "256", "--n-envs", "2", "--n-steps", "64",
                 "--batch-size", "64", "--n-epochs", "1", "--output", str(folder / "cars.zip"),
                 "--checkpoint-folder", str(folder / "ck"), "--final-episodes", "2", "--quiet"])
    assert code == 0
    return folder / "cars.zip"


def test_train_shared_writes_model_and_config(tiny_cars):
    config = json.loads(tiny_cars.with_suffix(".json").read_text())
    assert config["agents"] == ["car_0", "car_1"] and config["parameter_sharing"] is True
    assert config["others"] == "ambulance=lexibr" and config["pretrain_others"] == "ambulance=scripted:lane"
    assert config["trained_timesteps"] == 512 and config["observation"] == "kinematics"
    assert config["scenario_spec"] == get_scenario("highway").to_dict()
    assert [e["phase"] for e in config["history"]] == ["pretrain", "train"]
    assert len(config["obs_normalization"]["mean"]) == config["observation_space"]["shape"][0]
    assert config["command"].startswith("goop train-shared --scenario highway --agents car_0,car_1")
    pretrain = json.loads((tiny_cars.parent / "ck" / "pretrain.json").read_text())
    assert pretrain["trained_timesteps"] == 256 and "final_evaluation" not in pretrain
    for written in (config, pretrain):  # the provenance of goop train's and goop distill's configs
        assert [k for k in written if k in PROVENANCE] == list(PROVENANCE)
    assert config["train_wall_time"] == sum(config["phase_wall_times"])
    assert config["hyperparameters"] == {"n_steps": 64, "batch_size": 64, "n_epochs": 1, **PPO_DEFAULTS}  # goop train's
    final = config["final_evaluation"]  # the saved model on held-out variations, through goop evaluate
    assert final["episodes"] == 2 and final["seeds"] == "10000..10001" and final["perturb"] is True
    assert final["policies"] == f"ambulance=lexibr,car_0=sb3:{tiny_cars},car_1=sb3:{tiny_cars}"
    assert 0.0 <= final["collision_rate"] <= 1.0 and 0.0 <= final["ambulance_goal_rate"] <= 1.0
    highway = get_scenario("highway")
    assert {a: len(v) for a, v in final["violations"].items()} == {a: highway.player(a).preference.K
                                                                   for a in ("car_0", "car_1")}
    assert all(v >= 0.0 for vs in final["violations"].values() for v in vs)
    assert "--final-episodes 2" in config["command"]


def test_train_shared_refuses_to_overwrite(tiny_cars, capsys):
    before = tiny_cars.read_bytes()
    with pytest.raises(ValueError, match="exists"):
        train_shared(SharedTrainConfig(timesteps=64, others="ambulance=scripted:lane", output=str(tiny_cars)))
    assert main(["train-shared", "--timesteps", "64", "--output", str(tiny_cars)]) != 0
    assert "--overwrite" in capsys.readouterr().err
    assert tiny_cars.read_bytes() == before


@pytest.mark.parametrize("options, named", [
    ({"agents": "car_0,truck"}, "truck"),
    ({"others": "ambulance=nonsense"}, "nonsense"),
    ({"observation": "radar"}, "radar"),
    ({"seed": 10000}, "10000"),
    ({"timesteps": 0}, "got 0"),
    ({"final_episodes": -1}, "--final-episodes"),
    ({"pretrain_timesteps": 64}, "--pretrain-others"),
    ({"output": "cars.pt"}, "cars.pt"),
])
def test_train_shared_bad_options_write_nothing(tmp_path, options, named):
    output = tmp_path / "out" / "cars.zip"
    config = SharedTrainConfig(**{"timesteps": 64, "others": "ambulance=scripted:lane", "output": str(output), **options})
    if "output" in options:
        config.output = str(tmp_path / "out" / options["output"])
    with pytest.raises(ValueError, match=named):
        train_shared(config)
    assert not (tmp_path / "out").exists()


def test_one_sb3_model_drives_both_cars_in_the_full_observation_game(tiny_cars):
    """The game observes ``full`` (for its planner), the model its own ``kinematics``."""
    from agents.base import make_policies
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    env = GoopEnv("highway", perturb=True, max_cycles=5)
    spec = f"sb3:{tiny_cars}"
    policies = make_policies(env, {"ambulance": "scripted:lane", "car_0": spec, "car_1": spec})
    assert policies["car_0"].model is policies["car_1"].model
    record = rollout(env, policies, seed=3)
    assert record.policy_stats["car_1"]["decisions"] == record.steps


def test_standard_teams_take_a_cars_model_zip_or_pt(tiny_cars):
    from goop.evaluation import standard_teams

    teams = {t.name: t for t in standard_teams(get_scenario("highway"), str(tiny_cars), cars_model=str(tiny_cars))}
    assert teams["planner+learned"].assignments["car_1"] == f"sb3:{tiny_cars}"
    distilled = MODELS / "cars_distilled.pt"
    teams = {t.name: t for t in standard_teams(get_scenario("highway"), str(tiny_cars), cars_model=str(distilled))}
    assert teams["planner+learned"].assignments["car_0"] == f"distilled:{distilled}"


@pytest.mark.skipif(not (MODELS / "cars_ppo.json").is_file(), reason="no shipped cars model")
def test_shipped_cars_model_learned_the_current_game():
    config = json.loads((MODELS / "cars_ppo.json").read_text())
    assert config["scenario_spec"] == get_scenario(config["scenario"]).to_dict()
    assert config["agents"] == ["car_0", "car_1"] and config["parameter_sharing"] is True
    assert config["seed"] < 10_000
    import warnings

    from agents.base import make_policies
    from goop_env.env import GoopEnv

    env = GoopEnv(config["scenario"], perturb=True)  # observes full; the model computes its kinematics
    spec = f"sb3:{MODELS / 'cars_ppo.zip'}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        policies = make_policies(env, {"car_0": spec, "car_1": spec})
    observations, _ = env.reset(seed=0)
    for agent, policy in policies.items():
        assert env.action_space(agent).contains(np.asarray(policy.act(observations[agent]), dtype=np.float32))
