"""The planner's safety among vehicles it does not control (agents.lexibr.ibr): the braking
contingency after the horizon, the hypotheses of the others, responsibility, the verified
fallback and the margins along and across the road."""

from __future__ import annotations

import re

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from goop_env.dynamics import make_model
from goop_env.env import GoopEnv
from goop_env.scenarios import CONTINGENCY, SCENARIOS, get_scenario, scenario_from_dict

from agents.base import make_policies
from agents.lexibr import LexIBR, LexIBRPlanner, PlannerConfig
from agents.receding import braking_controls
from goop.episodes import play

SCRIPTED = {"ambulance": "lexibr", "car_0": "scripted:yield", "car_1": "scripted:lane"}


@pytest.mark.parametrize("name", ["kinematic_bicycle", "double_integrator"])
def test_the_contingency_bounds_the_stepped_braking_from_above_and_holds_the_lane(name):
    """``contingency_position`` (smooth) against braking_controls rolled out by the environment's
    own step: within a dt^2 / 8 of it (the bicycle's never behind it: its Euler step moves at the
    speed of the step's start; the double integrator's last, partial braking step moves
    ``v dt / 2``); the lateral position is held."""
    model = make_model(name, dt=0.1, accel_max=4.0)
    t = np.arange(61) * 0.1
    for v in (0.3, 5.0, 8.5, 14.0):
        x0 = model.state_from_velocity(3.0, 0.5, v, 0.0)
        X, _ = model.roll_out(x0, braking_controls(model, x0, 60))
        px, py = model.contingency_position(x0, t)
        ahead = px - X[:, 0]
        bound = 4.0 * 0.1 ** 2 / 8 + 1e-9
        behind = -bound if name == "double_integrator" else -1e-9
        assert ahead.min() >= behind and ahead.max() <= bound, (name, v, ahead.min(), ahead.max())
        assert np.allclose(py, X[:, 1]), (name, v)
        kept, _ = model.contingency_position(x0, t, brake=False)
        assert np.allclose(kept, 3.0 + v * t)  # the speed kept instead


@pytest.mark.parametrize("name", ["kinematic_bicycle", "double_integrator"])
def test_the_contingency_is_the_same_on_symbols(name):
    model = make_model(name, dt=0.1, accel_max=4.0)
    x = ca.SX.sym("x", 4)
    rng = np.random.default_rng(0)
    for t in (0.5, 2.0, 5.0):
        fn = ca.Function("c", [x], [ca.vertcat(*model.contingency_position(x, t))])
        for _ in range(5):
            x0 = rng.uniform([-5, -2, -0.3, 0.0], [5, 2, 0.3, 14.0])
            numeric = np.array(model.contingency_position(x0, t), float)
            assert np.allclose(np.asarray(fn(x0)).ravel(), numeric, atol=1e-9)


def test_the_margins_are_kept_along_and_across_apart():
    highway, overtake = get_scenario("highway"), get_scenario("overtake")
    assert highway.collision_shape(0.2) == pytest.approx((6.2, 2.5))
    assert highway.collision_shape(0.2, 0.05) == pytest.approx((6.2, 2.35))
    assert overtake.collision_shape(0.2, 0.05) == pytest.approx((2.7, None))  # a disc stays a disc
    # three abreast fit the band beside the road's limits with the lateral margin, not with 0.2
    low, high = highway.make_road().lateral_limits()
    assert 2 * highway.collision_shape(0.2, 0.05)[1] < high - low < 2 * highway.collision_shape(0.2)[1]


