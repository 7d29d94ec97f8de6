"""The batched env is the same game: B copies of GoopEnv and GoopVectorEnv agree on the same seeds
and actions (observations, rewards, terminations, truncations, infos), under every scenario and
every observation and action type, across autoresets; bad input is refused as in the single env."""

import numpy as np
import pytest

from agents.base import batched_others_from, others_from
from goop_env.env import GoopEnv
from goop_env.scenarios import SCENARIOS
from goop_env.vector import GoopLearnerVecEnv, GoopVectorEnv, OthersBuilder, per_env, sb3_vec_env
from goop_env.wrappers import SingleAgentEnv

TOL = 1e-12  # relative and absolute (a violation of 5e4 m^2 may differ in its last bit)
B = 3


def _actions(rng, env, action, B):
    if action == "discrete":
        return {a: rng.integers(0, 5, B) for a in env.possible_agents}
    scale = 1.0 if action == "unit" else 6.0  # beyond the control box: clipping, crashes
    return {a: rng.uniform(-scale, scale, (B, env.model.control_dim)) for a in env.possible_agents}


def _assert_same(single, batched, g, what):
    assert set(single) <= set(batched), what
    for key, value in single.items():
        if isinstance(value, str):  # the outcome
            assert value == batched[key][g], f"{what}[{key}] of game {g}"
            continue
        np.testing.assert_allclose(np.asarray(value, float), np.asarray(batched[key][g], float), rtol=TOL, atol=TOL,
                                   err_msg=f"{what}[{key}] of game {g}")


def _play(scenario, observation, action, steps, max_cycles, perturb=True, seed=7):
    """B single envs (game g reset with seed + g, restarted by hand on the next step as NEXT_STEP
    does) against the batched env; every output compared."""
    vec = GoopVectorEnv(scenario, B, perturb=perturb, max_cycles=max_cycles, observation=observation, action=action)
    singles = [GoopEnv(scenario, perturb=perturb, max_cycles=max_cycles, observation=observation, action=action)
               for _ in range(B)]
    obs, infos = vec.reset(seed=seed)
    for g, env in enumerate(singles):
        o, i = env.reset(seed=seed + g)
        for a in env.possible_agents:
            np.testing.assert_allclose(o[a], obs[a][g], rtol=0, atol=TOL)
            _assert_same(i[a], infos[a], g, f"reset info {a}")
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(steps):
        actions = _actions(rng, vec, action, B)
        obs, rewards, terms, truncs, infos = vec.step(actions)
        for g, env in enumerate(singles):
            if not env.agents:  # the batched env restarts it in this step
                o, i = env.reset()
                r = {a: 0.0 for a in env.possible_agents}
                te = tr = {a: False for a in env.possible_agents}
            else:
                o, r, te, tr, i = env.step({a: actions[a][g] for a in env.possible_agents})
                ends += bool(not env.agents)
            for a in env.possible_agents:
                np.testing.assert_allclose(o[a], obs[a][g], rtol=0, atol=TOL, err_msg=f"observation {a} game {g}")
                assert abs(r[a] - rewards[a][g]) <= TOL * max(1.0, abs(r[a]))
                assert te[a] == terms[a][g] and tr[a] == truncs[a][g]
                _assert_same(i[a], infos[a], g, f"info {a}")
    return ends


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_scenario_equals_b_single_envs(scenario):
    assert _play(scenario, "full", "continuous", steps=45, max_cycles=20) >= B  # episodes end and restart


@pytest.mark.parametrize("observation", ["full", "kinematics", "occupancy"])
@pytest.mark.parametrize("action", ["continuous", "unit", "discrete"])
def test_every_type_equals_b_single_envs(observation, action):
    _play("overtake", observation, action, steps=25, max_cycles=10)


@pytest.mark.parametrize("observation", ["kinematics", "occupancy"])
def test_traffic_equals_b_single_envs_under_ego_relative_types(observation):
    _play("highway-traffic", observation, "discrete", steps=25, max_cycles=10)  # 6 others, 5 kinematics slots


