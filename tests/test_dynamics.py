"""One model, two uses: numeric and symbolic evaluations of each model agree."""

import casadi as ca
import numpy as np
import pytest

from goop_env.dynamics import MODELS, DoubleIntegrator, KinematicBicycle, make_model


@pytest.mark.parametrize("name", sorted(MODELS))
def test_numeric_equals_symbolic(name, rng):
    model = make_model(name, dt=0.1)
    n, m = model.state_dim, model.control_dim
    xs, us = ca.SX.sym("x", n), ca.SX.sym("u", m)
    f = ca.Function("f", [xs, us], [model.step(xs, us)])
    for _ in range(50):
        x = rng.uniform(-10, 10, n)
        if name == "kinematic_bicycle":
            x[3] = abs(x[3])
        u = rng.uniform(model.control_low, model.control_high)
        numeric = np.asarray(model.step(x, u), dtype=float).ravel()
        symbolic = np.asarray(f(x, u), dtype=float).ravel()
        listed = np.asarray(model.step(x.tolist(), u.tolist()), dtype=float)
        np.testing.assert_allclose(numeric, symbolic, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(listed, symbolic, rtol=1e-12, atol=1e-12)


def test_double_integrator_is_exact_zero_order_hold():
    model = DoubleIntegrator(dt=0.1, accel_max=4.0)
    x = np.array([1.0, 2.0, 3.0, -1.0])
    u = np.array([2.0, -4.0])
    nxt = np.asarray(model.step(x, u), dtype=float)
    np.testing.assert_allclose(nxt[:2], x[:2] + 0.1 * x[2:] + 0.5 * 0.01 * u)
    np.testing.assert_allclose(nxt[2:], x[2:] + 0.1 * u)


def test_batched_columns_match_single_states(rng):
    model = KinematicBicycle(dt=0.1)
    X = rng.uniform(1, 5, (4, 7))
    U = rng.uniform(model.control_low[:, None], model.control_high[:, None], (2, 7))
    batched = np.asarray(model.step(X, U), dtype=float)
    for j in range(7):
        np.testing.assert_allclose(batched[:, j], np.asarray(model.step(X[:, j], U[:, j]), dtype=float))


def test_bounds_are_part_of_the_model():
    di = DoubleIntegrator(dt=0.1, accel_max=3.0)
    np.testing.assert_allclose(di.control_high, [3.0, 3.0])
    np.testing.assert_allclose(di.control_low, [-3.0, -3.0])
    bike = KinematicBicycle(dt=0.1)
    assert bike.speed_bounds[0] == 0.0 and bike.speed_bounds[1] > 0


@pytest.mark.parametrize("bad", [{"dt": 0.0}, {"dt": -1.0}, {"accel_max": float("nan")}])
def test_bad_parameters_raise(bad):
    with pytest.raises(ValueError):
        make_model("double_integrator", **{"dt": 0.1, **bad})


def test_unknown_model_raises():
    with pytest.raises(ValueError, match="unicorn"):
        make_model("unicorn")
