"""Observation and action types: PettingZoo conformance for every combination, bounds that hold
under extreme actions, the content of each type, discrete meta-actions, mixed teams of planner,
scripted and other policies under every type, and the padded violations."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import goop_env
from goop_env import GoopEnv
from goop_env.actions import META_ACTIONS, DiscreteMetaAction
from goop_env.observations import KinematicsObservation, OccupancyObservation
from goop_env.rollout import rollout
from goop_env.scenarios import SCENARIOS, get_scenario, load_scenario

from agents.base import make_policies

OBSERVATIONS = ("full", "kinematics", "occupancy")
ACTIONS = ("continuous", "unit", "discrete")
NAMES = sorted(SCENARIOS)
REFERENCE = Path(__file__).parent / "data" / "highway_seed0_planner_reference.json"


def _bicycle(name: str):
    """A built-in scenario on the kinematic bicycle, with a top speed for its first player."""
    sc = get_scenario(name)
    players = (replace(sc.players[0], max_speed=14.0),) + sc.players[1:]
    return replace(sc, name=f"{name}-bicycle", dynamics="kinematic_bicycle",
                   dynamics_params={"accel_max": 4.0, "steer_max": 0.4}, players=players)


SCENARIOS_UNDER_TEST = [*NAMES, _bicycle("highway"), _bicycle("overtake")]


@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("observation", OBSERVATIONS)
@pytest.mark.parametrize("name", NAMES)
def test_pettingzoo_api_for_every_type(name, observation, action):
    parallel_api_test(goop_env.parallel_env(name, observation=observation, action=action), num_cycles=25)
    parallel_seed_test(lambda: goop_env.parallel_env(name, perturb=True, observation=observation, action=action))
    api_test(goop_env.env(name, observation=observation, action=action), num_cycles=10)


@pytest.mark.parametrize("observation", OBSERVATIONS)
def test_spaces_are_float32_finite_identical_and_cached(observation):
    for action in ACTIONS:
        env = GoopEnv("highway", observation=observation, action=action)
        spaces = [env.observation_space(a) for a in env.possible_agents]
        assert all(s is spaces[0] for s in spaces) and spaces[0] is env.observation_space("car_0")
        assert spaces[0].dtype == np.float32 and np.all(np.isfinite(spaces[0].low)) and np.all(np.isfinite(spaces[0].high))
        assert all(env.action_space(a) is env.action_space("ambulance") for a in env.possible_agents)
        if action != "discrete":
            assert env.action_space("ambulance").dtype == np.float32
    assert env.state_space.dtype == np.float32 and np.all(np.isfinite(env.state_space.high))


def _extreme_actions(env, rng):
    """Full throttle / steer every step: each corner of the action box held for a whole episode,
    then random corners; for discrete actions each meta-action held, then random ones."""
    space = env.action_space("ambulance")
    if hasattr(space, "n"):
        plans = [lambda t, a=a: a for a in range(space.n)] + [lambda t: int(rng.integers(space.n))]
    else:
        low, high = space.low.astype(float), space.high.astype(float)
        corners = [np.where(np.array(bits, bool), high, low) for bits in np.ndindex(*(2,) * low.size)]
        plans = [lambda t, c=c: c for c in corners] + [lambda t: corners[int(rng.integers(len(corners)))]]
    return plans


@pytest.mark.parametrize("scenario", SCENARIOS_UNDER_TEST, ids=lambda s: s if isinstance(s, str) else s.name)
def test_observations_stay_in_their_space_under_extreme_actions_without_clipping(scenario):
    """The safety-net clipping is turned off: every observation of every episode is still inside
    its space, and every vehicle's state inside the vehicle box."""
    rng = np.random.default_rng(0)
    for observation in OBSERVATIONS:
        for action in ("unit", "discrete"):
            env = GoopEnv(scenario, perturb=True, observation=observation, action=action)
            env.observation_type._clipped = lambda values: values  # no safety net
            space, (low, high) = env.observation_space("ambulance"), env.vehicle_box
            for episode, plan in enumerate(_extreme_actions(env, rng)):
                obs, _ = env.reset(seed=episode)
                while True:
                    for a, o in obs.items():
                        assert space.contains(o), (observation, action, episode, env.t, a, o[~((o >= space.low) & (o <= space.high))])
                    assert np.all((env.x >= low) & (env.x <= high)), (episode, env.t, env.x)
                    assert env.state_space.contains(env.state())
                    if not env.agents:
                        break
                    obs, *_ = env.step({a: plan(env.t) for a in env.agents})


def test_observations_are_clipped_into_the_space_when_a_state_is_set_by_hand():
    for observation in OBSERVATIONS:
        env = GoopEnv("highway", observation=observation)
        env.reset(seed=0)
        env.x = env.x + 1e4
        for o in env._observations().values():
            assert env.observation_space("ambulance").contains(o)


