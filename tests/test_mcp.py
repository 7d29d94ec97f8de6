"""The semismooth Newton MCP solver (agents.baseline.mcp) on classic problems with known solutions."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from agents.baseline.mcp import natural_residual, solve_mcp

INF = np.inf


def _lcp(M, q):
    M = sp.csc_matrix(M)
    return (lambda w: M @ w + q), (lambda w: M)


def test_a_linear_complementarity_problem():
    F, J = _lcp([[2.0, 1.0], [1.0, 2.0]], np.array([-5.0, -6.0]))
    r = solve_mcp(F, J, np.zeros(2), np.zeros(2))
    assert r.solved and np.allclose(r.w, [4 / 3, 7 / 3], atol=1e-8)
    # an active bound: q pushes the second variable to 0 (F_2 > 0 there)
    F, J = _lcp([[2.0, 1.0], [1.0, 2.0]], np.array([-4.0, 3.0]))
    r = solve_mcp(F, J, np.ones(2), np.zeros(2))
    assert r.solved and np.allclose(r.w, [2.0, 0.0], atol=1e-8)


def _four_variable_ncp(c2: float, c3: float, d3: float):
    """Kojima-Shindo's NCP (``c2, c3, d3 = 10, 9, 9``) or Josephy's (``3, 3, 1``): the same
    quadratic map but for ``x3``'s coefficient in ``F_2``, ``x4``'s in ``F_3`` and ``F_3``'s constant;
    ``(F, J)``."""
    def F(x):
        x1, x2, x3, x4 = x
        return np.array([3 * x1**2 + 2 * x1 * x2 + 2 * x2**2 + x3 + 3 * x4 - 6,
                         2 * x1**2 + x1 + x2**2 + c2 * x3 + 2 * x4 - 2,
                         3 * x1**2 + x1 * x2 + 2 * x2**2 + 2 * x3 + c3 * x4 - d3,
                         x1**2 + 3 * x2**2 + 2 * x3 + 3 * x4 - 3])

    def J(x):
        x1, x2, x3, x4 = x
        return sp.csc_matrix([[6 * x1 + 2 * x2, 2 * x1 + 4 * x2, 1, 3],
                              [4 * x1 + 1, 2 * x2, c2, 2],
                              [6 * x1 + x2, x1 + 4 * x2, 2, c3],
                              [2 * x1, 6 * x2, 2, 3]])
    return F, J


def test_kojima_shindo_reaches_one_of_its_two_solutions_one_degenerate():
    """Two solutions: (sqrt(6)/2, 0, 0, 1/2), degenerate (x2 = F_2 = 0), and (1, 0, 3, 0)."""
    known = [np.array([np.sqrt(6) / 2, 0, 0, 0.5]), np.array([1.0, 0, 3, 0])]
    F, J = _four_variable_ncp(10.0, 9.0, 9.0)
    for start in (np.zeros(4), np.ones(4), np.array([1.0, 0, 0, 1])):
        r = solve_mcp(F, J, start, np.zeros(4), tol=1e-9)
        assert r.solved, (start, r.status, r.residual)
        assert min(np.abs(r.w - s).max() for s in known) < 1e-6, r.w


def test_josephy():
    """Its solution (sqrt(6)/2, 0, 0, 1/2), from MCPLIB's starts."""
    F, J = _four_variable_ncp(3.0, 3.0, 1.0)
    for start in (np.zeros(4), np.ones(4)):
        r = solve_mcp(F, J, start, np.zeros(4), tol=1e-9)
        assert r.solved and np.allclose(r.w, [np.sqrt(6) / 2, 0.0, 0.0, 0.5], atol=1e-6), (start, r)


def test_a_mixed_problem_the_kkt_conditions_of_a_bounded_least_squares():
    """min 0.5 (x - 2)^2 s.t. x <= 1: x free, its multiplier bounded; x = 1, lambda = 1."""
    F = lambda w: np.array([w[0] - 2 + w[1], 1 - w[0]])  # noqa: E731
    J = lambda w: sp.csc_matrix([[1.0, 1.0], [-1.0, 0.0]])  # noqa: E731
    r = solve_mcp(F, J, np.zeros(2), np.array([-INF, 0.0]))
    assert r.solved and np.allclose(r.w, [1.0, 1.0], atol=1e-8)


def test_a_degenerate_solution_both_sides_zero():
    """F(w) = w: the only solution w = 0 has w_i = F_i = 0 (the kink of every complementarity
    function); the solver reaches it from afar."""
    r = solve_mcp(lambda w: w.copy(), lambda w: sp.identity(3, format="csc"), np.array([5.0, 0.0, 2.0]), np.zeros(3))
    assert r.solved and np.abs(r.w).max() < 1e-8


def test_lower_bounds_other_than_zero():
    F, J = _lcp(np.eye(2), np.array([-1.0, 1.0]))
    r = solve_mcp(F, J, np.zeros(2), np.array([2.0, -3.0]))  # w1 >= 2 active (F_1 = 1 > 0), w2 = -1 interior
    assert r.solved and np.allclose(r.w, [2.0, -1.0], atol=1e-8)


def test_a_problem_without_a_solution_is_reported_not_solved():
    """F(w) = -1 can never be >= 0: not solved, with the residual and a reason, never raised."""
    r = solve_mcp(lambda w: -np.ones(2), lambda w: sp.csc_matrix((2, 2)), np.zeros(2), np.zeros(2), max_iter=50)
    assert not r.solved and r.status in ("stalled", "iteration cap") and r.residual > 0.5


def test_a_large_sparse_lcp_never_densifies():
    """A tridiagonal LCP of 20 000 variables (a dense Jacobian would take 3.2 GB)."""
    n = 20_000
    M = sp.diags([-np.ones(n - 1), 4 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csc")
    q = np.where(np.arange(n) % 2 == 0, -1.0, 1.0)
    r = solve_mcp(lambda w: M @ w + q, lambda w: M, np.zeros(n), np.zeros(n), tol=1e-10)
    assert r.solved and natural_residual(r.w, M @ r.w + q, np.zeros(n)) <= 1e-10


def test_bad_input_is_a_value_error():
    F, J = _lcp(np.eye(2), np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        solve_mcp(F, J, np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="penalty"):
        solve_mcp(F, J, np.zeros(2), np.zeros(2), penalty=0.0)
    with pytest.raises(ValueError, match="lower bound"):
        solve_mcp(F, J, np.zeros(2), np.array([0.0, INF]))


def test_a_huge_newton_step_is_not_an_error():
    # J = 1e-150 I: Newton's step is ~1e150 and |d|^2.1 overflows a Python float (an OverflowError
    # once stopped a baseline stage); the solver must return a result instead
    F = lambda w: 1e-150 * w + 1.0  # noqa: E731
    J = lambda w: sp.identity(2, format="csc") * 1e-150  # noqa: E731
    result = solve_mcp(F, J, np.zeros(2), np.full(2, -np.inf), max_iter=20)
    assert isinstance(result.solved, bool) and result.iterations <= 20
