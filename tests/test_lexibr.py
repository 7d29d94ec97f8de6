"""Tests of the lexicographic IBR-over-time planner (agents.lexibr)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from goop_env.dynamics import DoubleIntegrator
from goop_env.env import GoopEnv
from goop_env.preferences import Context, Preference, trajectory_violation
from goop_env.road import Road, RoadSpec
from goop_env.rollout import rollout
from goop_env.scenarios import get_scenario, scenario_from_dict

from agents.base import make_policies
from agents.lexibr import (LexIBR, LexIBRPlanner, LexicographicBestResponse, PlannerConfig, make_lexibr,
                           shift_and_pad)
from agents.lexibr.problem import LevelProblem
from agents.pieces import player_pieces

MODEL = DoubleIntegrator(dt=0.1, accel_max=4.0)
ROAD = Road(RoadSpec(layout="two_way", length=250.0, lane_width=4.0))


def _single_player(preference: Preference, T: int = 10, goal=(100.0, 0.0)) -> LexicographicBestResponse:
    ctx = Context(MODEL, ROAD, 0, goal)
    return LexicographicBestResponse(MODEL, ctx, preference, T, 0, 2.5, solver="ipopt")


# -- problem -----------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_level_value_equals_env_violation(solver):
    """The level value at the solution is the environment's trajectory violation of that level."""
    sc = get_scenario("highway")
    ctx = sc.contexts(MODEL)["car_0"]
    pref = sc.player("car_0").preference
    T = 8
    pieces = player_pieces(MODEL, ctx, pref, T, 2, 2.7)
    x0 = sc.initial_states(MODEL)[1]
    others = np.stack([np.array([[0.0 + 12.0 * 0.1 * (t + 1), 0.0] for t in range(T)]),
                       np.array([[90.0 - 8.0 * 0.1 * (t + 1), 4.0] for t in range(T)])])
    X, U = MODEL.roll_out(x0, np.zeros((T, 2)))
    for k in range(pref.K):
        problem = LevelProblem(pieces, k, solver)
        scale = 1e-4 if pref.objectives[k].name == "reach_goal" else 1.0  # O(1) scaled objective
        result = problem.solve(x0, others, [1.0] * k, X, U, [1.0] * k + [scale])
        assert result.success, result.status
        Xr, Ur = MODEL.roll_out(x0, result.U)
        env_value = trajectory_violation(pref.objectives[k], ctx, Xr[1:].T, Ur.T)
        assert result.value == pytest.approx(env_value, rel=1e-6, abs=1e-8)
        # within the solver tolerance: a slack per residual, so a level of many residuals (comfort:
        # both controls, both signs, every stage) sums more of it
        n_residuals = len(pref.objectives[k].residuals(ctx, X[1:].T, U.T)) * T
        assert result.objective == pytest.approx(env_value, rel=1e-4, abs=1e-4 * max(1, n_residuals / 8))


# -- lexicographic best response ---------------------------------------------------------------


def test_level_one_optimum_kept_with_known_answer():
    """Start at 8 m/s with a 5 m/s limit: level 1's optimum is braking as hard as allowed (known
    in closed form); level 2 (reach a goal ahead) must not give it up beyond the tolerance."""
    T = 10
    br = _single_player(Preference.of({"name": "speed_limit", "v_max": 5.0}, "reach_goal"), T)
    x0 = np.array([0.0, 0.0, 8.0, 0.0])
    X_brake, _ = MODEL.roll_out(x0, np.tile([-4.0, 0.0], (T, 1)))
    speeds = np.hypot(X_brake[1:, 2], X_brake[1:, 3])
    expected = float(np.sum(np.maximum(np.sqrt(speeds**2 + 1e-6) - 5.0, 0.0) ** 2))
    result = br.respond(x0, np.zeros((0, T, 2)), np.zeros((T, 2)))
    assert result.feasible
    assert result.status[0] != "skipped" and result.status[1] != "skipped"
    y1 = result.optima[0]
    assert y1 == pytest.approx(expected, rel=1e-4)
    assert result.values[0] <= y1 * (1 + br.rtol) + br.atol + 1e-6  # level 2 kept level 1's optimum (within tol)
    assert np.allclose(result.U[:7, 0], -4.0, atol=1e-2)  # full braking while above the limit
    assert result.U[7:, 0].max() > -3.9  # then free: level 2 brakes less (towards the goal)
    slack = np.sqrt(br.atol + br.rtol * y1)  # the most level 2 may exceed the limit by in one step
    assert np.hypot(result.X[8:, 2], result.X[8:, 3]).max() < 5.0 + slack + 1e-3


