"""The parallel environment: PettingZoo API conformance, spaces, rewards, termination, bad input."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import goop_env
from goop_env import GoopEnv
from goop_env.env import joint_state
from goop_env.scenarios import SCENARIOS

NAMES = sorted(SCENARIOS)


@pytest.mark.parametrize("name", NAMES)
def test_parallel_api(name):
    parallel_api_test(goop_env.parallel_env(name), num_cycles=60)


_DOCS = Path(__file__).resolve().parent / "data" / "scenarios"
# scenario files of the Result 1 research (docs/research-history.md), kept as fixtures
SCENARIO_FILES = sorted(str(p.relative_to(_DOCS)) for p in _DOCS.rglob("*.toml"))


def test_the_shipped_scenario_files_are_found():
    assert "c1-highway.toml" in SCENARIO_FILES and len(SCENARIO_FILES) >= 4


@pytest.mark.parametrize("path", SCENARIO_FILES)
def test_parallel_api_on_every_shipped_scenario_file(path):
    from goop_env.scenarios import load_scenario

    parallel_api_test(GoopEnv(load_scenario(_DOCS / path)), num_cycles=30)


@pytest.mark.parametrize("name", NAMES)
def test_parallel_seed(name):
    parallel_seed_test(lambda: goop_env.parallel_env(name, perturb=True))


def test_aec_api():
    api_test(goop_env.env("highway"), num_cycles=40)


@pytest.mark.parametrize("env_id", sorted(goop_env.REGISTERED_IDS))
def test_registered_ids(env_id):
    if not hasattr(pettingzoo, "make"):
        pytest.skip("this pettingzoo version has no registry")
    env = pettingzoo.make("parallel", env_id)
    obs, _ = env.reset(seed=0)
    assert set(obs) == set(env.possible_agents)
    assert env.possible_agents == goop_env.get_scenario(goop_env.REGISTERED_IDS[env_id]).agents


def test_spaces_identical_and_cached():
    env = GoopEnv("highway")
    obs_spaces = [env.observation_space(a) for a in env.possible_agents]
    act_spaces = [env.action_space(a) for a in env.possible_agents]
    assert all(s is obs_spaces[0] for s in obs_spaces) and all(s is act_spaces[0] for s in act_spaces)
    assert env.observation_space("car_0") is env.observation_space("car_0")
    assert env.action_space("ambulance").shape == (2,)


def test_observation_carries_joint_state_ego_first_and_role():
    env = GoopEnv("highway")
    obs, _ = env.reset(seed=0)
    n = env.model.state_dim
    for agent in env.possible_agents:
        o = obs[agent]
        assert env.observation_space(agent).contains(o)
        np.testing.assert_allclose(o[:n], env.joint_state()[env.possible_agents.index(agent)])
        np.testing.assert_allclose(joint_state(o, agent, env.possible_agents, n), env.joint_state())
        assert o[n] == (1.0 if agent == "ambulance" else 0.0)
        np.testing.assert_allclose(o[-3:-1], env.scenario.player(agent).goal)
        assert o[-1] == 0.0


def test_violations_and_rewards_are_per_level_and_deterministic():
    def run():
        env = GoopEnv("city")
        env.reset(seed=3)
        rng = np.random.default_rng(3)
        out = []
        while env.agents:
            _, rew, _, _, infos = env.step({a: rng.uniform(-4, 4, 2) for a in env.agents})
            out.append((rew, {a: infos[a]["violations"].copy() for a in infos}))
        return out

    first, second = run(), run()
    assert len(first) == len(second)
    for (r1, v1), (r2, v2) in zip(first, second):
        assert r1 == r2
        for a in v1:
            np.testing.assert_array_equal(v1[a], v2[a])
    env = GoopEnv("city")
    assert all(len(first[0][1][a]) == env.scenario.player(a).preference.K for a in env.possible_agents)


def test_truncates_at_game_length():
    env = GoopEnv("overtake", max_cycles=7)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(2) for a in env.agents})
        steps += 1
    assert steps == 7 and all(trunc.values()) and not any(term.values())


def test_collision_terminates_and_is_penalised():
    env = GoopEnv("highway")
    env.reset(seed=0)
    # ambulance (12 m/s) drives into car_0 (8 m/s, 16 m ahead) if the car brakes and nobody steers
    for _ in range(200):
        obs, rew, term, trunc, infos = env.step({a: np.array([-4.0 if a == "car_0" else 0.0, 0.0]) for a in env.agents})
        if not env.agents:
            break
    assert all(term.values()) and infos["ambulance"]["collision"] and infos["car_0"]["collision"]
    assert rew["ambulance"] < -(2 ** 2)
    assert not infos["car_1"]["collision"]


def test_state_is_global():
    env = GoopEnv("highway")
    env.reset(seed=0)
    env.step({a: np.ones(2) for a in env.agents})
    s = env.state()
    assert s.shape == env.state_space.shape
    np.testing.assert_allclose(s[:-1], env.joint_state().ravel())
    assert s[-1] == pytest.approx(env.dt)


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"ambulance": np.zeros(3)}, "ambulance"),
        ({"ambulance": np.array([np.nan, 0.0])}, "finite"),
        ({"ambulance": np.array([np.inf, 0.0])}, "finite"),
        ({"ambulance": "fast"}, "ambulance"),
        ({"truck": np.zeros(2)}, "truck"),
    ],
)
def test_bad_actions_raise_and_env_stays_usable(bad, match):
    env = GoopEnv("highway")
    env.reset(seed=0)
    before = env.joint_state()
    actions = {a: np.zeros(2) for a in env.agents}
    actions.update(bad)
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    np.testing.assert_array_equal(env.joint_state(), before)
    env.step({a: np.zeros(2) for a in env.agents})  # still usable
    assert env.t == 1


def test_missing_and_finished_agents_raise():
    env = GoopEnv("highway", max_cycles=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        env.step({"ambulance": np.zeros(2)})
    env.step({a: np.zeros(2) for a in env.agents})
    with pytest.raises(ValueError, match="done"):
        env.step({"ambulance": np.zeros(2)})
    env.reset(seed=0)
    assert env.agents == env.possible_agents


def test_out_of_bounds_actions_are_clipped():
    env = GoopEnv("highway")
    env.reset(seed=0)
    env.step({a: np.array([100.0, -100.0]) for a in env.agents})
    np.testing.assert_allclose(env.last_actions, np.tile(env.model.control_high * [1, -1], (3, 1)))


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="unicorn"):
        GoopEnv("unicorn")
    with pytest.raises(ValueError, match="render_mode"):
        GoopEnv("highway", render_mode="svg")
    with pytest.raises(ValueError, match="max_cycles"):
        GoopEnv("highway", max_cycles=0)


def test_perturbation_varies_with_seed_and_repeats_under_it():
    env = GoopEnv("overtake", perturb=True)
    env.reset(seed=1)
    a = env.joint_state()
    env.reset(seed=1)
    b = env.joint_state()
    env.reset(seed=2)
    c = env.joint_state()
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize("seed", [-1, 1.5, "7", True])
def test_a_bad_reset_seed_is_a_value_error_naming_it(seed):
    from goop_env.vector import GoopVectorEnv

    env = GoopEnv("highway")
    env.reset(seed=3)
    before = env.joint_state().copy()
    with pytest.raises(ValueError, match=f"seed must be a non-negative integer, got {seed!r}"):
        env.reset(seed=seed)
    np.testing.assert_array_equal(env.joint_state(), before)  # nothing was reset
    with pytest.raises(ValueError, match="non-negative integer"):
        GoopVectorEnv("highway", num_envs=2).reset(seed=seed)
    with pytest.raises(ValueError, match="non-negative integer"):
        GoopVectorEnv("highway", num_envs=2).reset(seed=[0, -2])
    env.reset(seed=np.int64(4))  # numpy integers are seeds too


def test_goal_is_a_line_crossed_at_any_lateral_position_and_any_speed():
    """A goal is the line x = gx across the road: a fast vehicle that jumps over it between two
    samples, off the goal's lateral position, has reached it, and it stays behind it (distance 0)."""
    highway = goop_env.get_scenario("highway")
    ambulance = replace(highway.players[0], max_speed=None)  # the model's top speed: 40 m/s stays 40 m/s
    env = GoopEnv(replace(highway, players=(ambulance,) + highway.players[1:]))
    env.reset(seed=0)
    goal = np.array(env.scenario.player("ambulance").goal)
    x = env.x.copy()
    speed = 4.0 / env.scenario.dt  # 4 m per step: the samples straddle the line
    assert env.model.speed_bounds is None or env.model.speed_bounds[1] >= speed
    x[0] = env.model.state_from_velocity(goal[0] - 2.0, goal[1] + 1.0, speed, 0.0)  # 1 m to the side of the goal
    env.x = x
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    assert infos["ambulance"]["goal_distance"] == 0.0 and infos["ambulance"]["goal_reached"]
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    assert infos["ambulance"]["goal_reached"] and infos["ambulance"]["goal_distance"] == 0.0
    short = x.copy()
    short[0] = env.model.state_from_velocity(goal[0] - 60.0, goal[1], 1.0, 0.0)
    env.reset(seed=0)
    env.x = short
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    assert not infos["ambulance"]["goal_reached"] and infos["ambulance"]["goal_distance"] == pytest.approx(59.9)