def test_same_step_autoreset_reports_the_final_step():
    vec = GoopVectorEnv("highway", 2, max_cycles=3, autoreset_mode="same_step")
    single = GoopEnv("highway", max_cycles=3)
    vec.reset(seed=0)
    single.reset(seed=0)
    zero = {a: np.zeros((2, 2)) for a in vec.possible_agents}
    for step in range(3):
        obs, _, _, truncs, infos = vec.step(zero)
        o, _, _, tr, i = single.step({a: np.zeros(2) for a in single.possible_agents})
    assert truncs["ambulance"].all() and tr["ambulance"]
    info = infos["ambulance"]
    assert info["_final_obs"].all()
    np.testing.assert_allclose(info["final_obs"][0], o["ambulance"], atol=TOL)
    assert info["final_info"]["goal_distance"][0] == pytest.approx(i["ambulance"]["goal_distance"], abs=TOL)
    reset_obs, _ = single.reset()
    np.testing.assert_allclose(obs["ambulance"][1], reset_obs["ambulance"], atol=TOL)  # already restarted
    assert vec.metadata["autoreset_mode"].name == "SAME_STEP"


def test_seeding_is_per_game_and_reproducible():
    vec = GoopVectorEnv("highway", 4, perturb=True)
    a, _ = vec.reset(seed=11)
    b, _ = vec.reset(seed=11)
    np.testing.assert_array_equal(a["car_0"], b["car_0"])
    assert not np.allclose(a["car_0"][0], a["car_0"][1])  # each game its own variation
    single = GoopEnv("highway", perturb=True)
    np.testing.assert_array_equal(single.reset(seed=13)[0]["car_0"], a["car_0"][2])  # game 2: seed 11 + 2


@pytest.mark.parametrize("bad, match", [
    (lambda acts: acts["car_0"].__setitem__((2, 1), np.nan), r"'car_0' in env 2 must be finite"),
    (lambda acts: acts["ambulance"].__setitem__((1, 0), np.inf), r"'ambulance' in env 1 must be finite"),
    (lambda acts: acts.__setitem__("car_1", np.zeros((3, 3))), r"'car_1' must have shape \(4, 2\)"),
    (lambda acts: acts.pop("car_1"), r"missing action\(s\) for agent\(s\) \['car_1'\]"),
    (lambda acts: acts.__setitem__("nobody", np.zeros((4, 2))), r"unknown agent 'nobody'"),
])
def test_bad_input_names_env_and_agent_and_changes_nothing(bad, match):
    vec = GoopVectorEnv("highway", 4)
    vec.reset(seed=0)
    actions = {a: np.zeros((4, 2)) for a in vec.possible_agents}
    vec.step(actions)
    X, t = vec.X.copy(), vec.t.copy()
    bad(actions)
    with pytest.raises(ValueError, match=match):
        vec.step(actions)
    np.testing.assert_array_equal(vec.X, X)
    np.testing.assert_array_equal(vec.t, t)


def test_bad_discrete_row_names_env_and_agent():
    vec = GoopVectorEnv("highway", 3, action="discrete")
    vec.reset(seed=0)
    targets = vec.action_type._lane.copy(), vec.action_type._speed.copy()
    actions = {a: np.ones(3, dtype=int) for a in vec.possible_agents}
    actions["car_1"][1] = 7
    with pytest.raises(ValueError, match=r"'car_1' in env 1 must be an integer in 0..4"):
        vec.step(actions)
    np.testing.assert_array_equal(vec.action_type._lane, targets[0])
    np.testing.assert_array_equal(vec.action_type._speed, targets[1])


@pytest.mark.parametrize("scenario, behaviour, action", [("highway", "yield", "unit"), ("highway", "lane", "continuous"),
                                                       ("highway", "yield", "discrete"),
                                                       ("highway-traffic", "yield", "unit")])
def test_learner_view_with_batched_drivers_equals_single_agent_envs(scenario, behaviour, action):
    spec = f"scripted:{behaviour}"
    vec = GoopLearnerVecEnv(scenario, "ambulance", batched_others_from(spec, "ambulance"), B, perturb=True,
                            max_cycles=30, action=action, progress_shaping=0.1)
    singles = [SingleAgentEnv(scenario, "ambulance", others_from(spec, "ambulance"), perturb=True, max_cycles=30,
                              action=action, progress_shaping=0.1) for _ in range(B)]
    obs, _ = vec.reset(seed=3)
    for g, env in enumerate(singles):
        np.testing.assert_allclose(env.reset(seed=3 + g)[0], obs[g], atol=TOL)
    rng = np.random.default_rng(1)
    for _ in range(40):
        act = rng.integers(0, 5, B) if action == "discrete" else rng.uniform(-1, 1, (B, 2)) * (
            1.0 if action == "unit" else 4.0)
        obs, rewards, terms, truncs, _ = vec.step(act)
        for g, env in enumerate(singles):
            if not env.game.agents:
                o, r = env.reset()[0], 0.0
            else:
                o, r, te, tr, _ = env.step(act[g])
                assert (te, tr) == (terms[g], truncs[g])
            np.testing.assert_allclose(o, obs[g], atol=TOL)
            assert r == pytest.approx(rewards[g], abs=1e-9)
    assert isinstance(vec.action_space.sample(), np.ndarray)