def test_level_two_improves_on_level_one_alone():
    """At 4 m/s under a 5 m/s limit, level 1 alone is satisfied by coasting; level 2 (reach a goal
    ahead) then speeds up, but only to the limit (reach_goal alone would accelerate to 8 m/s)."""
    T = 10
    pref = Preference.of({"name": "speed_limit", "v_max": 5.0}, "reach_goal")
    br = _single_player(pref, T)
    x0 = np.array([0.0, 0.0, 4.0, 0.0])
    level1_alone = _single_player(Preference.of({"name": "speed_limit", "v_max": 5.0}), T)
    alone = level1_alone.respond(x0, np.zeros((0, T, 2)), np.zeros((T, 2)))
    result = br.respond(x0, np.zeros((0, T, 2)), np.zeros((T, 2)))
    ctx = Context(MODEL, ROAD, 0, (100.0, 0.0))
    goal_alone = trajectory_violation(pref.objectives[1], ctx, alone.X[1:].T, alone.U.T)
    assert result.optima[0] == 0.0 and result.values[0] <= br.atol + 1e-6  # within the tolerance of y1* = 0
    assert result.values[1] < goal_alone - 1.0  # a real improvement of level 2
    speeds = np.hypot(result.X[:, 2], result.X[:, 3])
    assert speeds.max() > 4.5 and speeds.max() < 5.0 + 0.05


def test_satisfied_level_is_skipped_and_failure_never_raises():
    T = 6
    br = _single_player(Preference.of({"name": "speed_limit", "v_max": 5.0}, "reach_goal"), T)
    x0 = np.array([0.0, 0.0, 4.0, 0.0])
    result = br.respond(x0, np.zeros((0, T, 2)), np.zeros((T, 2)))
    assert result.skipped[0] and result.status[0] == "skipped" and result.times[0] == 0.0
    # an obstacle sitting on the player at every step: no feasible trajectory exists
    blocked = LexicographicBestResponse(MODEL, Context(MODEL, ROAD, 0, (100.0, 0.0)),
                                        Preference.of("reach_goal"), T, 1, 2.5, solver="ipopt")
    X_guess, _ = MODEL.roll_out(x0, np.zeros((T, 2)))
    result = blocked.respond(x0, X_guess[None, 1:, :2], np.zeros((T, 2)))
    assert not result.feasible
    assert result.status[0].startswith("failed")
    assert np.all(np.isfinite(result.U))


def test_rolled_plan_is_the_models_roll_out_bit_for_bit():
    """The double integrator's roll-out and residuals in one CasADi call (the re-roll of every
    response) give exactly the floats of ``model.roll_out`` and ``evaluate``: controls beyond their
    bounds, states clipped to the player's bounds (no reversing: vx >= 0 for a car)."""
    sc = get_scenario("overtake")
    contexts = sc.contexts(MODEL)
    rng = np.random.default_rng(0)
    for agent in ("ambulance", "car_0"):
        T, ctx = 12, contexts[agent]
        br = LexicographicBestResponse(MODEL, ctx, sc.player(agent).preference, T, 2, 2.5, solver="fatrop")
        assert br._rolled is not None
        others = rng.uniform(0.0, 60.0, (2, T, 2))
        for _ in range(200):
            x0 = np.array([rng.uniform(0, 60), rng.uniform(-3, 7), rng.uniform(-4, 15), rng.uniform(-3, 3)])
            U = rng.normal(0.0, 5.0, (T, 2))
            X, Uc = MODEL.roll_out(x0, U, ctx.clip_bounds())
            plan = br._plan(x0, U, others)
            values, collision, R = br.evaluate(X, Uc, others)
            assert np.array_equal(plan.X, X) and np.array_equal(plan.U, Uc)
            assert np.array_equal(plan.residuals, R) and np.array_equal(plan.values, values)
            assert plan.collision == collision


# -- IBR over time -----------------------------------------------------------------------------


