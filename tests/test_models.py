"""The shipped models (models/*.zip): each was trained on the game as it is now, says so in its
config, and acts in it without a warning; a model of another game warns when loaded."""

import json
import warnings
from pathlib import Path

import pytest

from goop.evaluation import HELD_OUT_SEED
from goop.scenarios import resolve_scenario
from goop_env.env import GoopEnv
from goop_env.scenarios import game_differences

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.zip"))


def test_models_are_shipped():
    assert MODELS, "models/ holds no model"


@pytest.mark.parametrize("path", MODELS, ids=[p.name for p in MODELS])
def test_shipped_model_records_the_current_scenario(path):
    config = json.loads(path.with_suffix(".json").read_text())
    current = resolve_scenario(config["scenario"]).to_dict()
    recorded = config["scenario_spec"]
    differing = game_differences(recorded, current)
    assert not differing, f"{path.name} was trained on another game (fields {differing}): retrain it with goop train"
    assert config["perturb"] is True
    if "agents" in config:  # goop train-shared (one policy, several agents): evaluated by goop evaluate only
        assert config["parameter_sharing"] and len(config["agents"]) > 1
        return
    final = config["evaluations"][-1]
    assert final["final"] is True and final["seeds"].startswith(f"{HELD_OUT_SEED}-")  # the held-out variations


@pytest.mark.parametrize("path", MODELS, ids=[p.name for p in MODELS])
def test_shipped_model_loads_without_a_warning_and_warns_in_another_game(path):
    from dataclasses import replace

    from agents.base import make_policies

    config = json.loads(path.with_suffix(".json").read_text())
    scenario = resolve_scenario(config["scenario"])
    team = {a: "scripted:lane" for a in scenario.agents}
    learners = config.get("agents") or [config["agent"]]
    for agent in learners:
        team[agent] = f"sb3:{path}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        policies = make_policies(GoopEnv(scenario), team)
    assert set(learners) <= set(policies)
    changed = replace(scenario, collision_radius=scenario.collision_radius + 0.5)
    with pytest.warns(UserWarning, match=r"another game.*collision_radius"):
        make_policies(GoopEnv(changed), team)
