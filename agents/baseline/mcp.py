"""A semismooth Newton solver of mixed complementarity problems (MCPs), sparse throughout.

The problem: find ``w`` with, for every component ``i``,

- ``lower[i] = -inf`` (a free variable): ``F_i(w) = 0``;
- ``lower[i]`` finite: ``w_i >= lower[i]``, ``F_i(w) >= 0`` and ``(w_i - lower[i]) F_i(w) = 0``

(``F(w) ⊥ w - lower``; no upper bounds). It is reformulated as the root of ``Phi(w) = 0``, with the
free rows ``F`` and each bounded row the *penalized Fischer-Burmeister* function of ``a = w - lower``
and ``b = F`` (Chen, Chen and Kanzow 2000):

    phi(a, b) = lam (a + b - sqrt(a^2 + b^2)) + (1 - lam) max(a, 0) max(b, 0),

which is zero exactly when ``a >= 0, b >= 0, a b = 0``. Newton steps on ``Phi`` with an element of
its generalized Jacobian, ``D_b J + D_a`` (``J`` the sparse Jacobian of ``F``, factorized by
``scipy.sparse.linalg.splu``), regularized by ``delta D_b`` (``delta`` 1e-8 .. 1) where the matrix is
singular or the step no descent direction; a nonmonotone Armijo line search on ``0.5 |Phi|^2``
against the largest of its last ``memory`` values; a gradient step when Newton's fails.

``solved`` means the natural residual ``max_i |min(w_i - lower_i, F_i)|`` (``|F_i|`` for a free
row) is at most ``tol``; otherwise the status says why not (``iteration cap``, ``stalled``: no step
decreases the merit, the usual sign of a problem without a solution; ``time cap``; ``not finite``), with the last
iterate and its residual. It never raises on a problem it cannot solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

__all__ = ["MCPResult", "solve_mcp", "natural_residual"]

_REGULARIZATION = (1e-8, 1e-6, 1e-4, 1e-2, 1.0)


@dataclass(frozen=True)
class MCPResult:
    """``w`` the last iterate ``(n,)``; ``solved``; ``status`` in words; ``residual`` its natural
    residual (see the module docstring); ``iterations``; ``time`` [s]."""

    w: np.ndarray
    solved: bool
    status: str
    residual: float
    iterations: int
    time: float


def natural_residual(w: np.ndarray, F: np.ndarray, lower: np.ndarray) -> float:
    """``max_i |min(w_i - lower_i, F_i)|``, ``|F_i|`` where ``lower_i = -inf`` (0 at a solution)."""
    bounded = np.isfinite(lower)
    r = np.abs(F).astype(float)
    r[bounded] = np.abs(np.minimum(w[bounded] - lower[bounded], F[bounded]))
    return float(r.max()) if r.size else 0.0


def solve_mcp(F: Callable[[np.ndarray], np.ndarray], J: Callable[[np.ndarray], sp.spmatrix], w0: np.ndarray,
              lower: np.ndarray, *, tol: float = 1e-8, max_iter: int = 200, penalty: float = 0.95, memory: int = 5,
              sigma: float = 1e-4, max_time: float | None = None) -> MCPResult:
    """Solve ``F(w) ⊥ w - lower`` from ``w0`` (see the module docstring). ``F``: ``(n,) -> (n,)``;
    ``J``: its Jacobian at ``w``, a scipy sparse matrix ``(n, n)``; ``lower`` ``(n,)``, ``-inf`` for a
    free variable (no other infinite bound); ``penalty``: ``lam`` of the penalized
    Fischer-Burmeister function (1: the plain one); ``memory``: merit values the line search
    compares with; ``max_time`` [s]: no new iteration after this long (status ``time cap``)."""
    lower = np.asarray(lower, float).reshape(-1)
    w = np.array(w0, float).reshape(-1)
    if w.shape != lower.shape:
        raise ValueError(f"w0 has shape {w.shape} but lower has {lower.shape}")
    if np.any(lower == np.inf):
        raise ValueError("a lower bound of +inf leaves no feasible point")
    if not 0.0 < penalty <= 1.0:
        raise ValueError(f"penalty must be in (0, 1], got {penalty!r}")
    bounded = np.isfinite(lower)
    w[bounded] = np.maximum(w[bounded], lower[bounded])  # start inside the bounds
    t0 = time.perf_counter()

    def merit(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Fw = np.asarray(F(w), float).reshape(-1)
        Phi = Fw.copy()
        a, b = w[bounded] - lower[bounded], Fw[bounded]
        Phi[bounded] = penalty * (a + b - np.hypot(a, b)) + (1 - penalty) * np.maximum(a, 0) * np.maximum(b, 0)
        return Phi, Fw

    def newton_matrix(w: np.ndarray, Fw: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
        """``D_b J + D_a`` (an element of the generalized Jacobian of Phi) and ``D_b``."""
        a, b = w[bounded] - lower[bounded], Fw[bounded]
        r = np.hypot(a, b)
        kink = r < 1e-14
        rs = np.where(kink, 1.0, r)
        both = (a > 0) & (b > 0)
        da = penalty * np.where(kink, 1 - 1 / np.sqrt(2), 1 - a / rs) + (1 - penalty) * np.where(both, b, 0.0)
        db = penalty * np.where(kink, 1 - 1 / np.sqrt(2), 1 - b / rs) + (1 - penalty) * np.where(both, a, 0.0)
        Da, Db = np.zeros(w.size), np.ones(w.size)
        Da[bounded], Db[bounded] = da, db
        return (sp.diags(Db) @ sp.csc_matrix(J(w)) + sp.diags(Da)).tocsc(), Db

    Phi, Fw = merit(w)
    psi = 0.5 * float(Phi @ Phi)
    history = [psi]
    status, iterations, rung = "iteration cap", 0, 0
    for iterations in range(max_iter + 1):
        if not np.all(np.isfinite(Phi)):
            status = "not finite"
            break
        if natural_residual(w, Fw, lower) <= tol:
            status = "solved"
            break
        if iterations == max_iter:
            break
        if max_time is not None and time.perf_counter() - t0 > max_time:
            status = "time cap"
            break
        H, Db = newton_matrix(w, Fw)
        grad = H.T @ Phi
        step, rung = _newton_step(H, Db, Phi, grad, max(rung - 1, 0))
        w_new = _line_search(merit, w, step, grad, max(history[-memory:]), sigma)
        if w_new is None:  # no descent along Newton's step: a gradient step, monotone
            w_new = _line_search(merit, w, -grad, grad, psi, sigma)
        if w_new is None:
            status = "stalled"
            break
        w, (Phi, Fw) = w_new, merit(w_new)
        psi = 0.5 * float(Phi @ Phi)
        history.append(psi)
    return MCPResult(w, status == "solved", status, natural_residual(w, Fw, lower), iterations,
                     time.perf_counter() - t0)


def _newton_step(H: sp.csc_matrix, Db: np.ndarray, Phi: np.ndarray, grad: np.ndarray, first: int = 0
                 ) -> tuple[np.ndarray, int]:
    """``-H^{-1} Phi``, with ``H + delta D_b`` for the first ``delta`` of the ladder ``(0, 1e-8 ..
    1)`` from rung ``first`` on that factorizes and gives a descent direction of the merit, and that
    rung; the gradient's opposite otherwise (rung: the last). The caller starts the next step one
    rung below the last one that worked: near a singular point most rungs fail, and each is a
    factorization."""
    ladder = (0.0, *_REGULARIZATION)
    for rung in range(first, len(ladder)):
        delta = ladder[rung]
        try:
            matrix = H if delta == 0.0 else (H + sp.diags(delta * Db)).tocsc()
            d = splu(matrix, permc_spec="COLAMD").solve(-Phi)
        except RuntimeError:  # singular
            continue
        with np.errstate(over="ignore"):  # a huge step: |d|^2.1 is inf (not descent), never an OverflowError
            descent = np.all(np.isfinite(d)) and grad @ d <= -1e-10 * np.float64(d @ d) ** 1.05
        if descent:
            return d, rung
    return -grad, len(ladder) - 1


def _line_search(merit: Callable, w: np.ndarray, d: np.ndarray, grad: np.ndarray, reference: float, sigma: float,
                 smallest: float = 1e-12) -> np.ndarray | None:
    """Armijo backtracking: the first ``w + t d`` (``t`` halved from 1) whose merit is at most
    ``reference + sigma t grad.d``; None when ``t`` falls below ``smallest``."""
    slope, t = float(grad @ d), 1.0
    while t >= smallest:
        trial = w + t * d
        Phi, _ = merit(trial)
        value = 0.5 * float(Phi @ Phi)
        if np.isfinite(value) and value <= reference + sigma * t * slope:
            return trial
        t *= 0.5
    return None