def test_shift_and_pad_both_modes():
    U = np.arange(10.0).reshape(5, 2)  # rows (0,1), (2,3), ..., (8,9)
    null = shift_and_pad(U, 2, "null")
    assert np.array_equal(null, [[4, 5], [6, 7], [8, 9], [0, 0], [0, 0]])
    repeat = shift_and_pad(U, 2, "repeat")
    assert np.array_equal(repeat, [[4, 5], [6, 7], [8, 9], [8, 9], [8, 9]])
    assert np.array_equal(shift_and_pad(U, 7, "repeat"), np.tile([8, 9], (5, 1)))
    assert np.array_equal(shift_and_pad(U, 0, "null"), U)
    with pytest.raises(ValueError, match="padding"):
        shift_and_pad(U, 1, "zero")


def test_planner_predictions_are_shifted_plans():
    """At the second stage the first IBR iterate is the first stage's plan shifted by T_l and
    padded (for a controlled agent) and the observed last action padded (for another agent)."""
    sc = get_scenario("overtake-k2")
    for padding in ("null", "repeat"):
        planner = LexIBRPlanner(sc, ["ambulance", "car_0"], PlannerConfig(T=8, T_l=3, padding=padding, L=1))
        x0 = sc.initial_states()
        planner.plan(x0, 0)
        U_first = planner._plan_U["ambulance"].copy()
        observed = np.array([[0.0, 0.0], [0.0, 0.0], [0.5, -0.25]])
        pred = planner._predictions(3, observed, x0)
        assert np.array_equal(pred["ambulance"], shift_and_pad(U_first, 3, padding))
        assert np.array_equal(pred["ambulance"][:5], U_first[3:])
        expected_other = np.tile([0.5, -0.25] if padding == "repeat" else [0.0, 0.0], (8, 1))
        assert np.array_equal(pred["car_1"], expected_other)


def test_first_prediction_solo_is_the_best_response_on_an_empty_road():
    """With ``first_prediction="solo"`` a controlled player's first-stage prediction is its
    lexicographic best response without the others (the ambulance speeds up towards its goal);
    the default predicts the null action (constant velocity)."""
    sc = get_scenario("highway")
    x0 = sc.initial_states()
    observed = np.zeros((3, 2))
    solo = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=10, first_prediction="solo"))
    pred = solo._predictions(0, observed, x0)
    assert np.array_equal(pred["ambulance"], solo.ibr.solo("ambulance", x0[0], np.zeros((10, 2))))
    assert pred["ambulance"][:, 0].mean() > 1.0  # full throttle towards the goal
    null = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=10, first_prediction="null"))
    assert np.array_equal(null._predictions(0, observed, x0)["ambulance"], np.zeros((10, 2)))
    with pytest.raises(ValueError, match="first_prediction"):
        PlannerConfig(first_prediction="siren")


def test_first_prediction_comes_from_the_scenario_unless_the_config_sets_it():
    """A scenario file's ``planner.first_prediction`` is the planner's default; the planner
    option overrides it; a value outside FIRST_PREDICTIONS is a ValueError naming the field."""
    base = get_scenario("highway").to_dict()
    assert base["planner"]["first_prediction"] == "solo"  # the built-in two-way road's (the cars hear the siren)
    del base["planner"]["first_prediction"]
    assert scenario_from_dict(base).planner.first_prediction == "null"  # the default, not written
    assert "first_prediction" not in scenario_from_dict(base).to_dict()["planner"]
    base["planner"]["first_prediction"] = "solo"
    sc = scenario_from_dict(base)
    assert scenario_from_dict(sc.to_dict()).planner.first_prediction == "solo"
    x0, observed = sc.initial_states(), np.zeros((3, 2))
    from_file = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=10))
    assert from_file.stats()["first_prediction"] == "solo"
    assert np.array_equal(from_file._predictions(0, observed, x0)["ambulance"],
                          from_file.ibr.solo("ambulance", x0[0], np.zeros((10, 2))))
    overridden = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=10, first_prediction="null"))
    assert np.array_equal(overridden._predictions(0, observed, x0)["ambulance"], np.zeros((10, 2)))
    base["planner"]["first_prediction"] = "siren"
    with pytest.raises(ValueError, match=r"planner\.first_prediction.*'siren'"):
        scenario_from_dict(base)


def _two_player_scenario():
    sc = get_scenario("overtake-k2")
    return replace(sc, players=sc.players[:2])


