"""The single-agent Gymnasium view and the SuperSuit parameter-sharing route."""

import warnings

import numpy as np
import pytest

import goop_env
from goop_env.actions import from_unit_action, to_unit_action
from goop_env.env import GoopEnv
from goop_env.vector import GoopLearnerVecEnv, GoopVectorEnv, sb3_vec_env
from goop_env.wrappers import SingleAgentEnv, shared_vec_env

from agents.base import batched_others_from, others_from
from agents.scripted import make_scripted


def _quiet_check(check, env):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        warnings.filterwarnings("ignore", message=".*render modes.*")
        check(env)


def test_gymnasium_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    _quiet_check(check_env, SingleAgentEnv("highway", "ambulance", others_from("scripted:yield", "ambulance"), perturb=True))


def test_sb3_check_env_passes():
    from stable_baselines3.common.env_checker import check_env

    _quiet_check(check_env, SingleAgentEnv("overtake", "car_0", others_from("scripted:lane", "car_0")))


@pytest.mark.parametrize("observation", ["full", "kinematics", "occupancy"])
@pytest.mark.parametrize("action", ["unit", "continuous", "discrete"])
def test_gymnasium_check_env_passes_for_every_type(observation, action):
    from gymnasium.utils.env_checker import check_env

    env = SingleAgentEnv("overtake", "ambulance", others_from("car_0=scripted:yield,car_1=lexibr", "ambulance"),
                         perturb=True, observation=observation, action=action, max_cycles=12)
    _quiet_check(check_env, env)
    assert env.observation_space is env.game.observation_space("ambulance")


def test_sb3_check_env_passes_on_kinematics_and_meta_actions():
    from stable_baselines3.common.env_checker import check_env

    _quiet_check(check_env, SingleAgentEnv("highway", "ambulance", others_from("scripted:yield", "ambulance"),
                                           observation="kinematics", action="discrete"))


def test_spaces_are_float32_and_unit_box():
    env = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"))
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert env.observation_space.shape == env.game.observation_space("ambulance").shape
    obs, _ = env.reset(seed=0)
    game_obs = env.game._observations()["ambulance"]
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs, game_obs)


@pytest.mark.parametrize("unit, expected", [(-1.0, "low"), (1.0, "high"), (0.0, "mid"), (3.0, "high")])
def test_actions_are_rescaled_to_control_bounds(unit, expected):
    env = SingleAgentEnv("highway", "ambulance", others_from("scripted:constant", "ambulance"))
    env.reset(seed=0)
    env.step(np.array([unit, unit], dtype=np.float32))
    low, high = env.game.model.control_low, env.game.model.control_high
    want = {"low": low, "high": high, "mid": (low + high) / 2}[expected]
    np.testing.assert_allclose(env.game.last_actions[0], want)


def test_unit_action_round_trip():
    low, high = np.array([-4.0, -0.5]), np.array([4.0, 0.5])
    u = np.array([1.0, -0.2])
    np.testing.assert_allclose(from_unit_action(to_unit_action(u, low, high), low, high), u)


def test_seeded_reset_replays_the_episode():
    def play(seed):
        env = SingleAgentEnv("highway", "ambulance", others_from("scripted:yield", "ambulance"), perturb=True)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for _ in range(30):
            obs, reward, terminated, truncated, _ = env.step(np.array([0.3, -0.1], dtype=np.float32))
            trace.append(np.append(obs, reward))
            if terminated or truncated:
                break
        return np.concatenate(trace)

    np.testing.assert_array_equal(play(3), play(3))
    assert not np.array_equal(play(3)[:18], play(4)[:18])  # another Monte Carlo variation


def test_episode_ends_as_the_game_does():
    # lane-keeping cars: they keep their speed and, meeting each other, the outer side of their lanes (at their
    # lane centres they would touch on the built-in road's narrow lanes, and that crash would end the game)
    env = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"))
    env.reset(seed=0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))  # brake: no crash
        steps += 1
    assert truncated and not terminated and steps == env.game.T_g
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):  # full throttle into car_0, which keeps its speed (nobody is ahead of it)
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert terminated and info["collision"] and reward < -(2**2) * 10
    with pytest.raises(ValueError, match="ambulance.*reset"):
        env.step(np.zeros(2, dtype=np.float32))


