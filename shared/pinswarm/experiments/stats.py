"""Statistics of the studies: bootstrap intervals (seeded), paired tests, binomial intervals.

Every function is deterministic: the bootstrap draws from a ``numpy.random.Generator`` built from the seed
passed in, and the tests are scipy's exact/asymptotic formulas.

* :func:`bootstrap_ci` — BCa bootstrap interval of a statistic (default the mean), scipy's.
* :func:`describe` — ``{"n", "mean", "median", "std", "ci95", "per_run"}`` of one measure.
* :func:`paired_comparison` — paired differences ``a - b``: Wilcoxon signed-rank p-value, the win rate of
  ``a`` (``a < b``: lower is better), ties, the mean difference and its bootstrap interval.
* :func:`wilson_interval` — Wilson score interval of a binomial proportion (scipy's ``binomtest``).
* :func:`fdr_adjust` — Benjamini-Hochberg adjusted p-values (``scipy.stats.false_discovery_control``).
* :func:`rate`, :func:`rate_of` — a proportion (of flags, of counts) with its Wilson interval.
* :func:`mcnemar_exact` — exact (binomial) McNemar test of two paired binary outcomes.
* :func:`paired_rate_difference` — difference of two paired proportions, paired bootstrap interval, McNemar.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np


def _sps():
    """scipy.stats, imported on first use (it is the slowest import of the package: ~0.5 s), so that
    the CLI and the study modules load without it until a statistic is computed."""
    from scipy import stats

    return stats


N_BOOT = 10_000
LEVEL = 0.95

__all__ = [
    "LEVEL",
    "N_BOOT",
    "TIE_TOL",
    "bootstrap_ci",
    "describe",
    "fdr_adjust",
    "mcnemar_exact",
    "paired_comparison",
    "paired_rate_difference",
    "rate",
    "rate_of",
    "wilcoxon_p",
    "wilson_interval",
]


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    x = np.asarray(values, dtype=float).ravel()
    return x[np.isfinite(x)]


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    seed: int,
    *,
    n_boot: int = N_BOOT,
    level: float = LEVEL,
    statistic: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[float, float]:
    """Bias-corrected and accelerated (BCa) bootstrap interval of ``statistic`` (default: the mean) over
    the finite ``values``: ``scipy.stats.bootstrap(method="BCa")`` with ``n_boot`` resamples drawn from
    ``numpy.random.default_rng(seed)``.

    ``statistic`` takes an array and an ``axis`` keyword (vectorised, like ``np.mean``). An empty input
    gives ``(nan, nan)``; a constant input (a single value included) gives ``(x, x)``, where BCa is
    undefined.
    """
    x = _finite(values)
    if x.size == 0:
        return (math.nan, math.nan)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    if np.all(x == x[0]):
        value = float(x[0]) if statistic is None else float(statistic(x, axis=-1))
        return (value, value)
    stat = np.mean if statistic is None else statistic
    lo, hi = _scipy_interval(x, stat, seed, n_boot, level, "BCa")
    if not (math.isfinite(lo) and math.isfinite(hi)):  # BCa degenerate (e.g. all but one value equal)
        lo, hi = _scipy_interval(x, stat, seed, n_boot, level, "percentile")
    return (lo, hi)


def _scipy_interval(
    x: np.ndarray, statistic: Callable, seed: int, n_boot: int, level: float, method: str
) -> tuple[float, float]:
    """``scipy.stats.bootstrap`` interval of ``statistic`` over ``x`` by ``method``, resamples drawn from
    ``numpy.random.default_rng(seed)``."""
    res = _sps().bootstrap(
        (x,),
        statistic,
        n_resamples=int(n_boot),
        confidence_level=level,
        method=method,
        vectorized=True,
        batch=2000,
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def describe(values: Sequence[float] | np.ndarray, seed: int, *, per_run: bool = True) -> dict:
    """Mean, median, standard deviation, 95 % bootstrap interval of the mean, and (optionally) the values.

    Non-finite values (a run that produced none) are kept in ``per_run`` as ``None`` (JSON null) and left
    out of the statistics; ``n`` counts the finite ones.
    """
    raw = np.asarray(values, dtype=float).ravel()
    x = raw[np.isfinite(raw)]
    out: dict = {
        "n": int(x.size),
        "mean": float(x.mean()) if x.size else None,
        "median": float(np.median(x)) if x.size else None,
        "std": float(x.std(ddof=1)) if x.size > 1 else None,
        "ci95": list(bootstrap_ci(x, seed)) if x.size else [None, None],
    }
    if per_run:
        out["per_run"] = [float(v) if np.isfinite(v) else None for v in raw]
    return out


def wilcoxon_p(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of the paired differences ``a - b``.

    Zero differences are dropped (``zero_method="wilcox"``); scipy uses the exact distribution for small
    samples without ties and the normal approximation otherwise. All differences zero (or none): 1.0.
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0 or np.all(d == 0):
        return 1.0
    res = _sps().wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    return float(res.pvalue)


TIE_TOL = 1e-12


def paired_comparison(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    seed: int,
    *,
    against: str = "",
    tie_tol: float = TIE_TOL,
    lower_is_better: bool = True,
) -> dict:
    """Paired comparison of ``a`` against ``b`` (lower is better unless ``lower_is_better=False``).

    Differences within ``tie_tol`` (absolute) are floating-point noise and count as exact ties (0).
    Returns ``n`` (pairs with both values finite), ``wins`` (a better than b), ``ties`` (a == b), ``losses``,
    ``win_rate`` = wins / n, ``win_rate_excluding_ties`` = wins / (n - ties), ``mean_difference``
    (mean of a - b) with its bootstrap ``ci95_difference``, ``median_difference``, and the Wilcoxon
    signed-rank ``p_value``.
    """
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} vs {b.size}")
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    d = a - b
    d[np.abs(d) <= tie_tol] = 0.0
    n = int(d.size)
    wins, ties = int(((d < 0) if lower_is_better else (d > 0)).sum()), int((d == 0).sum())
    out = {
        "n": n,
        "wins": wins,
        "ties": ties,
        "losses": n - wins - ties,
        "win_rate": wins / n if n else None,
        "win_rate_excluding_ties": wins / (n - ties) if n - ties else None,
        "mean_difference": float(d.mean()) if n else None,
        "median_difference": float(np.median(d)) if n else None,
        "ci95_difference": list(bootstrap_ci(d, seed)) if n else [None, None],
        "p_value": wilcoxon_p(d, np.zeros_like(d)) if n else None,
    }
    if against:
        out["against"] = against
    if not lower_is_better:
        out["lower_is_better"] = False
    return out


def wilson_interval(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Wilson score interval of the proportion k / n (``(nan, nan)`` for n = 0):
    ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    ci = _sps().binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def rate(flags: Sequence[bool] | np.ndarray) -> dict:
    """``{"k", "n", "rate", "ci95"}`` of boolean outcomes, with the Wilson interval."""
    x = np.asarray(flags, dtype=bool).ravel()
    return rate_of(int(x.sum()), int(x.size))


def rate_of(k: int, n: int) -> dict:
    """``{"k", "n", "rate", "ci95"}`` of ``k`` successes in ``n`` trials, with the Wilson interval."""
    k, n = int(k), int(n)
    lo, hi = wilson_interval(k, n)
    return {"k": k, "n": n, "rate": k / n if n else None, "ci95": [lo, hi] if n else [None, None]}


def mcnemar_exact(b: int, c: int) -> float:
    """Exact two-sided McNemar p-value for ``b`` and ``c`` discordant pairs (binomial test, p = 1/2)."""
    n = int(b) + int(c)
    if n == 0:
        return 1.0
    return float(_sps().binomtest(int(min(b, c)), n, 0.5, alternative="two-sided").pvalue)


def paired_rate_difference(
    a: Sequence[bool] | np.ndarray, b: Sequence[bool] | np.ndarray, seed: int, *, n_boot: int = N_BOOT
) -> dict:
    """Paired proportions: ``rate(a) - rate(b)`` with a paired bootstrap interval and McNemar's exact test.

    ``only_a`` counts pairs where only ``a`` is true, ``only_b`` where only ``b`` is.
    """
    a = np.asarray(a, dtype=bool).ravel()
    b = np.asarray(b, dtype=bool).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} vs {b.size}")
    n = int(a.size)
    only_a, only_b = int((a & ~b).sum()), int((~a & b).sum())
    d = a.astype(float) - b.astype(float)
    return {
        "n": n,
        "difference": float(d.mean()) if n else None,
        "ci95": list(bootstrap_ci(d, seed, n_boot=n_boot)) if n else [None, None],
        "only_a": only_a,
        "only_b": only_b,
        "mcnemar_p": mcnemar_exact(only_a, only_b),
    }


def fdr_adjust(p_values: Sequence[float | None]) -> list[float | None]:
    """Benjamini-Hochberg adjusted p-values (q-values) of a family of tests,
    ``scipy.stats.false_discovery_control(method="bh")``; ``None`` entries (no test) stay ``None`` and
    are not counted in the family."""
    idx = [i for i, p in enumerate(p_values) if p is not None]
    out: list[float | None] = [None] * len(p_values)
    if idx:
        q = _sps().false_discovery_control([float(p_values[i]) for i in idx], method="bh")
        for i, v in zip(idx, np.atleast_1d(q), strict=True):
            out[i] = float(v)
    return out