def test_ibr_converges_with_large_L():
    sc = _two_player_scenario()
    ibr = LexIBR(sc, sc.agents, T=10, solver="ipopt")
    x0 = sc.initial_states()
    U0 = {a: np.zeros((10, 2)) for a in sc.agents}
    result = ibr.solve(x0, U0, L=30, epsilon=1e-4, extra_iteration=True)
    assert result.converged and result.change < 1e-4
    assert result.iterations < 30
    assert result.l1_next is not None and result.l1_next < 1e-3
    assert all(result.feasible.values())


def test_parallel_jacobi_runs_and_agrees_at_convergence():
    sc = _two_player_scenario()
    x0 = sc.initial_states()
    U0 = {a: np.zeros((10, 2)) for a in sc.agents}
    seq = LexIBR(sc, sc.agents, T=10, solver="ipopt").solve(x0, U0, L=30, epsilon=1e-5)
    par_ibr = LexIBR(sc, sc.agents, T=10, solver="ipopt", parallel=True)
    par = par_ibr.solve(x0, U0, L=30, epsilon=1e-5)
    par_ibr.close()
    assert par.converged
    for a in sc.agents:
        assert np.abs(par.X[a] - seq.X[a]).max() < 1e-2


# -- the receding-horizon planner ---------------------------------------------------------------


def test_model_agreement_planned_next_state_is_env_next_state():
    env = GoopEnv("highway")
    obs, _ = env.reset(seed=0)
    planner = LexIBRPlanner(env.base_scenario, env.possible_agents, PlannerConfig(T=8, T_l=4), env=env)
    plans = planner.plan(env.joint_state(), 0)
    for k in range(4):
        actions = {a: planner.policies()[a].act(obs[a]) for a in env.agents}
        obs, *_ = env.step(actions)
        for i, a in enumerate(env.possible_agents):
            assert np.allclose(env.joint_state()[i], plans[a][k + 1], atol=1e-10, rtol=0)


def test_policies_share_one_plan_and_stats_contract():
    env = GoopEnv("overtake")
    policies = make_policies(env, {a: "lexibr" for a in env.possible_agents}, T=8, T_l=4, L=2, epsilon=None,
                             padding=None)
    record = rollout(env, policies, seed=1)
    assert record.steps == env.T_g
    stats = record.policy_stats["ambulance"]
    assert stats["config"]["T"] == 8 and stats["config"]["L"] == 2
    assert stats["build_time"] > 0
    stages = stats["stages"]
    assert [s["step"] for s in stages] == list(range(0, env.T_g, 4))
    for s in stages:
        assert {"step", "time", "iterations", "converged", "change", "l1_next", "level_times", "status",
                "fallbacks"} <= set(s)
        assert 1 <= s["iterations"] <= 2
        assert set(s["level_times"]) == set(env.possible_agents)
        assert all(len(v) == 3 for v in s["level_times"].values())
    overlays = policies["car_0"].overlays()
    assert set(overlays["plans"]) == set(env.possible_agents)
    assert len(overlays["plans"]["ambulance"]) == 9
    assert overlays is policies["ambulance"].overlays()  # one shared object, drawn once


def test_planner_plays_traffic_with_every_vehicle():
    env = GoopEnv(get_scenario("highway-traffic").with_traffic(n_cars=4), max_cycles=10)
    policies = make_policies(env, {a: "lexibr" for a in env.possible_agents}, T=8, T_l=5, L=1)
    record = rollout(env, policies, seed=0, perturb=True)
    assert record.steps == 10 and not any(record.collision.values())
    stages = record.policy_stats["ambulance"]["stages"]
    assert len(stages) == 2 and all(set(s["level_times"]) == set(env.possible_agents) for s in stages)
    assert set(policies["car_3"].overlays()["plans"]) == set(env.possible_agents)


def test_mixed_control_planner_ambulance_scripted_cars():
    # city: on highway seed 0 the planner ambulance, squeezed between the yielding car_0 and car_1
    # (scripted, predicted at constant velocity), runs off the road at step 22 (docs/research-history.md, Result 1)
    env = GoopEnv("city")
    policies = make_policies(env, {"ambulance": "lexibr", "car_0": "scripted:yield", "car_1": "scripted:lane"})
    record = rollout(env, policies, seed=0)
    assert record.steps == env.T_g
    assert not any(record.collision.values())
    stats = record.policy_stats["ambulance"]
    assert set(stats["stages"][0]["level_times"]) == {"ambulance"}