def test_the_planner_options_of_safety_are_checked():
    with pytest.raises(ValueError, match="hypotheses"):
        PlannerConfig(hypotheses=("fly",))
    with pytest.raises(ValueError, match="hypotheses"):
        PlannerConfig(hypotheses=())
    with pytest.raises(ValueError, match="contingency"):
        PlannerConfig(contingency=(-1.0,))
    with pytest.raises(ValueError, match="lateral_margin"):
        PlannerConfig(lateral_margin=-0.1)
    with pytest.raises(ValueError, match="restore_solver.*'fly'"):
        PlannerConfig(restore_solver="fly")
    with pytest.raises(ValueError, match="multiples of the step"):
        LexIBRPlanner("highway", ["ambulance"], PlannerConfig(T=6, T_l=3, contingency=(0.25,)))


def test_the_scenario_names_its_contingency_and_a_file_can_change_it():
    assert get_scenario("highway").planner.contingency == CONTINGENCY
    assert get_scenario("city").planner.contingency == ()
    for name in ("highway", "city"):
        data = get_scenario(name).to_dict()
        assert scenario_from_dict(data).planner.contingency == get_scenario(name).planner.contingency
    data = get_scenario("highway").to_dict()
    data["planner"]["contingency"] = "soon"
    with pytest.raises(ValueError, match="planner.contingency"):
        scenario_from_dict(data)


def test_the_scenario_names_the_hypotheses_of_the_others_and_a_file_can_change_them():
    """Every built-in but ``overtake`` keeps clear of what a vehicle not planned keeps doing
    (``keep``; ``straight`` is an option: docs/planner-safety.md has why it is not the default);
    ``overtake`` of its last observed action continued. A file's list is read back; a bad one
    names the field and the value."""
    assert get_scenario("overtake").planner.hypotheses == ("continue",)
    assert all(s.planner.hypotheses == ("keep",) for n, s in SCENARIOS.items() if n != "overtake")
    data = get_scenario("city").to_dict()
    assert "hypotheses" not in data["planner"]
    data["planner"]["hypotheses"] = ["brake", "keep"]
    assert scenario_from_dict(data).planner.hypotheses == ("brake", "keep")
    for bad in ("keep", [], ["keep", "keep"], ["fly"]):
        data["planner"]["hypotheses"] = bad
        with pytest.raises(ValueError, match=r"planner.hypotheses.*" + re.escape(repr(bad))):
            scenario_from_dict(data)
    data["planner"]["hypotheses"] = ["keep", "straight"]
    planner = LexIBRPlanner(scenario_from_dict(data), ["car_0", "car_1"])
    assert planner.ibr.tracks["car_0"] == [("ambulance", "keep"), ("ambulance", "straight"), ("car_1", None)]
    assert LexIBRPlanner("highway", ["car_0"], PlannerConfig(hypotheses=("straight",))).ibr.hypotheses == ("straight",)


def test_straight_drives_on_along_the_road_where_keep_turns_on():
    """A vehicle not planned, heading 0.1 rad off the road: ``keep`` (its null action) drifts
    sideways with that heading, ``straight`` holds its lateral position at its speed's share along
    the road; both from the measured state (steps 1 .. T, then the contingency's times)."""
    sc = get_scenario("highway")
    ibr = LexIBR(sc, ["car_0"], 6, hypotheses=("keep", "straight"), tail_times=CONTINGENCY)
    model = sc.make_model()
    x0 = sc.initial_states()
    x0[0] = model.state_from_velocity(0.0, -0.3, 10.0 * np.cos(0.1), 10.0 * np.sin(0.1))
    X = {a: model.roll_out(x0[i], np.zeros((6, model.control_dim)))[0] for i, a in enumerate(sc.agents)}
    ibr._predict_hypotheses(x0, X)
    keep, straight = ibr._hypothesis["ambulance", "keep"], ibr._hypothesis["ambulance", "straight"]
    times = np.concatenate([np.arange(1, 7) * model.dt, 0.6 + np.asarray(CONTINGENCY)])
    assert straight[:, 1] == pytest.approx(np.full(len(times), -0.3))
    assert straight[:, 0] == pytest.approx(10.0 * np.cos(0.1) * times, rel=1e-6)
    assert keep[5, 1] > -0.3 + 0.5  # 0.6 s at 1 m/s sideways


