"""The stage-wise NLP builder (agents.nlp) and the problems built with it."""

from __future__ import annotations

import shutil
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from goop_env.dynamics import DoubleIntegrator
from goop_env.preferences import Preference
from goop_env.scenarios import get_scenario

from agents.baseline.kkt import flatten_player
from agents.lexibr.best_response import LevelOutcome, LevelStatus
from agents.lexibr.problem import LevelProblem, SafetyProblem
from agents.pieces import player_pieces
from agents.nlp import StageNLP, call_solver, default_solver_options, merge_options


def _integrator(N: int = 3) -> tuple[StageNLP, list, list, object]:
    """A scalar integrator ``x_{t+1} = x_t + u_t`` from the parameter ``x0``, ``|u| <= 1``."""
    x = [ca.SX.sym(f"x{t}") for t in range(N + 1)]
    u = [ca.SX.sym(f"u{t}") for t in range(N)]
    x0 = ca.SX.sym("x0")
    nlp = StageNLP(N)
    for t in range(N):
        nlp.state("x", x[t], stage=t)
        nlp.control("u", u[t], -1.0, 1.0, stage=t)
        nlp.gap(x[t + 1] - x[t] - u[t], stage=t)
    nlp.constraint(x[0] - x0, stage=0)
    nlp.state("x", x[N], stage=N)
    nlp.constraint(x[N], -np.inf, 2.5, stage=N, name="final")
    return nlp, x, u, x0


def test_stage_major_layout_index_maps_and_fatrop_structure():
    nlp, x, u, x0 = _integrator(3)
    problem = nlp.build("integrator", "fatrop", ca.sumsqr(ca.vertcat(*x) - 5.0), x0)
    assert problem.nw == 7 and problem.ng == 5
    np.testing.assert_array_equal(problem.index["x"], [[0], [2], [4], [6]])  # (stages, size)
    np.testing.assert_array_equal(problem.index["u"], [[1], [3], [5]])
    np.testing.assert_array_equal(problem.rows["final"], [[4]])  # gaps first in each stage, then path rows
    assert problem.structure == {"structure_detection": "manual", "N": 3, "nx": [1, 1, 1, 1], "nu": [1, 1, 1, 0],
                                 "ng": [1, 0, 0, 1]}
    np.testing.assert_array_equal(problem.lbx, [-np.inf, -1, -np.inf, -1, -np.inf, -1, -np.inf])
    np.testing.assert_array_equal(problem.ubg, [0, 0, 0, 0, 2.5])
    call = problem.call(np.zeros(problem.nw), np.array([0.0]))
    w = np.asarray(call.sol["x"]).ravel()
    np.testing.assert_allclose(w[problem.index["x"]].ravel(), [0, 1, 2, 2.5], atol=1e-4)  # u at its bound, then x_N
    assert problem.infeasibility(w, np.array([0.0])) < 1e-4