def test_infeasible_start_falls_back_and_reports():
    """Two vehicles on top of each other: no feasible response, and no candidate verifies. With
    restoration the planner executes the least-colliding trajectory; without it, it brakes (first
    stage), then executes its shifted previous plan (each the least violating). Reported every
    time, never raised."""
    sc = get_scenario("highway")
    x0 = sc.initial_states()
    x0[0, :2] = x0[1, :2]  # the ambulance on car_0
    for restore, expected in ((True, [["ambulance: least-colliding trajectory (not verified)"]] * 2),
                              (False, [["ambulance: braking (not verified)"],
                                       ["ambulance: shifted previous plan (not verified)"]])):
        planner = LexIBRPlanner(sc, ["ambulance"], PlannerConfig(T=6, T_l=3, restore=restore))
        plans = planner.plan(x0, 0)
        assert np.all(np.isfinite(plans["ambulance"]))
        if restore:
            restored = plans["ambulance"]
        planner.plan(x0, 3)
        stages = planner.stats()["stages"]
        assert [s["fallbacks"] for s in stages] == expected
        assert stages[0]["status"]["ambulance"][0].startswith("failed")
    # the least-colliding trajectory separates the two vehicles as fast as the model allows
    car_0_end = x0[1, :2] + 6 * 0.1 * np.array(sc.make_model().velocity(x0[1]))  # predicted at constant velocity
    assert np.linalg.norm(restored[-1, :2] - car_0_end) > np.linalg.norm(plans["ambulance"][-1, :2] - car_0_end)


def test_options_the_solver_does_not_know_are_a_value_error():
    sc = get_scenario("highway")
    with pytest.raises(ValueError, match="fatrop"):
        LexIBRPlanner(sc, sc.agents, PlannerConfig(T=6, T_l=3, solver="fatrop", solver_options={"ipopt.max_iter": 0}))


def test_absurd_solver_options_fall_back_without_raising():
    sc = get_scenario("highway")
    planner = LexIBRPlanner(sc, sc.agents, PlannerConfig(T=6, T_l=3, solver="ipopt", solver_options={"ipopt.max_iter": 0}))
    planner.plan(sc.initial_states(), 0)
    stage = planner.stats()["stages"][0]
    assert any("Maximum_Iterations_Exceeded" in s or s == "skipped" for v in stage["status"].values() for s in v)
    assert all(np.all(np.isfinite(planner._plan_U[a])) for a in sc.agents)


def test_bad_config_raises_value_error():
    with pytest.raises(ValueError, match="padding"):
        PlannerConfig(padding="zeros")
    with pytest.raises(ValueError, match="'L'"):
        PlannerConfig(L=0)
    with pytest.raises(ValueError, match="solver"):
        PlannerConfig(solver="path")
    with pytest.raises(ValueError, match="car_9"):
        LexIBRPlanner(get_scenario("highway"), ["car_9"])
    env = GoopEnv("highway")
    with pytest.raises(ValueError, match="lexibr option"):
        make_lexibr(env, ["ambulance"], "nonsense")


# -- Result 1 of the paper: different preference orders, different behaviour -------------------


def _planned_rollout(name: str):
    env = GoopEnv(name)
    record = rollout(env, make_policies(env, {a: "lexibr" for a in env.possible_agents}), seed=0)
    return record, env


@pytest.fixture(scope="module")
def result1():
    return {name: _planned_rollout(name) for name in ("highway", "city")}


def _y(record, agent):
    return record.states_array[:, record.agents.index(agent), 1]


def _alongside(record, a, b, dx=5.0):
    S = record.states_array
    return np.abs(S[:, record.agents.index(a), 0] - S[:, record.agents.index(b), 0]) < dx


def test_result1_study_reads_scenario_files_and_rejects_a_bad_entry_before_playing(tmp_path):
    from goop.result1 import study

    path = tmp_path / "city.toml"
    path.write_text(get_scenario("city").to_toml())
    out = study([], scenarios=[str(path)], T=8)
    assert set(out) == {str(path)} and "car_1 moves towards the centre" in out[str(path)]["nominal"]
    with pytest.raises(ValueError, match="nowhere"):
        study([0], scenarios=["highway", "nowhere"])