def test_per_env_slow_path_equals_the_batched_drivers():
    fast = GoopLearnerVecEnv("highway", "ambulance", batched_others_from("scripted:yield", "ambulance"), 2)
    slow = GoopLearnerVecEnv("highway", "ambulance", per_env(others_from("scripted:yield", "ambulance")), 2)
    a, b = fast.reset(seed=0)[0], slow.reset(seed=0)[0]
    for _ in range(20):
        act = np.full((2, 2), 0.3)
        a, b = fast.step(act)[0], slow.step(act)[0]
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_ppo_trains_on_the_sb3_vec_env():
    from stable_baselines3 import PPO

    venv = sb3_vec_env("highway", "ambulance", batched_others_from("scripted:yield", "ambulance"), 8, max_cycles=20)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    venv.seed(0)
    obs = venv.reset()
    venv.step_async(np.zeros((8, 2)))
    obs, rewards, dones, infos = venv.step_wait()
    assert obs.shape == (8, 18) and rewards.dtype == np.float32 and len(infos) == 8


def test_learner_on_own_meta_actions_in_a_unit_game_equals_single_agent_envs():
    """learner_action="discrete": the learner's meta-actions through its own controller, the
    scripted cars in the game's unit actions (they drive as in any game), batched = single."""
    spec = "car_0=scripted:yield,car_1=scripted:lane"
    vec = GoopLearnerVecEnv("highway", "ambulance", batched_others_from(spec, "ambulance"), B, perturb=True,
                            max_cycles=30, learner_action="discrete")
    singles = [SingleAgentEnv("highway", "ambulance", others_from(spec, "ambulance"), perturb=True, max_cycles=30,
                              learner_action="discrete") for _ in range(B)]
    assert vec.single_action_space.n == singles[0].action_space.n == 5
    assert vec.game.action_type.name == "unit"
    obs, _ = vec.reset(seed=3)
    for g, env in enumerate(singles):
        np.testing.assert_allclose(env.reset(seed=3 + g)[0], obs[g], atol=TOL)
    rng = np.random.default_rng(0)
    for _ in range(70):  # past the first game end: the targets reset with the games
        act = rng.integers(0, 5, B)
        obs, rewards, _, _, _ = vec.step(act)
        for g, env in enumerate(singles):
            o, r = (env.reset()[0], 0.0) if not env.game.agents else env.step(act[g])[:2]
            np.testing.assert_allclose(o, obs[g], atol=TOL)
            assert r == pytest.approx(rewards[g], abs=1e-9)
    with pytest.raises(ValueError, match="'ambulance'"):
        vec.step(np.full(B, 9))


def test_goal_bonus_is_paid_once_per_episode_batched_as_single():
    from dataclasses import replace

    from goop_env.scenarios import get_scenario

    highway = get_scenario("highway")
    near = replace(highway, players=(replace(highway.players[0], goal=(30.0, 0.0)),  # car_0 out of the way
                                     replace(highway.players[1], position=(45.0, 0.0)), *highway.players[2:]))
    vec = GoopLearnerVecEnv(near, "ambulance", batched_others_from("scripted:lane", "ambulance"), B, max_cycles=30,
                            goal_bonus=5.0)
    singles = [SingleAgentEnv(near, "ambulance", others_from("scripted:lane", "ambulance"), max_cycles=30,
                              goal_bonus=5.0) for _ in range(B)]
    vec.reset(seed=0)
    for g, env in enumerate(singles):
        env.reset(seed=g)
    action = np.tile([0.2, 0.0], (B, 1))
    bonus = np.zeros(B)
    for _ in range(61):  # two episodes and a reset
        _, rewards, _, _, info = vec.step(action)
        bonus += rewards - info["env_reward"]
        for g, env in enumerate(singles):
            if env.game.agents:
                r = env.step(action[g])[1]
            else:  # (the batched game restarts at this step: reward 0)
                env.reset()
                r = 0.0
            assert r == pytest.approx(rewards[g], abs=1e-9)
    np.testing.assert_allclose(bonus, 10.0)  # reached in both episodes, paid once in each
    with pytest.raises(ValueError, match="goal_bonus"):
        SingleAgentEnv(near, "ambulance", others_from("scripted:lane", "ambulance"), goal_bonus=-1.0)


