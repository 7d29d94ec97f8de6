"""Scripted drivers and the shared rollout loop: every scenario runs to the end, reproducibly."""

import json

import numpy as np
import pytest

from agents import make_policies, parse_assignments
from goop_env import GoopEnv
from goop_env.rollout import RolloutRecord, rollout
from goop_env.scenarios import SCENARIOS

TEAM = "ambulance=scripted:lane,all=scripted:yield"


def run(name, seed, perturb=False):
    env = GoopEnv(name, perturb=perturb)
    policies = make_policies(env, parse_assignments(TEAM, env.possible_agents))
    return rollout(env, policies, seed=seed), env


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scripted_rollout_runs_to_the_end_and_repeats(name):
    first, env = run(name, seed=4, perturb=True)
    second, _ = run(name, seed=4, perturb=True)
    assert first.steps == env.T_g and not first.terminated
    assert not any(first.collision.values())
    np.testing.assert_array_equal(first.states_array, second.states_array)
    assert first.violations == second.violations
    N = len(env.possible_agents)
    assert first.states_array.shape == (env.T_g + 1, N, env.model.state_dim)
    assert first.actions_array.shape == (env.T_g, N, env.model.control_dim)


def test_yielding_car_pulls_over_for_the_ambulance():
    from agents.scripted import DriverConfig

    record, env = run("highway", seed=0)
    y = record.states_array[:, 1, 1]  # car_0 lateral position
    # pulled over towards the road edge (lane 0's centre is y = 0), to the edge margin inside the hard limit
    target = env.road.limit_low + DriverConfig().edge_margin
    assert target - 1e-6 < y.min() < target + 0.05 and not any(record.collision.values())


@pytest.mark.parametrize("name", ["highway", "city"])
def test_overtaking_ambulance_passes_after_the_oncoming_car_has_gone_by(name):
    """scripted:overtake with the scripted cars (car_0 yields, car_1 keeps its lane) on five
    validation variations: no crash, the goal line crossed every time, and the ambulance pulls
    out into the oncoming lane only once car_1 is behind it."""
    env = GoopEnv(name, perturb=True)
    team = parse_assignments("ambulance=scripted:overtake,car_0=scripted:yield,car_1=scripted:lane", env.possible_agents)
    for seed in range(11_000, 11_005):
        record = rollout(env, make_policies(env, team), seed=seed)
        assert not record.terminated and record.outcome["ambulance"] == "success", seed
        X = record.states_array  # (T + 1, N, n)
        out = int(np.argmax(X[:, 0, 1] > env.road.widths[0] / 2))  # its centre first over the lane line
        assert out > 0 and X[out, 2, 0] < X[out, 0, 0], seed


def test_record_round_trips_through_json(tmp_path):
    record, _ = run("city", seed=1)
    path = tmp_path / "r.json"
    record.save(path)
    json.loads(path.read_text())
    again = RolloutRecord.load(path)
    assert again.steps == record.steps and again.states == record.states and again.policies == record.policies


def test_assignments():
    agents = ["ambulance", "car_0", "car_1"]
    assert parse_assignments("all=scripted:lane,car_0=scripted:yield", agents)["car_0"] == "scripted:yield"
    with pytest.raises(ValueError, match="truck"):
        parse_assignments("truck=scripted", agents)
    with pytest.raises(ValueError, match="car_1"):
        parse_assignments("ambulance=scripted,car_0=scripted", agents)
    with pytest.raises(ValueError, match="unicorn"):
        make_policies(GoopEnv("highway"), parse_assignments("all=unicorn", agents))
    with pytest.raises(ValueError, match="hover"):
        make_policies(GoopEnv("highway"), parse_assignments("all=scripted:hover", agents))