@pytest.mark.parametrize("solver", ["ipopt", "sqp"])
def test_other_solvers_get_no_fatrop_structure(solver):
    nlp, x, u, x0 = _integrator(2)
    problem = nlp.build("integrator", solver, ca.sumsqr(ca.vertcat(*u)), x0)
    assert problem.structure is None and "structure_detection" not in problem.options
    call = problem.call(np.zeros(problem.nw), np.array([1.0]))
    assert call.sol is not None and call.stats["success"], call.status


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_jit_compiles_through_the_cache_once_and_solves_the_same(tmp_path, monkeypatch):
    """``{"jit": True}``: the NLP functions compiled by gcc through agents.jit_cc; the second
    build of the same NLP takes the object from the cache; the solution is the uncompiled one's."""
    monkeypatch.setenv("GOOP_JIT_CACHE", str(tmp_path))
    solutions = []
    for options in (None, {"jit": True}, {"jit": True}):
        nlp, x, u, x0 = _integrator(3)
        problem = nlp.build("integrator", "fatrop", ca.sumsqr(ca.vertcat(*x) - 5.0), x0, options)
        solutions.append(np.asarray(problem.call(np.zeros(problem.nw), np.array([0.0])).sol["x"]))
        if options:
            assert problem.options["compiler"] == "shell" and len(list(tmp_path.glob("*.o"))) == 1
    np.testing.assert_allclose(solutions[1], solutions[0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(solutions[2], solutions[1])


def test_gap_rows_must_match_the_next_stage_states():
    x = [ca.SX.sym(f"x{t}", 2) for t in range(2)]
    nlp = StageNLP(1)
    nlp.state("x", x[0], stage=0)
    nlp.state("x", x[1], stage=1)
    nlp.gap(x[1][0] - x[0][0], stage=0)  # one row for two states
    with pytest.raises(ValueError, match="gap rows"):
        nlp.build("bad", "ipopt", ca.sumsqr(x[1]), ca.SX(0, 1))
    with pytest.raises(ValueError, match="last stage"):
        nlp.control("u", ca.SX.sym("u"), stage=1)
    with pytest.raises(ValueError, match="stage"):
        nlp.state("x", ca.SX.sym("y"), stage=2)


def test_options_deep_merged_and_rejected_options_named():
    merged = merge_options({"fatrop": {"max_iter": 200, "tol": 1e-4}, "print_time": False},
                           {"fatrop": {"max_iter": 1}}, None, {"print_time": True})
    assert merged == {"fatrop": {"max_iter": 1, "tol": 1e-4}, "print_time": True}
    nlp, x, u, x0 = _integrator(2)
    problem = nlp.build("integrator", "fatrop", ca.sumsqr(ca.vertcat(*u)), x0, {"fatrop": {"max_iter": 7}})
    assert problem.options["fatrop"] == {**default_solver_options("fatrop")["fatrop"], "max_iter": 7}
    with pytest.raises(ValueError, match="ipopt.max_iter"):
        nlp.build("integrator", "fatrop", ca.sumsqr(ca.vertcat(*u)), x0, {"ipopt.max_iter": 3})


def test_solver_failure_reported_programming_error_raised():
    def crashing(**_):
        raise RuntimeError("solver crashed")

    def buggy(**_):
        raise TypeError("a bug")

    z = np.zeros(1)
    call = call_solver(crashing, z, z, z, z, z, z)
    assert call.sol is None and call.status == "error: solver crashed"
    with pytest.raises(TypeError, match="a bug"):
        call_solver(buggy, z, z, z, z, z, z)
    nlp, x, u, x0 = _integrator(2)
    problem = nlp.build("integrator", "ipopt", ca.sumsqr(ca.vertcat(*u)), x0)
    with pytest.raises(ValueError, match="w0"):
        problem.call(np.zeros(problem.nw + 1), np.array([0.0]))


def test_level_problem_layout_is_the_documented_one():
    """``[x_t, c_t, u_t, s_t]`` per stage, then ``[x_T, c_T]``; fatrop's structure as documented."""
    sc = get_scenario("overtake")
    model = DoubleIntegrator(dt=0.1, accel_max=4.0)
    pref = sc.player("ambulance").preference
    T, no = 5, 2
    pieces = player_pieces(model, sc.contexts(model)["ambulance"], pref, T, no, 2.7)
    k = pref.K - 1
    problem = LevelProblem(pieces, k, "fatrop")
    n, m, nc, ns = model.state_dim, model.control_dim, k, problem.ns
    stride = n + nc + m + ns
    idx = np.arange(T * stride).reshape(T, stride)
    np.testing.assert_array_equal(problem.ix, np.vstack([idx[:, :n], T * stride + np.arange(n)]))
    np.testing.assert_array_equal(problem.ic, np.vstack([idx[:, n:n + nc], T * stride + n + np.arange(nc)]))
    np.testing.assert_array_equal(problem.iu, idx[:, n + nc:n + nc + m])
    np.testing.assert_array_equal(problem.is_, idx[:, n + nc + m:])
    np.testing.assert_array_equal(problem.ub_rows, np.arange(problem.ng - nc, problem.ng))
    assert problem.nlp.structure == {
        "structure_detection": "manual", "N": T, "nx": [n + nc] * (T + 1), "nu": [m + ns] * T + [0],
        "ng": [n + nc + ns + no] + [ns + no] * (T - 1) + [nc + 1]}  # + the terminal condition (lateral stop)
    safety = SafetyProblem(pieces, "fatrop")
    assert safety.nlp.structure["ng"] == [n + no] + [no] * (T - 1) + [1]


def test_state_bounds_are_the_players_hard_bounds():
    """The player's hard state bounds (the bicycle's speed bound, and the drivable area for the
    lateral position, LIMIT_MARGIN inside it) are variable bounds of x_1 .. x_T in a level problem
    and a row per step and finite bound in the flattened baseline."""
    from agents.pieces import LIMIT_MARGIN

    sc = replace(get_scenario("overtake-k2"), dynamics="kinematic_bicycle")
    sc = replace(sc, players=sc.players[:2])
    model = sc.make_model()
    T = 3
    ctx = sc.contexts(model)["car_0"]
    pieces = player_pieces(model, ctx, sc.player("car_0").preference, T, 1, 2.7)
    problem = LevelProblem(pieces, 0, "ipopt")
    lbx, ubx = problem.nlp.lbx[problem.ix], problem.nlp.ubx[problem.ix]  # (T + 1, n)
    assert np.all(np.isinf(lbx[0])) and np.all(np.isinf(ubx[0]))  # x_0 is pinned by a constraint instead
    low, high = ctx.state_bounds(LIMIT_MARGIN)
    y_low, y_high = ctx.road.lateral_limits()
    assert (low[1], high[1]) == (y_low + LIMIT_MARGIN, y_high - LIMIT_MARGIN) and LIMIT_MARGIN > 0
    assert low[3] == model.state_low[3] and high[3] == model.state_high[3]
    np.testing.assert_array_equal(lbx[1:], np.tile(low, (T, 1)))
    np.testing.assert_array_equal(ubx[1:], np.tile(high, (T, 1)))
    eps = ca.SX.sym("eps")
    finite = int(np.isfinite(model.state_low).sum() + np.isfinite(model.state_high).sum())
    assert finite == 2  # the bicycle's speed bounds; the integrator's forward velocity has one (>= 0)
    one_level = replace(sc, players=(replace(sc.player("car_0"), preference=Preference.of("reach_goal")),))
    rows = {name: int(flatten_player(s, "car_0", T, eps).h.numel())
            for name, s in (("bicycle", one_level), ("integrator", replace(one_level, dynamics="double_integrator")))}
    # per step: the bicycle's 2 speed bounds against the integrator's 1 forward-velocity bound; the
    # integrator also has the 2 rows of its terminal condition (it can stop sideways in the drivable area)
    assert rows["bicycle"] - rows["integrator"] == T * (finite - 1) - 2
    no_verge = replace(one_level, dynamics="double_integrator", road=replace(one_level.road, verge=0.0))
    assert int(flatten_player(no_verge, "car_0", T, eps).h.numel()) == rows["integrator"]  # still 2 rows per step


@pytest.mark.parametrize("outcome, text", [
    (LevelOutcome(LevelStatus.SOLVED, "Solve_Succeeded"), "Solve_Succeeded"),
    (LevelOutcome(LevelStatus.FEASIBLE_ITERATE, "Maximum_Iterations_Exceeded", converged=False),
     "Maximum_Iterations_Exceeded (feasible iterate)"),
    (LevelOutcome(LevelStatus.GUESS_KEPT, "Solve_Succeeded"), "Solve_Succeeded (guess kept)"),
    (LevelOutcome(LevelStatus.SKIPPED), "skipped"),
    (LevelOutcome(LevelStatus.SKIPPED, restored="Solve_Succeeded"),
     "restored by the safety problem (Solve_Succeeded); skipped"),
    (LevelOutcome(LevelStatus.FAILED_PREVIOUS_KEPT, "fatrop_status_1"), "failed: fatrop_status_1 (previous kept)"),
    (LevelOutcome(LevelStatus.FAILED, "Infeasible_Problem_Detected"), "failed: Infeasible_Problem_Detected"),
    (LevelOutcome(LevelStatus.NOT_RESTORED, "fatrop_status_1", restored="Solve_Succeeded"),
     "failed: fatrop_status_1; not restored by the safety problem (Solve_Succeeded)"),
    (LevelOutcome(LevelStatus.NOT_SOLVED, blocked_by=0), "not solved: level 1 infeasible"),
])
def test_level_status_words(outcome, text):
    assert outcome.text == text


def test_fatrop_barrier_starts_per_level_and_instance():
    """A player's first level starts fatrop's barrier as fatrop does (mu_init 0.1, bound_push
    0.01: agents.nlp.first_level_solver_options), the later levels small (default_solver_options),
    their warm instances with the small push (warm_solver_options); the caller's options win."""
    sc = get_scenario("overtake")
    model = DoubleIntegrator(dt=0.1, accel_max=4.0)
    pieces = player_pieces(model, sc.contexts(model)["ambulance"], sc.player("ambulance").preference, 4, 2, 2.7)

    def start(nlp):
        return {key: nlp.options["fatrop"][key] for key in ("mu_init", "bound_push")}

    levels = [LevelProblem(pieces, k, "fatrop", warm=True) for k in range(pieces.K)]
    assert start(levels[0].nlp) == {"mu_init": 0.1, "bound_push": 0.01} and levels[0].warm_nlp is None
    assert start(levels[1].nlp) == {"mu_init": 1e-5, "bound_push": 0.1}
    assert start(levels[2].warm_nlp) == {"mu_init": 1e-5, "bound_push": 1e-4}
    mine = LevelProblem(pieces, 0, "fatrop", {"fatrop": {"mu_init": 1e-3}})
    assert start(mine.nlp) == {"mu_init": 1e-3, "bound_push": 0.01}
