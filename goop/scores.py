"""Scores as the field reports them: rates with 95 % intervals, interquartile means over training
seeds with bootstrap intervals (rliable's practice, Agarwal et al. 2021), and the lexicographic
ranking of teams: crashes first, then success, then progress, never a sum that rewards stopping.

- :func:`rate`: a proportion with its Wilson score interval (95 %).
- :func:`mean`: a mean with its percentile-bootstrap interval (95 %).
- :func:`iqm`: the interquartile mean over runs (training seeds) of each run's mean over its
  episodes, with a two-level percentile-bootstrap interval (runs resampled, then each run's
  episodes), for scores of shape ``(runs, episodes)``.
- :func:`rank`: teams ordered by :data:`RANKING` (each compared at the first criterion where they
  differ by more than the tolerance).

Every interval is seeded (``seed``): the same scores give the same interval.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["Estimate", "rate", "mean", "iqm", "rank", "RANKING", "CONFIDENCE"]

CONFIDENCE = 0.95
_Z = 1.959963984540054  # the normal quantile of 0.975
_RESAMPLES = 2000

RANKING = (("crash_rate", "min"), ("success_rate", "max"), ("progress", "max"))
"""The ranking's criteria, in order, and which way is better."""

RTOL, ATOL = 0.01, 1e-6  # two values within this are a tie for the ranking


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95 % interval ``[low, high]``."""

    value: float
    low: float
    high: float

    def text(self, digits: int = 2) -> str:
        """``"0.80 [0.70, 0.88]"`` (``"–"`` for NaN)."""
        if math.isnan(self.value):
            return "–"
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def rate(hits: int, n: int) -> Estimate:
    """``hits`` of ``n`` with the Wilson score interval (sound at 0 and at n, unlike the normal one)."""
    if n <= 0:
        return Estimate(math.nan, math.nan, math.nan)
    p = hits / n
    centre = (p + _Z * _Z / (2 * n)) / (1 + _Z * _Z / n)
    half = _Z / (1 + _Z * _Z / n) * math.sqrt(p * (1 - p) / n + _Z * _Z / (4 * n * n))
    return Estimate(p, max(0.0, centre - half), min(1.0, centre + half))


def mean(values: Sequence[float], seed: int = 0) -> Estimate:
    """The mean of ``values`` with a percentile-bootstrap interval."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return Estimate(math.nan, math.nan, math.nan)
    means = x[np.random.default_rng(seed).integers(0, x.size, (_RESAMPLES, x.size))].mean(axis=1)
    return Estimate(float(x.mean()), *_percentiles(means))


def iqm(scores: Any, seed: int = 0) -> Estimate:
    """The interquartile mean over runs of the runs' mean scores, ``scores`` of shape ``(runs,
    episodes)`` (one run: its mean), with a two-level percentile-bootstrap interval."""
    x = np.atleast_2d(np.asarray(scores, dtype=float))
    R, E = x.shape
    if x.size == 0:
        return Estimate(math.nan, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    runs = rng.integers(0, R, (_RESAMPLES, R))
    episodes = rng.integers(0, E, (_RESAMPLES, R, E))
    resampled = x[runs[:, :, None], episodes].mean(axis=2)  # (resamples, runs)
    return Estimate(float(_iqm(x.mean(axis=1))), *_percentiles(_iqm(resampled, axis=1)))


def rank(rows: Sequence[Mapping[str, Any]], criteria: Sequence[tuple[str, str]] = RANKING,
         name: str = "team") -> tuple[str, str]:
    """The rows (each with ``name`` and the criteria's values) ranked: ``"A > B = C"``, and the
    criterion that separated the first two (``"tie"`` when none did)."""

    def compare(a: Mapping[str, Any], b: Mapping[str, Any]) -> int:
        for key, better in criteria:
            c = _cmp(a[key], b[key])
            if c:
                return c if better == "min" else -c
        return 0

    ranked = sorted(rows, key=functools.cmp_to_key(compare))
    if not ranked:
        return "", "tie"
    text = str(ranked[0][name])
    for prev, cur in zip(ranked, ranked[1:]):
        text += (" = " if compare(prev, cur) == 0 else " > ") + str(cur[name])
    decided = "tie"
    if len(ranked) > 1:
        decided = next((key for key, _ in criteria if _cmp(ranked[0][key], ranked[1][key])), "tie")
    return text, decided


# -- helpers --------------------------------------------------------------------------------


def _value(v: Any) -> float:
    return float(v.value if isinstance(v, Estimate) else v)


def _cmp(a: Any, b: Any) -> int:
    a, b = _value(a), _value(b)
    if math.isnan(a) or math.isnan(b):
        return 0 if math.isnan(a) and math.isnan(b) else (1 if math.isnan(a) else -1)
    if abs(a - b) <= ATOL + RTOL * max(abs(a), abs(b)):
        return 0
    return -1 if a < b else 1


def _iqm(values: np.ndarray, axis: int | None = None) -> Any:
    """The interquartile mean: the mean of what is left when a quarter is cut from each end
    (``scipy.stats.trim_mean(values, 0.25)``, as rliable computes it)."""
    from scipy.stats import trim_mean

    return trim_mean(values, 0.25, axis=axis)


def _percentiles(values: np.ndarray) -> tuple[float, float]:
    tail = 100 * (1 - CONFIDENCE) / 2
    low, high = np.percentile(values, [tail, 100 - tail])
    return float(low), float(high)