def test_full_observation_is_the_joint_state_in_float32():
    env = GoopEnv("highway")
    obs, _ = env.reset(seed=0)
    n = env.model.state_dim
    for i, agent in enumerate(env.possible_agents):
        assert obs[agent].dtype == np.float32
        np.testing.assert_array_equal(obs[agent][:n], env.x[i].astype(np.float32))


def test_kinematics_is_ego_relative_nearest_first_in_the_lane_frame():
    env = GoopEnv("highway", observation=KinematicsObservation(n_slots=3))
    obs, _ = env.reset(seed=0)
    road, sc = env.road, env.scenario
    L, W, V = road.length, road.limit_high - road.limit_low, env.speed_bound
    y_c = 0.5 * (road.limit_low + road.limit_high)  # the centre of the drivable area
    me, c0, c1 = (sc.player(a) for a in ("ambulance", "car_0", "car_1"))
    (x, y), (vx, _), (gx, gy) = me.position, me.velocity, me.goal
    amb, car_1 = obs["ambulance"], obs["car_1"]
    assert amb.shape == (7 + 6 * 3,)
    np.testing.assert_allclose(amb[:7], [1.0, (y - y_c) / (W / 2), vx / V, 0.0, (gx - x) / L, (gy - y) / W, -1.0],
                               atol=1e-6)
    # nearest first: car_0 ahead in the ambulance's lane, then car_1 further ahead in the oncoming lane, to the
    # left; the third slot is empty
    ahead_0, ahead_1, left_1 = c0.position[0] - x, c1.position[0] - x, c1.position[1] - y
    assert c0.position[1] == y and 0.0 < ahead_0 < np.hypot(ahead_1, left_1) and left_1 > 0.0
    np.testing.assert_allclose(amb[7:13], [1.0, 0.0, ahead_0 / L, 0.0, (c0.velocity[0] - vx) / (2 * V), 0.0], atol=1e-6)
    np.testing.assert_allclose(amb[13:19], [1.0, 0.0, ahead_1 / L, left_1 / W, (c1.velocity[0] - vx) / (2 * V), 0.0],
                               atol=1e-6)
    assert not amb[19:].any()
    # car_1 drives -x: in its frame the ambulance (behind it in x) is ahead and, as it sees car_1, to its left
    assert road.directions[c1.lane] == -1.0
    slot = car_1[7:13] if car_1[8] == 1.0 else car_1[13:19]
    np.testing.assert_allclose(slot, [1.0, 1.0, ahead_1 / L, left_1 / W, -(vx - c1.velocity[0]) / (2 * V), 0.0],
                               atol=1e-6)  # closing in
    assert car_1[2] == pytest.approx(-c1.velocity[0] / V)  # its own velocity forward


