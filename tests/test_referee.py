"""The rules of a step are written once (goop_env.referee): on one game's floats they give what they
give on B games' arrays, row by row, and both environments judge their steps with them."""

import numpy as np
import pytest

from goop_env.env import GoopEnv
from goop_env.referee import Referee, Trackers
from goop_env.scenarios import SCENARIOS
from goop_env.vector import GoopVectorEnv

B = 6


def _states(env, rng):
    """B joint states (n, N, B) around each player's start, some of them crashed or off the road."""
    start = env.base_scenario.initial_states(env.model).T[:, :, None]  # (n, N, 1)
    X = start + np.array([4.0, 1.5, 0.3, 2.0])[:, None, None] * rng.normal(size=(4,) + start.shape[1:2] + (B,))
    X[:, 1, 0] = X[:, 0, 0]  # game 0: two vehicles at one place
    return X


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_the_rules_on_floats_are_the_rules_on_arrays_row_by_row(scenario):
    env = GoopEnv(scenario)
    rng = np.random.default_rng(1)
    referee = Referee(env.base_scenario, env.model, env.road, env.T_g)
    N, m = len(env.possible_agents), env.model.control_dim
    X, U = _states(env, rng), rng.uniform(-6.0, 6.0, (m, N, B))
    crossed, kept = rng.random((N, B)) < 0.3, rng.random((N, B)) < 0.7
    start, ceiling = rng.uniform(0.0, 300.0, (N, B)), rng.uniform(0.0, 100.0, (N, B))
    ending = rng.random(B) < 0.5
    ambulance = int(np.argmax(env.roles))  # game 1: the ambulance crosses its goal line now (its bonus)
    X[0, ambulance, 1], crossed[ambulance, 1] = env.goals[ambulance, 0] + 5.0 * env.directions[ambulance], False
    batch = Trackers(crossed.copy(), kept.copy(), start, ceiling)
    collided, off_limits, violations, rewards = referee.judge(X.transpose(1, 0, 2), U.transpose(1, 0, 2), batch)
    infos = referee.report(X.transpose(1, 0, 2), violations, collided, off_limits, ending, batch, rewards)
    for g in range(B):
        one = Trackers(crossed[:, g].tolist(), kept[:, g].tolist(), start[:, g].tolist(), ceiling[:, g].tolist())
        xs, us = X[:, :, g].T.tolist(), U[:, :, g].T.tolist()
        c, o, v, r = referee.judge(xs, us, one)
        game = referee.report(xs, v, c, o, bool(ending[g]), one, r)
        for i in range(N):
            assert c[i] == collided[i][g] and o[i] == off_limits[i][g]
            assert r[i] == pytest.approx(rewards[i][g], rel=1e-12, abs=1e-12)
            for key, value in game[i].items():
                if isinstance(value, str):  # the outcome
                    assert value == infos[i][key][g], f"{key} of agent {i}, game {g}"
                else:
                    np.testing.assert_allclose(np.asarray(value, float), np.asarray(infos[i][key][g], float),
                                               rtol=1e-12, atol=1e-12, err_msg=f"{key} of agent {i}, game {g}")
        assert one.crossed == batch.crossed[:, g].tolist() and one.kept == batch.kept[:, g].tolist()
    assert any(o.any() for o in off_limits) or any(np.any(c) for c in collided)  # the crash rules are exercised
    assert infos[ambulance]["goal_reached"][1]


def test_both_environments_judge_with_the_referee():
    assert isinstance(GoopEnv("highway")._referee, Referee)
    assert isinstance(GoopVectorEnv("highway", 2)._referee, Referee)