def test_the_contingency_is_kept_only_from_the_vehicles_not_planned():
    """Every planned player: its teammates once (no contingency against them; with all players
    planned no contingency at all, so that the all-planner game is the paper's), each other
    vehicle once per hypothesis."""
    sc = get_scenario("highway")
    ibr = LexIBR(sc, sc.agents, 6, tail_times=CONTINGENCY)
    assert len(ibr.tail_times) == 0 and all(r.pieces.tail is None for r in ibr.responders.values())
    ibr = LexIBR(sc, ["ambulance"], 6, hypotheses=("keep", "brake"), tail_times=CONTINGENCY)
    assert ibr.tracks["ambulance"] == [("car_0", "keep"), ("car_0", "brake"), ("car_1", "keep"), ("car_1", "brake")]
    assert ibr.responders["ambulance"].pieces.tail.shape == (4 * len(CONTINGENCY), 1)


def test_the_duty_to_avoid_is_the_follower_s_and_the_wrong_way_driver_s():
    """RSS's rules of responsibility: no contingency is kept from a vehicle behind in the same
    direction or from one driving against its lane's direction; it is from one ahead and from
    one coming the other way in its own lane."""
    sc = get_scenario("highway")
    ibr = LexIBR(sc, ["car_0"], 6, tail_times=CONTINGENCY)
    model = sc.make_model()
    me = model.state_from_velocity(20.0, 0.0, 8.0, 0.0)
    follower = model.state_from_velocity(5.0, 0.0, 12.0, 0.0)
    leader = model.state_from_velocity(40.0, 0.0, 8.0, 0.0)
    oncoming = model.state_from_velocity(60.0, 2.2, -8.0, 0.0)
    wrong_way = model.state_from_velocity(60.0, 0.0, -8.0, 0.0)  # in lane 0, which drives +x
    assert ibr._responsible(follower, me) and ibr._responsible(wrong_way, me)
    assert not ibr._responsible(leader, me) and not ibr._responsible(oncoming, me)


def test_with_scripted_cars_the_planner_ambulance_no_longer_crashes_and_passes():
    """Tuning variations 1-3 of ``highway``: the planner ambulance with scripted cars crashed in
    each of them without its contingency (kept here as ``contingency=()``); with it, it crosses its
    goal line in each and nobody crashes."""
    env = GoopEnv("highway", perturb=True)
    with_it = list(play(env, make_policies(env, SCRIPTED), seeds=[1, 2, 3], perturb=True))
    assert all(not e.crashed and e.outcome["ambulance"] == "success" for e in with_it), \
        [(e.seed, dict(e.outcome)) for e in with_it]
    without = list(play(env, make_policies(env, SCRIPTED, contingency=()), seeds=[1, 2, 3], perturb=True))
    assert all(e.crashed for e in without), [(e.seed, dict(e.outcome)) for e in without]


def test_a_fallback_that_verifies_is_executed_and_says_so():
    """The ambulance on a stopped car's tail, at speed: no feasible response (the contingency
    cannot stop in time), so it falls back; braking is the candidate that verifies the longest
    and the stage records one fallback, with what was executed."""
    sc = get_scenario("highway")
    model = sc.make_model()
    x0 = sc.initial_states()
    x0[0] = model.state_from_velocity(0.0, 0.0, 14.0, 0.0)
    x0[1] = model.state_from_velocity(16.0, 0.0, 0.0, 0.0)  # car_0 stopped 16 m ahead
    planner = LexIBRPlanner(replace(sc, planner=replace(sc.planner, T=6, T_l=3)), ["ambulance"])
    planner.plan(x0, 0)
    stage = planner.stats()["stages"][0]
    assert len(stage["fallbacks"]) == 1 and stage["fallbacks"][0].startswith("ambulance: ")
    assert "verified" in stage["fallbacks"][0]