@pytest.mark.parametrize("mode", ["next_step", "same_step", "disabled"])
def test_every_autoreset_mode_is_gymnasiums_sync_vector_env_of_single_agent_envs(mode):
    """Gymnasium's own SyncVectorEnv of SingleAgentEnv copies, in the same autoreset mode, is the
    reference: observations, rewards, terminations, truncations (and SAME_STEP's final_obs) agree;
    under DISABLED both are reset with reset_mask by the caller."""
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    spec = "car_0=scripted:yield,car_1=scripted:lane"
    vec = GoopLearnerVecEnv("highway", "ambulance", batched_others_from(spec, "ambulance"), B, perturb=True,
                            max_cycles=7, autoreset_mode=mode)
    ref = SyncVectorEnv([lambda: SingleAgentEnv("highway", "ambulance", others_from(spec, "ambulance"), perturb=True,
                                                max_cycles=7) for _ in range(B)], autoreset_mode=AutoresetMode(
                                                    vec.metadata["autoreset_mode"]))
    assert vec.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"]
    np.testing.assert_allclose(vec.reset(seed=4)[0], ref.reset(seed=4)[0], atol=1e-6)
    rng, ended = np.random.default_rng(0), 0
    for _ in range(30):
        action = rng.uniform(-1, 1, (B, 2)).astype(np.float32)
        mine, theirs = vec.step(action), ref.step(action)
        for x, y in zip(mine[:4], theirs[:4]):
            np.testing.assert_allclose(x, y, atol=1e-5)
        done = mine[2] | mine[3]
        ended += done.sum()
        if mode == "same_step" and done.any():
            np.testing.assert_allclose(mine[4]["final_obs"][done], np.stack(theirs[4]["final_obs"][done]), atol=1e-6)
        if mode == "disabled" and done.any():
            with pytest.raises(ValueError, match=r"ended \(autoreset_mode disabled\); reset them"):
                vec.step(action)
            np.testing.assert_allclose(vec.reset(options={"reset_mask": done})[0],
                                       ref.reset(options={"reset_mask": done})[0], atol=1e-6)
    assert ended >= 2 * B


def test_reset_mask_restarts_only_those_games_and_keeps_the_others():
    vec = GoopVectorEnv("highway", 3, perturb=True, autoreset_mode="disabled")
    vec.reset(seed=0)
    zero = {a: np.zeros((3, 2)) for a in vec.possible_agents}
    obs, _, _, _, infos = vec.step(zero)
    mask = np.array([False, True, False])
    again, reset_infos = vec.reset(seed=20, options={"reset_mask": mask})
    np.testing.assert_array_equal(vec.t, [1, 0, 1])
    np.testing.assert_array_equal(again["ambulance"][[0, 2]], obs["ambulance"][[0, 2]])
    np.testing.assert_array_equal(reset_infos["car_0"]["violations"][0], infos["car_0"]["violations"][0])
    single = GoopEnv("highway", perturb=True)
    np.testing.assert_allclose(single.reset(seed=21)[0]["ambulance"], again["ambulance"][1], atol=TOL)  # seed + 1
    for bad in (np.array([1, 0, 0]), np.zeros(3, dtype=bool), np.ones(2, dtype=bool)):
        with pytest.raises(ValueError, match=r"reset_mask"):
            vec.reset(options={"reset_mask": bad})
    with pytest.raises(ValueError, match=r"autoreset_mode must be one of \['disabled', 'next_step', 'same_step'\]"):
        GoopVectorEnv("highway", 2, autoreset_mode="sometimes")


def test_batched_scripted_drivers_take_one_behaviour_per_agent():
    spec = "car_0=scripted:yield,car_1=scripted:constant"
    fast = GoopLearnerVecEnv("highway", "ambulance", batched_others_from(spec, "ambulance"), 2, perturb=True)
    slow = GoopLearnerVecEnv("highway", "ambulance", per_env(others_from(spec, "ambulance")), 2, perturb=True)
    assert fast.others.behaviours == ["yield", "constant"]
    a, b = fast.reset(seed=0)[0], slow.reset(seed=0)[0]
    for _ in range(30):
        act = np.full((2, 2), 0.4)
        a, b = fast.step(act)[0], slow.step(act)[0]
    np.testing.assert_allclose(a, b, atol=1e-9)


