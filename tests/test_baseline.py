"""The coupled baseline (the reference's MCP): flattening against the sequential lexicographic
solution, the coupled solution is an equilibrium, the receding-horizon agent and its failures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from agents.baseline import BaselineConfig, BaselinePlanner, CoupledGame, make_baseline
from agents.lexibr.best_response import LexicographicBestResponse
from goop_env.env import GoopEnv
from goop_env.preferences import Preference, trajectory_violation
from goop_env.rollout import rollout
from goop_env.scenarios import get_scenario

RADIUS_MARGIN = 0.2


def _solve(game: CoupledGame, x0: np.ndarray, tolerance: float = 1e-6, kappa: float = 0.1, rounds: int = 9):
    """The relaxation schedule ``1.1 kappa**r`` for one stage from a cold start, continued past the
    reference's acceptance: the first round whose point has an exact residual of at most
    ``tolerance``."""
    w = game.initial_guess(x0)
    scales = game.scales(w)
    for eps in BaselineConfig(kappa=kappa, max_rounds=rounds).schedule:
        sol = game.solve(x0, eps, w, scales)
        if sol.solved and sol.residuals.converged(tolerance):
            return sol, scales
        if sol.solved:
            w = sol.w
    raise AssertionError(f"not converged: {sol.status}, {sol.residuals}")


def _values(scenario, agent: str, X: np.ndarray, U: np.ndarray) -> list[float]:
    ctx = scenario.contexts()[agent]
    pref = scenario.player(agent).preference
    return [trajectory_violation(o, ctx, X[1:].T, U.T) for o in pref.objectives]


def _responder(scenario, agent: str, T: int, n_others: int, tol: float = 1e-4) -> LexicographicBestResponse:
    model = scenario.make_model()
    return LexicographicBestResponse(model, scenario.contexts(model)[agent], scenario.player(agent).preference, T,
                                     n_others, scenario.collision_radius + RADIUS_MARGIN, rtol=tol, atol=tol)


# K = 3 is a known failure (docs/table1.md): below eps ~1e-3 the Newton solves hit their iteration
# cap with inner complementarity products ~3e-4, and at that point level 3 is not the lexicographic
# one (the relaxed inner complementarity lets level 3 give up some of level 2's optimality);
# checked at 1e-3, not 1e-6
@pytest.mark.parametrize("third, tolerance", [
    (None, 1e-6),
    pytest.param("comfort", 1e-3, marks=pytest.mark.xfail(strict=True, reason="K = 3 baseline does not converge")),
], ids=["K=2", "K=3"])
def test_single_player_flattening_matches_sequential_lexicographic_solution(third, tolerance):
    # one car: level 1 speed limit (a continuum of optima), level 2 reach the goal within it,
    # (K = 3) level 3 comfort among those
    base = get_scenario("overtake-k2")
    levels = [{"name": "speed_limit", "v_max": 8.0}, "reach_goal"] + ([third] if third else [])
    car = replace(base.player("car_0"), velocity=(7.5, 0.0), preference=Preference.of(*levels))
    scenario = replace(base, players=(car,))
    T = 4
    game = CoupledGame(scenario, T)
    sizes = game.level_sizes["car_0"]
    assert len(sizes) == len(levels) and all(b > a for a, b in zip(sizes, sizes[1:]))  # duals became primals
    x0 = scenario.initial_states()
    sol, _ = _solve(game, x0, tolerance)
    flat = _values(scenario, "car_0", sol.X["car_0"], sol.U["car_0"])
    br = _responder(scenario, "car_0", T, 0, tol=1e-7).respond(x0[0], np.zeros((0, T, 2)), np.zeros((T, 2)))
    seq = _values(scenario, "car_0", br.X, br.U)
    assert flat[0] == pytest.approx(seq[0], abs=1e-4)  # both keep the speed limit
    assert flat[1] == pytest.approx(seq[1], rel=1e-3)  # and get as close to the goal
    if third:
        assert flat[2] == pytest.approx(seq[2], rel=1e-2, abs=1e-3)  # as comfortably
    # the goal is a line across the road: the along-road motion is determined, the lateral one is
    # free at both levels (the two solvers pick different, equally good lateral paths)
    np.testing.assert_allclose(sol.X["car_0"][:, 0], br.X[:, 0], atol=2e-2)
    np.testing.assert_allclose(sol.X["car_0"][:, 1], br.X[:, 1], atol=0.1)
    # not a trivial match: without the first level the car would speed
    assert np.max(np.hypot(br.X[:, 2], br.X[:, 3])) <= 8.0 + 1e-2
    assert sol.residuals.converged(tolerance)


def test_residual_check_rejects_a_point_that_violates_complementarity():
    base = get_scenario("overtake-k2")
    car = replace(base.player("car_0"), velocity=(7.5, 0.0),
                  preference=Preference.of({"name": "speed_limit", "v_max": 8.0}, "reach_goal"))
    scenario = replace(base, players=(car,))
    game = CoupledGame(scenario, 3)
    x0 = scenario.initial_states()
    sol, scales = _solve(game, x0)
    assert game.residuals(sol.w, x0, scales).converged(1e-6)
    # a positive multiplier on a control bound that is far from active: lam * h = 1 * h > 0
    w = sol.w.copy()
    lam = np.flatnonzero(game.lower == 0.0)  # the multipliers of the outer level's inequalities
    w[lam[0]] = 1.0
    bad = game.residuals(w, x0, scales)
    assert bad.complementarity > 0.1 and not bad.converged(1e-6)
    # the solver's word is not enough either: a round solved at a large relaxation is not exact
    one = game.solve(x0, 1.1, game.initial_guess(x0), scales)
    assert one.solved and not one.residuals.converged(1e-6) and one.residuals.inner > 1e-3


def test_two_player_solution_is_an_equilibrium():
    # the ambulance closes in on the car ahead in its lane: the shared collision constraint binds
    base = get_scenario("overtake-k2")
    amb = replace(base.player("ambulance"), position=(0.0, 0.0), velocity=(12.0, 0.0))
    car = replace(base.player("car_0"), position=(4.5, 1.0), velocity=(7.0, 0.0))
    scenario = replace(base, players=(amb, car))
    T = 4
    game = CoupledGame(scenario, T, radius=scenario.collision_radius + RADIUS_MARGIN)
    x0 = scenario.initial_states()
    # the exact residual stalls at ~2e-4 here (docs/table1.md); the point the reference accepts
    # (inner products <= 5e-2, scaled) is not yet an equilibrium: its ambulance gains 0.1 % at level 1
    sol, _ = _solve(game, x0, 3e-4, kappa=0.5, rounds=16)
    gap = np.hypot(*(sol.X["ambulance"][:, :2] - sol.X["car_0"][:, :2]).T)
    assert np.min(gap) >= scenario.collision_radius + RADIUS_MARGIN - 1e-3
    assert np.min(gap[1:]) < scenario.collision_radius + RADIUS_MARGIN + 0.5  # the constraint is active
    for i, agent in enumerate(scenario.agents):
        other = scenario.agents[1 - i]
        mine = _values(scenario, agent, sol.X[agent], sol.U[agent])
        br = _responder(scenario, agent, T, 1).respond(x0[i], sol.X[other][None, 1:, :2], sol.U[agent])
        assert br.feasible
        deviation = _values(scenario, agent, br.X, br.U)
        for k, (v_eq, v_br) in enumerate(zip(mine, deviation)):
            tol = 1e-3 * max(1.0, v_eq) + 1e-4
            assert v_br >= v_eq - tol, f"{agent} improves level {k + 1} by deviating: {v_br} < {v_eq}"
            if v_br > v_eq + tol:
                break  # the deviation is worse at this level: lower levels do not matter


def test_rollout_with_policy_kind_baseline_reports_stats():
    env = GoopEnv("overtake-k2", max_cycles=4)
    from agents.base import make_policies

    policies = make_policies(env, {a: "baseline" for a in env.possible_agents}, T=3, T_l=2, L=5, epsilon=None,
                             padding=None)
    record = rollout(env, policies, seed=1, perturb=True)
    stats = record.policy_stats["ambulance"]
    assert stats["build_time"] > 0
    assert [s["step"] for s in stats["stages"]] == [0, 2]
    for stage in stats["stages"]:
        assert stage["time"] >= stage["solve_time"] > 0
        assert stage["converged"] and not stage["fallbacks"]
        assert stage["l1_next"] is None
        assert len(stage["rounds"]) >= 1
    assert not any(record.collision.values())
    overlays = policies["car_0"].overlays()
    assert set(overlays["plans"]) == set(env.possible_agents)


@pytest.mark.slow
def test_baseline_plays_traffic():
    from agents.base import make_policies

    env = GoopEnv(get_scenario("highway-traffic").with_traffic(n_cars=3), max_cycles=2)
    policies = make_policies(env, {a: "baseline" for a in env.possible_agents}, T=2, T_l=2)
    record = rollout(env, policies, seed=0, perturb=True)
    (stage,) = record.policy_stats["ambulance"]["stages"]
    assert stage["converged"] and not stage["fallbacks"] and not any(record.collision.values())


def test_failure_falls_back_and_is_reported():
    env = GoopEnv("overtake-k2", max_cycles=4)
    policies = make_baseline(env, ["ambulance"], T=3, T_l=2, max_iter=1, max_rounds=1)
    planner = policies["ambulance"].planner
    obs, _ = env.reset(seed=0)
    planner.reset()
    a0 = policies["ambulance"].act(obs["ambulance"])
    stage = planner.stats()["stages"][0]
    assert not stage["converged"] and stage["fallbacks"] == ["ambulance: braking"]
    assert np.all(np.isfinite(a0)) and a0[0] < 0  # braking
    x = env.joint_state()
    planner.plan(x, 2)  # a second failure: the previous plan, shifted
    assert planner.stats()["stages"][1]["fallbacks"] == ["ambulance: shifted previous plan"]


def test_bad_config_is_a_value_error():
    with pytest.raises(ValueError, match="kappa"):
        BaselineConfig(kappa=1.5)
    with pytest.raises(ValueError, match="T_l"):
        BaselineConfig(T=3, T_l=4)
    env = GoopEnv("overtake-k2")
    with pytest.raises(ValueError, match="unknown agent"):
        BaselinePlanner(env.base_scenario, ["nobody"], BaselineConfig(T=2, T_l=1))
    with pytest.raises(ValueError, match="option"):
        make_baseline(env, ["ambulance"], "fast")