def test_continue_repeats_the_last_observed_action():
    """``continue``: the vehicle's last observed control repeated over the horizon (then its speed
    kept, the lateral position held); without an observed control, the null one, which is
    ``keep``'s prediction with null padding."""
    sc = get_scenario("highway")
    ibr = LexIBR(sc, ["car_0"], 6, hypotheses=("keep", "continue"), tail_times=CONTINGENCY)
    model = sc.make_model()
    x0 = sc.initial_states()
    X = {a: model.roll_out(x0[i], np.zeros((6, model.control_dim)))[0] for i, a in enumerate(sc.agents)}
    ibr._predict_hypotheses(x0, X, {})
    assert ibr._hypothesis["ambulance", "continue"] == pytest.approx(ibr._hypothesis["ambulance", "keep"])
    accelerating = model.clip_control(np.array([2.0, 0.0]))
    ibr._predict_hypotheses(x0, X, {"ambulance": accelerating})
    gained = ibr._hypothesis["ambulance", "continue"][:, 0] - ibr._hypothesis["ambulance", "keep"][:, 0]
    assert gained[5] == pytest.approx(2.0 * 0.1 ** 2 * 15)  # 6 steps at 2 m/s^2: a dt^2 (0 + 1 + ... + 5)
    assert np.all(np.diff(gained[6:]) > 0)  # and 1.2 m/s faster after the horizon


def test_the_restoration_has_its_own_solver_option():
    """``restore_solver`` solves the least-collision problem; by default the backup solver's, else the
    levels' own. ``restore_backup`` is a second one, built only when asked for."""
    def safety_solvers(**options):
        planner = LexIBRPlanner("highway", ["ambulance"], PlannerConfig(T=6, T_l=3, **options))
        return planner.ibr.responders["ambulance"].safety.solver_name, planner.ibr.responders["ambulance"].levels[0].solver_name

    assert safety_solvers() == ("fatrop", "fatrop")
    assert safety_solvers(restore_solver="ipopt") == ("ipopt", "fatrop")
    assert safety_solvers(backup_solver="ipopt")[0] == "ipopt"
    responder = LexIBRPlanner("highway", ["ambulance"], PlannerConfig(T=6, T_l=3, restore_backup="ipopt")
                              ).ibr.responders["ambulance"]
    assert (responder.safety.solver_name, responder.safety_backup.solver_name) == ("fatrop", "ipopt")
    assert LexIBRPlanner("highway", ["ambulance"], PlannerConfig(T=6, T_l=3)).ibr.responders["ambulance"].safety_backup is None
    with pytest.raises(ValueError, match="restore_backup.*'fly'"):
        PlannerConfig(restore_backup="fly")


def test_a_mixed_team_plans_over_the_scenario_s_mixed_horizon():
    """``planner.T_mixed``: the horizon when the planner controls only some of the players
    (``overtake``: 20 steps among scripted cars, its own 10 when it plans every player); an
    explicit ``T`` wins; a bad value in a file names the field."""
    assert get_scenario("overtake").planner.T_mixed == 20 and get_scenario("highway").planner.T_mixed is None
    assert LexIBRPlanner("overtake", ["ambulance"]).T == 20
    assert LexIBRPlanner("overtake", ["ambulance", "car_0", "car_1"]).T == 10
    assert LexIBRPlanner("overtake", ["ambulance"], PlannerConfig(T=12)).T == 12
    assert LexIBRPlanner("highway", ["ambulance"]).T == get_scenario("highway").planner.T
    data = get_scenario("overtake").to_dict()
    assert scenario_from_dict(data).planner.T_mixed == 20
    for bad in (0, 3, "long", 2.5):  # below T_l = 5, or not an integer
        data["planner"]["T_mixed"] = bad
        with pytest.raises(ValueError, match=r"planner.T_mixed.*" + re.escape(repr(bad))):
            scenario_from_dict(data)
