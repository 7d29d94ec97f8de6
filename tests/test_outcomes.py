"""Outcomes, progress and the reward that agrees with them (goop_env.outcomes): one exclusive
outcome per agent and episode, reported at the last step; progress against the ride at the
limits; returns ordered pass > stopping short > crash on every task."""

from dataclasses import replace

import numpy as np
import pytest

from agents.base import make_policies
from goop_env.dynamics import make_model
from goop_env.env import GoopEnv
from goop_env.outcomes import OUTCOMES, crash_penalty, success_bonus
from goop_env.rollout import rollout
from goop_env.scenarios import SCENARIOS, get_scenario


def _random_episode(env, seed):
    rng = np.random.default_rng(seed)
    obs, infos = env.reset(seed=seed)
    assert all(i["outcome"] == "" and not i["is_success"] for i in infos.values())
    returns = dict.fromkeys(env.possible_agents, 0.0)
    while env.agents:
        live = list(env.agents)
        actions = {a: np.array([rng.uniform(-1, 4), rng.normal(0, 0.02)]) if env.model.name == "kinematic_bicycle"
                   else rng.uniform(-4, 4, 2) for a in live}
        obs, rewards, terms, truncs, infos = env.step(actions)
        for a in live:
            returns[a] += rewards[a]
        if env.agents:
            assert all(i["outcome"] == "" for i in infos.values())
    return returns, infos


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_agent_ends_in_one_outcome_and_the_return_bounds_hold(name):
    """Random play: at the last step every agent has one outcome of OUTCOMES (a collision if it
    collided, off_road if its centre left the drivable area, success by its rule, else timeout),
    ``is_success`` says whether it is success, progress is in [0, 1]; and the returns lie in the
    ranges goop_env.outcomes states for each outcome."""
    env = GoopEnv(name, perturb=True)
    seen = set()
    for seed in range(4):
        returns, infos = _random_episode(env, seed)
        for p in env.scenario.players:
            info, K = infos[p.name], p.preference.K
            assert info["outcome"] in OUTCOMES and info["is_success"] == (info["outcome"] == "success")
            assert 0.0 <= info["progress"] <= 1.0
            if info["collision"]:
                assert info["outcome"] == "collision"
            elif info["off_limits"]:
                assert info["outcome"] == "off_road"
            R, bound = returns[p.name], ((1 << K) - 1) * env.T_g
            if info["outcome"] in ("collision", "off_road"):
                assert R < -(1 << K) * env.T_g
            elif p.role == "ambulance" and info["outcome"] == "success":
                assert R > env.T_g
            else:
                assert -bound < R <= 0.0
            seen.add(info["outcome"])
    assert seen & {"collision", "off_road"}  # random play crashes somewhere


def _team(env, kind):
    cars = [a for a in env.possible_agents if a != "ambulance"]
    if kind == "pass":  # the planner ambulance; planner cars in the paper's games, scripted ones in traffic
        return {"ambulance": "lexibr", **{c: "lexibr" if len(cars) == 2 else "scripted:lane" for c in cars}}
    if kind == "short":  # the lane keeper follows the car ahead and never passes it
        return {"ambulance": "scripted:lane", **{c: "scripted:lane" for c in cars}}
    return {"ambulance": "scripted:constant", **{c: "scripted:lane" for c in cars}}  # into the car ahead


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_returns_order_a_pass_over_stopping_short_over_a_crash(name):
    """On every task, the canonical behaviours of the planner and the scripted drivers (seed 0):
    the ambulance that passes its goal line without a crash returns more than the one that stops
    short of it, which returns more than the one that crashes; their outcomes say the same."""
    env = GoopEnv(name)
    got = {}
    for kind in ("pass", "short", "crash"):
        record = rollout(env, make_policies(env, _team(env, kind)), seed=0)
        got[kind] = (record.outcome["ambulance"], sum(record.rewards["ambulance"]), record.progress["ambulance"])
    assert got["pass"][0] == "success" and got["short"][0] == "timeout" and got["crash"][0] == "collision", got
    assert got["pass"][1] > got["short"][1] > got["crash"][1], got
    assert got["pass"][2] == 1.0 and got["crash"][2] < got["short"][2] < 1.0, got


@pytest.mark.parametrize("model_name", ["double_integrator", "kinematic_bicycle"])
def test_full_throttle_travel_is_the_environment_stepping_at_full_throttle(model_name):
    """model.full_throttle_travel (the ceiling of progress) equals rolling the model out at full
    acceleration with the environment's clipping, with and without a top speed."""
    model = make_model(model_name, dt=0.1, accel_max=4.0)
    for speed, top, steps in ((12.0, 14.0, 180), (3.0, None, 50), (14.0, 14.0, 7), (0.0, 5.0, 1)):
        x0 = model.state_from_velocity(0.0, 0.0, speed, 0.0)
        u = model.control_from_acceleration(x0, model.accel_max, 0.0, 1.0)
        X, _ = model.roll_out(x0, np.tile(u, (steps, 1)), model.velocity_bounds(1.0, top))
        assert model.full_throttle_travel(speed, steps, top) == pytest.approx(X[-1, 0], abs=1e-9)
        batched = model.full_throttle_travel(np.array([speed, speed]), steps, top)
        np.testing.assert_allclose(batched, X[-1, 0], atol=1e-9)


def test_progress_is_one_at_the_limits_and_zero_standing_still():
    """The ambulance alone on the road at full throttle gains what the ceiling gains (progress 1,
    success); braking to a standstill at once gains only its braking distance (about 18.6 m of the
    200 m the ceiling gains)."""
    highway = get_scenario("highway")
    alone = replace(highway, players=highway.players[:1], planner=replace(highway.planner, order=None))
    env = GoopEnv(alone)
    for accel, check in ((4.0, lambda i: i["progress"] == pytest.approx(1.0) and i["outcome"] == "success"),
                         (-4.0, lambda i: 0.05 < i["progress"] < 0.1 and i["outcome"] == "timeout")):
        env.reset(seed=0)
        while env.agents:
            _, _, _, _, infos = env.step({"ambulance": np.array([accel, 0.0])})
        assert check(infos["ambulance"]), infos["ambulance"]


def test_success_bonus_and_crash_penalty_state_the_ordering():
    for K in (1, 2, 3, 4):
        worst_steps = ((1 << K) - 1) * 180
        assert success_bonus(K, 180) - worst_steps > 0  # a success returns more than any episode without one
        assert success_bonus(K, 180) - crash_penalty(K, 180) < -worst_steps  # a crash less than any without one