def test_reward_is_the_env_reward_and_shaping_is_reported():
    plain = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"))
    shaped = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"), progress_shaping=0.1)
    plain.reset(seed=1)
    shaped.reset(seed=1)
    a = np.array([1.0, 0.0], dtype=np.float32)
    d0 = shaped.game.x[0, 0]
    _, r_plain, *_ = plain.step(a)
    _, r_shaped, _, _, info = shaped.step(a)
    assert info["env_reward"] == pytest.approx(r_plain)
    # shaping_gamma = 1: the shaping term is 0.1 * (distance covered towards the goal, which lies ahead in +x)
    assert r_shaped - r_plain == pytest.approx(0.1 * (shaped.game.x[0, 0] - d0), rel=1e-6)


def test_bad_input_is_refused():
    env = SingleAgentEnv("highway", "ambulance", others_from("scripted:lane", "ambulance"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="ambulance.*shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="ambulance.*finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="unknown learner agent 'truck'"):
        SingleAgentEnv("highway", "truck", others_from("scripted:lane", "truck"))
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        SingleAgentEnv("highway", "ambulance", others_from("nope", "ambulance"))
    with pytest.raises(ValueError, match="no policy for other agent"):
        SingleAgentEnv("highway", "ambulance", lambda game: make_scripted(game, ["car_0"], "lane"))


def test_others_from_policies_and_from_a_callable():
    by_name = SingleAgentEnv("highway", "ambulance", others_from("car_0=scripted:yield,car_1=scripted:lane", "ambulance"),
                             perturb=False)  # the exact start (no crash within 20 steps)
    by_callable = SingleAgentEnv("highway", "ambulance",
                                 lambda game: {**make_scripted(game, ["car_0"], "yield"), **make_scripted(game, ["car_1"], "lane")},
                                 perturb=False)
    a = np.array([-0.5, 0.0], dtype=np.float32)  # easing off behind car_0, which pulls over (yields) for it
    for env in (by_name, by_callable):
        env.reset(seed=2)
        for _ in range(20):
            *_, terminated, truncated, _ = env.step(a)
            assert not (terminated or truncated)
    np.testing.assert_allclose(by_name.game.x, by_callable.game.x)
    assert by_name.others["car_0"].behaviour == "yield" and by_name.others["car_0"].yielding_steps > 0


def test_supersuit_shared_vec_env_steps():
    venv = shared_vec_env("highway", n_envs=2)
    obs = venv.reset()
    assert obs.shape == (2 * 3, 18)
    roles = obs[:, 4]  # the ego role flag: one ambulance per copy of the game
    assert roles.sum() == 2
    for _ in range(100):  # past the end of an episode: the vector env resets itself
        obs, rewards, dones, infos = venv.step(np.zeros((venv.num_envs, 2)))
    assert obs.shape == (6, 18) and rewards.shape == (6,) and len(infos) == 6
    venv.close()


@pytest.mark.filterwarnings("ignore:.*has no config")
def test_tiny_ppo_learns_on_the_shared_vec_env_and_drives_any_car(tmp_path):
    from stable_baselines3 import PPO

    from agents.base import make_policies
    from goop_env.env import GoopEnv
    from goop_env.rollout import rollout

    venv = shared_vec_env("overtake", n_envs=1)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=48, n_epochs=1, device="cpu", seed=0)
    model.learn(total_timesteps=96)
    assert model.num_timesteps >= 96
    venv.close()
    model.save(tmp_path / "shared.zip")
    env = GoopEnv("overtake")
    policies = make_policies(env, {"ambulance": "scripted:lane", "car_0": f"sb3:{tmp_path / 'shared.zip'}",
                                   "car_1": f"sb3:{tmp_path / 'shared.zip'}"})
    assert not policies["car_0"].unit_actions  # trained in control units: no rescaling
    assert policies["car_0"].model is policies["car_1"].model  # one shared network
    record = rollout(env, policies, seed=0)
    assert record.steps > 0


def test_shared_vec_env_seeded_reset_replays():
    a, b = shared_vec_env("highway", 2, perturb=True), shared_vec_env("highway", 2, perturb=True)
    a.seed(5)
    b.seed(5)
    np.testing.assert_array_equal(a.reset(), b.reset())


