"""goop distill -> distilled:PATH policy, the refusals, and the shipped distilled planner."""

import json
from pathlib import Path

import numpy as np
import pytest

from goop.cli import main
from goop.distillation import DistillConfig, distill
from goop.runs import PROVENANCE
from goop_env.env import GoopEnv
from goop_env.rollout import rollout
from goop_env.scenarios import game_differences, get_scenario

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--bc-episodes", "2", "--dagger-iterations", "1", "--dagger-episodes", "1", "--final-episodes", "1",
        "--epochs", "1", "--hidden", "16", "--perturb", "--quiet"]


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A network distilled from 2 planner episodes and 1 DAgger episode (a few seconds)."""
    folder = tmp_path_factory.mktemp("distilled")
    code = main(["distill", *TINY, "--output", str(folder / "m.pt"), "--checkpoint-folder", str(folder / "ck")])
    assert code == 0
    return folder / "m.pt"


@pytest.mark.slow
def test_distill_writes_model_config_and_checkpoints(tiny_model):
    config = json.loads(tiny_model.with_suffix(".json").read_text())
    assert config["scenario_spec"] == get_scenario("highway").to_dict()
    assert config["agent"] == "ambulance" and config["teacher"] == "lexibr" and config["teacher_options"] == {"T_l": 1}
    assert config["features"] == {"type": "kinematics", "n_slots": 5}
    assert config["network"]["hidden"] == [16]
    assert [e["round"] for e in config["history"]] == [0, 1, "final"]
    assert config["history"][0]["driven_by"] == "teacher" and config["history"][0]["samples"] > 0
    assert [e["seeds"] for e in config["history"]] == [[0, 1], [2, 2], [3, 3]]
    assert config["command"].startswith("goop distill --scenario highway --agent ambulance")
    for r in (0, 1):
        assert (tiny_model.parent / "ck" / f"round_{r}.pt").is_file()
        assert (tiny_model.parent / "ck" / f"round_{r}.json").is_file()
        round_config = json.loads((tiny_model.parent / "ck" / f"round_{r}.json").read_text())
        assert list(round_config)[-len(PROVENANCE):] == list(PROVENANCE)


def test_distill_refuses_to_overwrite(tiny_model, capsys):
    before = tiny_model.read_bytes()
    code = main(["distill", *TINY, "--output", str(tiny_model)])
    assert code == 2 and "--overwrite" in capsys.readouterr().err
    assert tiny_model.read_bytes() == before


@pytest.mark.parametrize("change, words", [
    ({"beta": 2.0}, ["--beta", "2.0"]),
    ({"hidden": "64,x"}, ["--hidden", "64,x"]),
    ({"output": "m.zip"}, ["'.zip'"]),
    ({"bc_episodes": 0}, ["--bc-episodes", "0"]),
    ({"dagger_episodes": 0}, ["--dagger-episodes", "0"]),
    ({"learning_rate": -1.0}, ["--learning-rate", "-1.0"]),
    ({"seed": 9990}, ["--seed", "9990", "held-out"]),
    ({"agent": "truck"}, ["--agent", "truck"]),
    ({"teacher": "nosuch"}, ["nosuch"]),
])
def test_bad_options_are_refused_before_anything_is_written(tmp_path, change, words):
    output = str(tmp_path / "sub" / "m.pt")
    config = DistillConfig(**{"output": output, "checkpoint_folder": str(tmp_path / "ck"), "quiet": True, **change})
    with pytest.raises(ValueError) as err:
        distill(config)
    assert all(w in str(err.value) for w in words), str(err.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("observation, action", [("full", "continuous"), ("kinematics", "unit")])
def test_distilled_policy_acts_within_its_action_space(tiny_model, observation, action):
    from agents.base import make_policies

    env = GoopEnv("highway", perturb=True, observation=observation, action=action)
    assignments = {"ambulance": f"distilled:{tiny_model}", "car_0": "scripted:yield", "car_1": "scripted:lane"}
    policies = make_policies(env, assignments)
    observations, _ = env.reset(seed=3)
    a = policies["ambulance"].act(observations["ambulance"])
    assert env.action_space("ambulance").contains(np.asarray(a, dtype=np.float32))
    first = rollout(env, policies, seed=5)
    second = rollout(env, make_policies(env, assignments), seed=5)
    np.testing.assert_array_equal(first.actions_array, second.actions_array)
    assert first.policy_stats["ambulance"]["decisions"] == first.steps


def test_missing_model_and_model_of_another_game(tiny_model, tmp_path):
    from agents.distilled import make_distilled

    with pytest.raises(ValueError, match="not found"):
        make_distilled(GoopEnv("highway"), ["ambulance"], str(tmp_path / "none.pt"))
    with pytest.raises(ValueError, match="needs a model path"):
        make_distilled(GoopEnv("highway"), ["ambulance"], None)
    with pytest.warns(UserWarning, match="another game"):  # the same dynamics, another game
        make_distilled(GoopEnv("city"), ["ambulance"], str(tiny_model))
    with pytest.raises(ValueError, match="control bounds"):  # another dynamics model: unusable
        make_distilled(GoopEnv("overtake"), ["ambulance"], str(tiny_model))


def test_one_network_shared_by_several_agents(tmp_path):
    from agents.base import make_policies

    output = tmp_path / "cars.pt"
    code = main(["distill", *TINY, "--agent", "car_1,car_0", "--others",
                 "ambulance=scripted:lane;ambulance=scripted:yield", "--output", str(output)])
    assert code == 0
    config = json.loads(output.with_suffix(".json").read_text())
    assert config["agents"] == ["car_0", "car_1"] and set(config["history"][0]["level_1"]) == {"car_0", "car_1"}
    assert list(config)[-len(PROVENANCE):] == list(PROVENANCE)  # as goop train's and train-shared's configs
    assert config["others"] == "ambulance=scripted:lane;ambulance=scripted:yield"  # played in turn
    assert config["history"][0]["samples"] == 2 * 2 * get_scenario("highway").T_g  # both cars, every step
    env = GoopEnv("highway", perturb=True)
    policies = make_policies(env, {"ambulance": "scripted:lane", "car_0": f"distilled:{output}",
                                   "car_1": f"distilled:{output}"})
    assert all(a[0] is b[0] for a, b in zip(policies["car_0"].layers, policies["car_1"].layers))  # one network
    record = rollout(env, policies, seed=1)
    assert record.steps > 0


SHIPPED_MODELS = sorted((ROOT / "models").glob("*.pt"))


def test_the_distilled_models_are_shipped():
    names = {p.name for p in SHIPPED_MODELS}
    assert {"ambulance_distilled.pt", "ambulance_distilled_mixed.pt", "cars_distilled.pt"} <= names


@pytest.mark.parametrize("path", [p for p in SHIPPED_MODELS if p.is_file()], ids=lambda p: p.name)
def test_shipped_model_records_the_current_scenario_and_acts(path):
    import warnings

    from agents.distilled import make_distilled

    config = json.loads(path.with_suffix(".json").read_text())
    # the game it learned (its teacher's planner defaults are recorded too, and may be older ones)
    assert not game_differences(config["scenario_spec"], get_scenario(config["scenario"]).to_dict())
    env = GoopEnv(config["scenario"], perturb=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        policies = make_distilled(env, config.get("agents") or [config["agent"]], str(path))
    observations, _ = env.reset(seed=0)
    for agent, policy in policies.items():
        assert env.action_space(agent).contains(np.asarray(policy.act(observations[agent]), dtype=np.float32))