@pytest.mark.parametrize("scenario, ambulance", [("highway-traffic", "lane"), ("overtake", "lane"), ("city", "lane"),
                                                 ("highway", "overtake"), ("highway-traffic", "overtake")])
def test_a_scripted_driver_is_one_row_of_the_batched_drivers(scenario, ambulance, rng):
    """One control law: on random joint states of B games (vehicles meeting, following, the
    ambulance close), each game's ScriptedDriver gives the controls of its row of
    BatchedScriptedDrivers to the last bit, step after step (the target speeds carry over)."""
    from agents.scripted import BatchedScriptedDrivers, ScriptedDriver

    game = GoopVectorEnv(scenario, B, perturb=True, action="continuous")
    game.reset(seed=0)
    single = GoopEnv(scenario, action="continuous")
    single.reset(seed=0)
    agents = list(game.possible_agents)
    behaviours = [ambulance] + [("yield", "lane", "constant")[k % 3] for k in range(len(agents) - 1)]
    batched = BatchedScriptedDrivers(game, agents, behaviours)
    drivers = [[ScriptedDriver(single, a, b) for a, b in zip(agents, behaviours)] for _ in range(B)]
    start, scale = game.X.copy(), np.array([30.0, 1.5, 0.2, 1.0])[:, None, None]  # [m, m, rad or m/s, m/s]
    for _ in range(10):
        game.X = start + scale * rng.uniform(-1, 1, start.shape)
        actions = batched(game)
        for g in range(B):
            single.x = game.X[:, :, g].T.copy()
            for k, driver in enumerate(drivers[g]):
                np.testing.assert_array_equal(driver.act(None), actions[agents[k]][g])
                assert driver.stats()["yielding_steps"] == batched.yielding_steps[k, g]
    assert batched.yielding_steps.sum() > 0


def test_batched_others_come_from_the_registered_kinds_batched_builder(monkeypatch):
    """batched_others_from asks the registry: a kind with a batched builder drives every other
    agent of a batched view with it (given its own options only); a kind without one, per game."""
    from agents import base
    from agents.scripted import make_scripted

    calls = []

    def batched(learner, assignments, **options):
        calls.append((learner, assignments, options))
        return "built"

    monkeypatch.setitem(base.POLICY_KINDS, "still", base.PolicyKind(make_scripted, batched=batched))
    assert batched_others_from("still:constant", "ambulance", target_speed=3.0, L=2) == "built"
    assert calls == [("ambulance", "all=still:constant", {"target_speed": 3.0})]
    monkeypatch.setitem(base.POLICY_KINDS, "still", base.PolicyKind(make_scripted))
    assert isinstance(batched_others_from("still:constant", "ambulance"), per_env)
    assert isinstance(batched_others_from("scripted:yield", "ambulance"), OthersBuilder)
    assert isinstance(batched_others_from("car_0=scripted:yield,car_1=still", "ambulance"), per_env)


def _near_goal_highway():
    """The highway with the ambulance's goal line 30 m ahead and car_0 out of its way: reachable in 30 steps."""
    from dataclasses import replace

    from goop_env.scenarios import get_scenario

    highway = get_scenario("highway")
    return replace(highway, players=(replace(highway.players[0], goal=(30.0, 0.0)),
                                     replace(highway.players[1], position=(45.0, 0.0)), *highway.players[2:]))


def _assert_sb3_infos(infos, dones, info, entries):
    """SB3's per-env infos carry the view's step keys: the final infos' for the entries that ended."""
    from goop_env.outcomes import OUTCOMES

    assert len(infos) == entries
    for g, mine in enumerate(infos):
        want = info["final_info"] if dones[g] else info
        assert isinstance(mine["violations"], np.ndarray) and mine["violations"].shape == want["violations"][g].shape
        np.testing.assert_array_equal(mine["violations"], want["violations"][g])
        assert type(mine["progress"]) is float and mine["progress"] == want["progress"][g]
        assert type(mine["outcome"]) is str and mine["outcome"] == want["outcome"][g]
        assert type(mine["is_success"]) is bool and mine["is_success"] == (mine["outcome"] == "success")
        assert (mine["outcome"] in OUTCOMES) if dones[g] else (mine["outcome"] == "" and "episode" not in mine)