# The seeds of the Monte Carlo check: the first ten of seeds 50-99, which were held out when the
# built-in design was chosen (on seeds 0-49, docs/research-history.md, Result 1, round 6) and fixed before they
# were played.
RESULT1_SEEDS = list(range(50, 60))


def _lane_offset(record, env, agent):
    """|y - lane centre| [m] of ``agent`` at every step."""
    return np.abs(_y(record, agent) - env.road.lane_centre(env.scenario.player(agent).lane))


def test_result1_highway_seed_0_the_cars_make_way(result1):
    """Highway (ambulance: reach_goal > stay_on_road; cars: not_brake > stay_in_lane > reach_goal):
    car_0 veers out of its lane, the oncoming car_1 leaves the road, the ambulance passes car_0;
    no collision, nobody beyond the hard limit (the paper's Result 1, as road geometry)."""
    record, env = result1["highway"]
    road = env.road
    half = road.widths[0] / 2
    assert _lane_offset(record, env, "car_0").max() > half  # car_0's centre beyond its lane's edge
    y1 = _y(record, "car_1")
    assert np.any((y1 < road.y_min) | (y1 > road.y_max))  # car_1's centre off the road
    S = record.states_array
    assert S[-1, 0, 0] > S[-1, 1, 0]  # the ambulance ends ahead of car_0
    assert record.steps == env.T_g and not any(record.collision.values()) and not any(record.off_limits.values())
    for agent in record.agents:
        assert np.all(road.within_limits(_y(record, agent))), agent


from goop.result1 import TOWARDS_CENTRE  # noqa: E402


def test_result1_city_seed_0_nobody_leaves_the_road_and_the_ambulance_overtakes_in_the_opposite_lane(result1):
    """City (ambulance: stay_on_road > reach_goal; cars: stay_in_lane > not_brake > reach_goal):
    nobody's centre leaves the road (pedestrians on the pavements), car_0 stays in its lane and
    moves towards its edge, the ambulance crosses the centre line into the opposite lane and
    passes car_0, car_1 turns towards the road centre; no collision."""
    record, env = result1["city"]
    road = env.road
    for agent in record.agents:
        assert np.all(road.on_road(_y(record, agent))), agent
    offset0, half = _lane_offset(record, env, "car_0"), road.widths[0] / 2
    assert offset0.max() <= half and offset0.max() >= 0.5 * half  # in its lane, at least half-way to the edge
    centre = 0.5 * (road.y_min + road.y_max)
    assert _y(record, "ambulance").max() > centre  # the opposite lane (car_1's) is above the centre line
    towards = np.abs(_y(record, "car_1") - centre)
    assert towards[0] - towards.min() >= TOWARDS_CENTRE  # car_1 towards the centre
    S = record.states_array
    assert S[-1, 0, 0] > S[-1, 1, 0]
    assert record.steps == env.T_g and not any(record.collision.values())


@pytest.mark.slow
def test_result1_holds_on_at_least_8_of_10_variations_in_both_scenarios():
    """Robust, not tuned: every Result 1 criterion of both scenarios (goop.result1.criteria) on
    seed 0 unperturbed and in at least 8 of the 10 Monte Carlo variations of RESULT1_SEEDS."""
    from goop.result1 import study

    for name, result in study(RESULT1_SEEDS).items():
        assert all(result["nominal"].values()), (name, result["nominal"])
        assert min(result["rates"].values()) >= 0.8, (name, result["rates"])


def test_backup_solver_takes_over_when_the_first_fails():
    T = 10
    ctx = Context(MODEL, ROAD, 0, (100.0, 0.0))
    pref = Preference.of({"name": "speed_limit", "v_max": 5.0}, "reach_goal")
    br = LexicographicBestResponse(MODEL, ctx, pref, T, 0, 2.5, solver="fatrop", options={"fatrop": {"max_iter": 1}},
                                   backup_solver="ipopt")
    result = br.respond(np.array([0.0, 0.0, 8.0, 0.0]), np.zeros((0, T, 2)), np.zeros((T, 2)))
    assert result.feasible
    assert "fatrop not converged" in result.status[0] and "; ipopt: Solve_Succeeded" in result.status[0]
    assert result.optima[0] == pytest.approx(18.2, rel=1e-3)  # the known optimum (see above)
