"""Each objective is zero on a trajectory that satisfies it and positive on one that does not;
numeric and symbolic residuals agree; scenarios list the preference orders of the paper."""

import casadi as ca
import numpy as np
import pytest

from goop_env.dynamics import DoubleIntegrator
from goop_env.preferences import OBJECTIVES, Context, Objective, Preference, collision_residual, trajectory_violation
from goop_env.road import Road, RoadSpec
from goop_env.scenarios import get_scenario

MODEL = DoubleIntegrator(dt=0.1, accel_max=4.0)
ROAD = Road(RoadSpec("two_way", 200.0, 4.0, 2))
CTX = Context(MODEL, ROAD, 0, (100.0, 0.0))  # lane 0 drives +x, centre y = 0


def straight(y=0.0, vx=10.0, ax=0.0, ay=0.0, steps=10, x0=0.0):
    """A trajectory of ``steps`` stages from (x0, y) at speed vx: states (4, steps), controls (2, steps)."""
    x = np.array([x0, y, vx, 0.0])
    xs, us = [], []
    for _ in range(steps):
        u = np.array([ax, ay])
        x = np.asarray(MODEL.step(x, u), dtype=float)
        xs.append(x)
        us.append(u)
    return np.array(xs).T, np.array(us).T  # component-first: (4, steps), (2, steps)


CASES = {
    # objective: (params, satisfying trajectory, violating trajectory)
    "reach_goal": ({"tolerance": 200.0}, straight(), straight(x0=-500.0)),
    "stay_on_road": ({"margin": 1.0}, straight(y=0.0), straight(y=-3.0)),
    "stay_in_lane": ({"margin": 1.0}, straight(y=0.5), straight(y=3.0)),
    "not_brake": ({"tolerance": 0.0}, straight(ax=1.0), straight(ax=-2.0)),
    "speed_limit": ({"v_max": 12.0}, straight(vx=10.0), straight(vx=14.0)),
    "comfort": ({"threshold": 1.0}, straight(ax=0.5), straight(ax=3.0)),
}


def test_every_objective_has_a_case():
    assert set(CASES) == set(OBJECTIVES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_zero_when_satisfied_positive_when_not(name):
    params, good, bad = CASES[name]
    objective = Objective(name, params)
    assert trajectory_violation(objective, CTX, *good) == 0.0
    assert trajectory_violation(objective, CTX, *bad) > 0.0


@pytest.mark.parametrize("name", sorted(CASES))
def test_numeric_equals_symbolic(name, rng):
    objective = Objective(name, CASES[name][0])
    xs, us = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    f = ca.Function("r", [xs, us], [ca.vertcat(*objective.residuals(CTX, xs, us))])
    for _ in range(20):
        x = rng.uniform([-50, -6, -15, -3], [250, 10, 15, 3])
        u = rng.uniform(-4, 4, 2)
        numeric = np.asarray(objective.residuals(CTX, x, u), dtype=float).ravel()
        np.testing.assert_allclose(numeric, np.asarray(f(x, u)).ravel(), rtol=1e-10, atol=1e-10)


def test_collision_residual_sign():
    assert collision_residual((0.0, 0.0), (1.0, 0.0), 2.5) > 0  # too close
    assert collision_residual((0.0, 0.0), (5.0, 0.0), 2.5) < 0  # safe


def test_unknown_objective_and_parameter_raise():
    with pytest.raises(ValueError, match="unicorn"):
        Objective("unicorn")
    with pytest.raises(ValueError, match="speed"):
        Objective("reach_goal", {"speed": 3.0})


def test_preference_is_ordered_highest_first():
    pref = Preference.of("reach_goal", "stay_on_road")
    assert pref.names == ("reach_goal", "stay_on_road") and pref.K == 2


def test_reward_is_lexicographic():
    pref = Preference.of("not_brake", "stay_in_lane", "reach_goal")
    # any violation of level 1 costs more than the worst of every later level
    worst_lower = pref.reward([0.0, 1e9, 1e9])
    small_top = pref.reward([0.5, 0.0, 0.0])
    assert pref.reward([0.0, 0.0, 0.0]) == 0.0
    assert small_top < 0 and worst_lower < 0
    assert pref.reward([1e9, 0.0, 0.0]) < worst_lower


# the paper's orders; on the two-way road the cars' three levels are followed by a comfort
# tie-break (the lowest level: it decides nothing the paper's levels decide)
PAPER_ORDERS = {
    "highway": {"ambulance": ("reach_goal", "stay_on_road"), "car": ("not_brake", "stay_in_lane", "reach_goal", "comfort")},
    "city": {"ambulance": ("stay_on_road", "reach_goal"), "car": ("stay_in_lane", "not_brake", "reach_goal", "comfort")},
    "overtake": {"ambulance": ("reach_goal", "speed_limit", "comfort"), "car": ("speed_limit", "reach_goal", "comfort")},
}


@pytest.mark.parametrize("name", sorted(PAPER_ORDERS))
def test_scenario_orders_are_the_papers(name):
    scenario = get_scenario(name)
    for player in scenario.players:
        assert player.preference.names == PAPER_ORDERS[name][player.role], player.name


def test_overtake_k2_has_two_levels():
    assert {p.preference.K for p in get_scenario("overtake-k2").players} == {2}