def test_sb3_infos_carry_violations_every_step_and_the_outcome_at_the_end():
    """sb3_vec_env and sb3_shared_vec_env against their learner views in same-step autoreset (same
    seeds, actions and drivers): per env the learner's violations, progress, outcome and is_success,
    at a game's last step those of that step."""
    from goop_env.vector import GoopSharedVecEnv, sb3_shared_vec_env

    spec = "car_0=scripted:yield,car_1=scripted:lane"
    near = _near_goal_highway()
    sb3 = sb3_vec_env(near, "ambulance", batched_others_from(spec, "ambulance"), B, max_cycles=12)
    ref = GoopLearnerVecEnv(near, "ambulance", batched_others_from(spec, "ambulance"), B, max_cycles=12,
                            autoreset_mode="same_step")

    def lane_ambulance(game):
        return {"ambulance": np.zeros((game.num_envs, 2))}

    shared = sb3_shared_vec_env("highway", ["car_0", "car_1"], lane_ambulance, B, max_cycles=5)
    shared_ref = GoopSharedVecEnv("highway", ["car_0", "car_1"], lane_ambulance, B, max_cycles=5,
                                  autoreset_mode="same_step")
    assert type(sb3) is type(shared)  # one class: EvalCallback compares the training and eval env's types
    rng, outcomes = np.random.default_rng(0), []
    for venv, view in ((sb3, ref), (shared, shared_ref)):
        venv.seed(3)
        np.testing.assert_array_equal(venv.reset(), view.reset(seed=3)[0])
        for _ in range(26):
            action = rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32)
            venv.step_async(action)
            _, rewards, dones, infos = venv.step_wait()
            _, want_rewards, terminated, truncated, info = view.step(action)
            np.testing.assert_array_equal(dones, terminated | truncated)
            _assert_sb3_infos(infos, dones, info, venv.num_envs)
            outcomes += [i["outcome"] for i in infos if "episode" in i]
    assert len(outcomes) >= 4 * B and "success" in outcomes and "timeout" in outcomes


@pytest.mark.filterwarnings("ignore:The environment is already wrapped with a `Monitor`")
def test_ppo_eval_callback_records_success_and_vec_monitor_the_outcomes(tmp_path):
    """SB3 reads the outcome: EvalCallback's success rate (info["is_success"] when done) and
    VecMonitor's info_keywords in its episode records, in training and evaluation."""
    import warnings

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor

    from goop_env.outcomes import OUTCOMES

    others = "car_0=scripted:yield,car_1=scripted:lane"
    near = _near_goal_highway()
    keys = ("is_success", "outcome", "progress")
    train = VecMonitor(sb3_vec_env(near, "ambulance", batched_others_from(others, "ambulance"), 4, max_cycles=30),
                       info_keywords=keys)
    evaluation = VecMonitor(sb3_vec_env(near, "ambulance", batched_others_from(others, "ambulance"), 4,
                                        max_cycles=30), info_keywords=keys)
    callback = EvalCallback(evaluation, n_eval_episodes=4, eval_freq=128, log_path=str(tmp_path), verbose=0)
    model = PPO("MlpPolicy", train, n_steps=64, batch_size=128, n_epochs=1, seed=0, device="cpu")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny network: threads only contend (the machine may be busy)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)  # e.g. "Training and eval env are not of the same type"
            warnings.filterwarnings("ignore", message="The environment is already wrapped with a `Monitor`")
            model.learn(total_timesteps=2048, callback=callback)
    finally:
        torch.set_num_threads(threads)
    assert len(callback.evaluations_successes) == 4  # an evaluation every 128 * 4 steps
    rates = [float(np.mean(s)) for s in callback.evaluations_successes]
    assert all(len(s) >= 4 for s in callback.evaluations_successes) and all(0.0 <= r <= 1.0 for r in rates)
    episodes = list(model.ep_info_buffer)  # VecMonitor's records of the training episodes
    assert len(episodes) >= 2048 // 30 - 4 and len(model.ep_success_buffer) == len(episodes)
    assert np.load(tmp_path / "evaluations.npz")["successes"].shape == (4, 4)  # what EvalCallback writes
    for episode in episodes:
        assert episode["outcome"] in OUTCOMES and episode["is_success"] == (episode["outcome"] == "success")
        assert 0.0 <= episode["progress"] <= 1.0 and episode["l"] <= 30


def test_the_vector_names_import_and_stable_baselines3_loads_on_first_use():
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = ("import sys, goop_env.vector as v\n"
            "light = 'stable_baselines3' not in sys.modules\n"
            "names = [getattr(v, name) for name in v.__all__]\n"
            "print(light, 'stable_baselines3' in sys.modules, v.SB3_INFO_KEYS)")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(root)})
    assert out.stdout.split() == ["True", "True", "('violations',", "'progress',", "'outcome',", "'is_success')"]