def test_occupancy_grid_channels():
    grid_type = OccupancyObservation(x_range=(-20, 80), y_range=(-12, 12), cell=(4, 2))
    env = GoopEnv("highway", observation=grid_type)
    obs, _ = env.reset(seed=0)
    grid, road, sc = obs["ambulance"], env.road, env.scenario
    assert grid.shape == (6, 12, 25)
    (x, y), me = sc.player("ambulance").position, sc.player("ambulance")

    def cell(name):  # the (row, column) of a player's start, relative to the ambulance's (which drives +x)
        px, py = sc.player(name).position
        return int((py - y + 12) // 2), int((px - x + 20) // 4)

    ego_row, ego_col = cell("ambulance")
    assert (ego_row, ego_col) == (6, 5)  # (0 - (-12)) / 2, (0 - (-20)) / 4
    assert grid[0, ego_row, ego_col] == 1 and grid[3, ego_row, ego_col] == 1  # itself, the ambulance
    assert grid[1, ego_row, ego_col] == pytest.approx(me.velocity[0] / env.speed_bound)
    (r0, k0), (r1, k1) = cell("car_0"), cell("car_1")
    assert r0 == ego_row and k0 > ego_col and (r1, k1) != (r0, k0) and r1 > ego_row  # ahead; car_1 to the left
    assert grid[0, r0, k0] == 1 and grid[3, r0, k0] == 0  # car_0, ahead in the ambulance's lane
    assert grid[1, r0, k0] == pytest.approx(sc.player("car_0").velocity[0] / env.speed_bound)
    assert grid[0, r1, k1] == 1 and grid[3, r1, k1] == 0  # car_1, ahead in the oncoming lane
    assert grid[1, r1, k1] == pytest.approx(sc.player("car_1").velocity[0] / env.speed_bound)  # coming towards it
    assert grid[0].sum() == 3
    # drivable rows: centre lateral positions -11 .. 11 m around the ego's y; the area is the road's hard limits
    rows = y + (-12 + (np.arange(12) + 0.5) * 2)
    drivable = ((rows >= road.limit_low) & (rows <= road.limit_high)).astype(np.float32)
    assert drivable.any() and not drivable.all()
    np.testing.assert_array_equal(grid[4, :, 0], drivable)
    assert me.goal[0] - x > grid_type.x_range[1] and me.goal[1] == y  # the goal is off the grid, straight ahead:
    assert grid[5, ego_row, -1] == 1 and grid[5].sum() == 1  # the compass cell
    with pytest.raises(ValueError, match="whole number"):
        OccupancyObservation(x_range=(-20, 61), cell=(4, 2))


def test_discrete_meta_actions_change_lane_and_speed():
    sc = get_scenario("highway")
    road = sc.make_road()
    # car_1 far away, and car_0 ahead out of the ambulance's way while it changes lanes: the built-in lanes are
    # narrower than the collision ellipse (passing side by side at the lane centres is a collision); car_0 has no
    # top speed of its own, so that "faster" shows beyond it
    assert road.lane_centre(1) - road.lane_centre(0) < sc.collision_width
    car_0 = replace(sc.players[1], position=(40.0, road.lane_centre(0)), max_speed=None)
    car_1 = replace(sc.players[2], position=(road.length, road.lane_centre(1)))
    sc = replace(sc, players=(sc.players[0], car_0, car_1))
    env = GoopEnv(sc, action=DiscreteMetaAction(speed_step=3.0))
    model = env.model
    env.reset(seed=0)
    for _ in range(50):  # the ambulance: lane left (onto the oncoming lane), every step
        env.step({"ambulance": 0, "car_0": 1, "car_1": 1})
    assert env.agents and env.x[0, 1] == pytest.approx(env.road.lane_centre(1), abs=0.1)
    np.testing.assert_allclose(model.position(env.x[1])[1], road.lane_centre(0), atol=1e-9)  # idle keeps all
    np.testing.assert_allclose(model.velocity(env.x[1]), car_0.velocity, atol=1e-9)
    env.reset(seed=0)
    for _ in range(40):
        env.step({"ambulance": 4, "car_0": 3, "car_1": 2})  # car_1's right (in its direction) is no lane: stays
    assert env.agents and 0.0 <= model.speed(env.x[0]) < 0.5 and model.speed(env.x[1]) > car_0.velocity[0] + 12.0
    assert env.x[2, 1] == pytest.approx(road.lane_centre(1), abs=1e-9)


@pytest.mark.parametrize("bad", [5, -1, 2.5, "left", np.array([1, 2]), True])
def test_bad_discrete_action_names_agent_and_value(bad):
    env = GoopEnv("highway", action="discrete")
    env.reset(seed=0)
    before = env.x.copy()
    with pytest.raises(ValueError, match=r"car_0.*0\.\.4.*lane_left.*got"):
        env.step({"ambulance": 1, "car_0": bad, "car_1": 1})
    np.testing.assert_array_equal(env.x, before)
    env.step({"ambulance": np.int64(3), "car_0": np.array(1), "car_1": 1.0})  # numpy and integral floats are fine
    assert env.t == 1


def test_unknown_types_are_refused():
    with pytest.raises(ValueError, match="observation type 'lidar'"):
        GoopEnv("highway", observation="lidar")
    with pytest.raises(ValueError, match="action type 'joystick'"):
        GoopEnv("highway", action="joystick")
    with pytest.raises(ValueError, match="n_slots"):
        KinematicsObservation(n_slots=0)


def test_scenario_file_sets_the_default_types(tmp_path):
    sc = replace(get_scenario("overtake"), observation="kinematics", action="discrete")
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    loaded = load_scenario(path)
    assert loaded == sc
    env = GoopEnv(loaded)
    assert env.observation_type.name == "kinematics" and env.action_type.name == "discrete"
    assert GoopEnv(loaded, observation="full").observation_type.name == "full"  # the env option wins
    assert "observation" not in get_scenario("overtake").to_dict()  # defaults are not written
    with pytest.raises(ValueError, match="observation"):
        replace(sc, observation="lidar")


def test_violations_padded_have_the_scenarios_largest_K():
    env = GoopEnv("highway")  # the ambulance has fewer levels than the cars
    K = {p.name: p.preference.K for p in env.scenario.players}
    K_max = max(K.values())
    assert K["ambulance"] < K_max == K["car_0"]
    _, infos = env.reset(seed=0)
    assert {a: infos[a]["violations_padded"].shape for a in infos} == {a: (K_max,) for a in env.possible_agents}
    _, _, _, _, infos = env.step({a: np.array([4.0, 4.0]) for a in env.agents})
    v, padded = infos["ambulance"]["violations"], infos["ambulance"]["violations_padded"]
    assert v.shape == (K["ambulance"],) and not padded[K["ambulance"]:].any()
    np.testing.assert_array_equal(padded[:K["ambulance"]], v)
    np.testing.assert_array_equal(infos["car_0"]["violations_padded"], infos["car_0"]["violations"])


class _RandomPolicy:
    """Samples the environment's action space (a learned policy's shape: any action of the type)."""

    def __init__(self, env, agent):
        self.space = env.action_space(agent)

    def reset(self, seed=None):
        self.space.seed(seed)

    def act(self, observation):
        return self.space.sample()


@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("observation", OBSERVATIONS)
def test_mixed_team_plays_a_full_episode_under_every_type(observation, action):
    env = GoopEnv("highway", observation=observation, action=action)
    policies = make_policies(env, {"ambulance": "lexibr", "car_0": "scripted:yield"})
    policies["car_1"] = _RandomPolicy(env, "car_1")
    record = rollout(env, policies, seed=0)
    assert record.steps >= 1 and policies["ambulance"].stats()["stages"]
    assert record.steps == env.T_g or record.terminated


def test_planner_trajectory_under_full_continuous_is_unchanged():
    """The seed-0 highway episodes (all lexibr; lexibr with scripted cars) recorded in tests/data
    (first from the code before the observation and action types, so that they were shown not to
    change the game): the same states within 1e-6 (m, rad, m/s), far below any change of the game
    but above the last-bit differences of another CPU's floating point (1.6e-10 seen on an AMD
    EPYC host). A change of the game on purpose regenerates them: ``python tests/test_spaces.py``."""
    reference = json.loads(REFERENCE.read_text())
    for key in ("all_lexibr", "mixed"):
        env = GoopEnv("highway")
        record = rollout(env, make_policies(env, reference[key]["policies"]), seed=0)
        np.testing.assert_allclose(record.states_array, np.array(reference[key]["states"]), rtol=0, atol=1e-6)


def test_planner_emits_the_env_action_type():
    for action, check in (("unit", lambda a: a.shape == (2,) and np.all(np.abs(a) <= 1)),
                          ("discrete", lambda a: isinstance(a, (int, np.integer)) and 0 <= a < len(META_ACTIONS))):
        env = GoopEnv("overtake", action=action, observation="kinematics")
        policies = make_policies(env, {"ambulance": "lexibr", "car_0": "scripted:lane", "car_1": "scripted:yield"})
        obs, _ = env.reset(seed=0)
        for p in policies.values():
            p.reset(0)
        assert all(check(policies[a].act(obs[a])) for a in env.agents)


@pytest.mark.parametrize("model_name", ["double_integrator", "kinematic_bicycle"])
def test_reachable_box_holds_every_state_of_long_extreme_runs(model_name):
    """``model.reachable_box`` (what the observation bounds are made of) without the episode's
    termination: bang-bang controls for the whole horizon from random starts in the box."""
    from goop_env.dynamics import make_model

    model = make_model(model_name, dt=0.1, accel_max=4.0)
    rng = np.random.default_rng(1)
    start_low, start_high = model.state_from_velocity(-1.0, -1.0, 8.0, 0.0), model.state_from_velocity(1.0, 1.0, 12.0, 0.0)
    bounds = model.velocity_bounds(1.0, 20.0)
    steps = 60
    low, high = model.reachable_box(start_low, start_high, steps, bounds)
    assert np.all(np.isfinite(low)) and np.all(np.isfinite(high))
    corners = [np.where(np.array(bits, bool), model.control_high, model.control_low) for bits in np.ndindex(2, 2)]
    for run in range(40):
        x = rng.uniform(start_low, start_high)
        hold = run % 5 != 4  # hold one corner, or switch at random every step
        u = corners[run % 4]
        for _ in range(steps):
            u = u if hold else corners[int(rng.integers(4))]
            x = model.clip_state(np.asarray(model.step(x, u), float), bounds)
            assert np.all((x >= low) & (x <= high)), (run, x, low, high)


def _record_reference() -> None:
    """Write tests/data's reference episodes (states, and the applied controls beside them) from the
    current code (see the test above), noting the commit they were recorded at."""
    import subprocess

    data = json.loads(REFERENCE.read_text())
    for key in ("all_lexibr", "mixed"):
        env = GoopEnv("highway")
        record = rollout(env, make_policies(env, data[key]["policies"]), seed=0)
        data[key]["states"], data[key]["actions"] = record.states_array.tolist(), record.actions_array.tolist()
    head = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).parent, capture_output=True,
                          text=True).stdout.strip()
    data["recorded_with"] = f"python tests/test_spaces.py at {head or 'an unknown commit'}"
    REFERENCE.write_text(json.dumps(data))


if __name__ == "__main__":
    _record_reference()