def test_learner_views_perturb_by_default_and_the_game_stays_exact():
    exact = GoopEnv("highway").reset(seed=0)[0]["ambulance"]
    assert not GoopEnv("highway").perturb and not goop_env.parallel_env("highway").perturb
    np.testing.assert_array_equal(GoopEnv("highway").reset(seed=5)[0]["ambulance"], exact)  # seeds do not move it
    others = others_from("scripted:yield", "ambulance")
    single = SingleAgentEnv("highway", "ambulance", others)
    first, second = single.reset(seed=0)[0], single.reset(seed=1)[0]
    assert not np.allclose(first, exact) and not np.allclose(first, second)
    np.testing.assert_array_equal(single.reset(seed=0)[0], first)  # a seeded reset replays
    np.testing.assert_array_equal(single.reset(seed=0, options={"perturb": False})[0], exact)
    np.testing.assert_array_equal(SingleAgentEnv("highway", "ambulance", others, perturb=False).reset(seed=3)[0], exact)
    batched = batched_others_from("scripted:yield", "ambulance")
    vec = GoopLearnerVecEnv("highway", "ambulance", batched, 2)
    obs = vec.reset(seed=0)[0]
    assert not np.allclose(obs[0], exact) and not np.allclose(obs[0], obs[1])
    np.testing.assert_array_equal(GoopLearnerVecEnv("highway", "ambulance", batched, 2, perturb=False).reset(seed=0)[0][1],
                                  exact)
    assert sb3_vec_env("highway", "ambulance", batched, 2).learner.game.perturb
    assert not GoopVectorEnv("highway", 2).perturb
    shared = shared_vec_env("highway", n_envs=1)
    shared.seed(0)
    assert not np.allclose(shared.reset()[0], exact)
    shared.close()


def _near_goal_highway():
    """The highway with the ambulance's goal line 30 m ahead and car_0 out of its way: reachable in 30 steps."""
    from dataclasses import replace

    from goop_env.scenarios import get_scenario

    highway = get_scenario("highway")
    return replace(highway, players=(replace(highway.players[0], goal=(30.0, 0.0)),
                                     replace(highway.players[1], position=(45.0, 0.0)), *highway.players[2:]))


@pytest.mark.parametrize("shaping", [{}, {"progress_shaping": 0.1, "goal_bonus": 1.0}])
def test_single_agent_infos_carry_violations_every_step_and_the_outcome_at_the_end(shaping):
    """Every step's info is the game's own infos entry of the learner (a GoopEnv played in lockstep
    with the same policies): violations each step, outcome "" and is_success False until the last
    step, which has the game's outcome."""
    near = _near_goal_highway()
    for scenario, action, expected in ((near, [0.2, 0.0], "success"), (near, [-1.0, 0.0], "timeout"),
                                       ("highway", [1.0, 0.0], "collision")):
        env = SingleAgentEnv(scenario, "ambulance", others_from("scripted:lane", "ambulance"), perturb=False,
                             max_cycles=30, **shaping)
        game = GoopEnv(scenario, max_cycles=30, action="unit")  # the view's action type
        policies = others_from("scripted:lane", "ambulance")(game)
        _, info = env.reset(seed=0)
        observations, infos = game.reset(seed=0)
        for policy in policies.values():
            policy.reset(0)
        assert info["outcome"] == "" and info["is_success"] is False
        a = np.array(action, dtype=np.float32)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(a)
            observations, _, _, _, infos = game.step({"ambulance": a, **{o: p.act(observations[o])
                                                                           for o, p in policies.items()}})
            done = terminated or truncated
            mine = infos["ambulance"]
            assert set(mine) <= set(info)
            for key, value in mine.items():
                np.testing.assert_array_equal(info[key], value, err_msg=key)
            assert info["violations"].shape == (env.game.scenario.player("ambulance").preference.K,)
            np.testing.assert_array_equal(info["violations"], env.game.last_violations["ambulance"])
            assert 0.0 <= info["progress"] <= 1.0
            if not done:
                assert info["outcome"] == "" and info["is_success"] is False
        assert info["outcome"] == expected and info["is_success"] is (expected == "success")


def test_shared_vec_env_entries_keep_their_last_steps_outcome():
    """SuperSuit's autoreset merges the reset infos into the last step's: the outcome survives it."""
    venv = shared_vec_env("highway", n_envs=2, perturb=False, max_cycles=5)
    game = GoopEnv("highway", max_cycles=5)
    venv.reset()
    game.reset(seed=0)
    zero = np.zeros((venv.num_envs, 2))
    for step in range(5):
        _, _, dones, infos = venv.step(zero)
        _, _, _, _, ref = game.step({a: np.zeros(2) for a in game.possible_agents})
        assert dones.all() == (step == 4)
        for j, info in enumerate(infos):
            want = ref[game.possible_agents[j % 3]]
            np.testing.assert_array_equal(info["violations"], want["violations"])
            assert info["outcome"] == want["outcome"] and info["is_success"] == want["is_success"]
            assert info["progress"] == pytest.approx(want["progress"])
    assert all(info["outcome"] in ("success", "timeout") and "terminal_observation" in info for info in infos)
    assert {info["outcome"] for info in infos} == {want["outcome"] for want in ref.values()}
    _, _, dones, infos = venv.step(zero)  # the next episode's first step
    assert not dones.any() and all(info["outcome"] == "" for info in infos)
    venv.close()
