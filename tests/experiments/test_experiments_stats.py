"""Statistics of the studies against hand-computed values."""

import math

import numpy as np
import pytest

from pinswarm.experiments import stats


def test_bootstrap_of_a_constant_is_the_constant():
    assert stats.bootstrap_ci([2.5] * 7, seed=1) == (2.5, 2.5)


def test_bootstrap_of_two_values_spans_them():
    # Resample means of [0, 1] (n = 2) are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4: the 2.5 % and
    # 97.5 % quantiles are 0 and 1.
    assert stats.bootstrap_ci([0.0, 1.0], seed=3) == (0.0, 1.0)


def test_bootstrap_is_seeded():
    x = np.arange(20.0) ** 1.5
    assert stats.bootstrap_ci(x, seed=5) == stats.bootstrap_ci(x, seed=5)
    assert stats.bootstrap_ci(x, seed=5) != stats.bootstrap_ci(x, seed=6)
    lo, hi = stats.bootstrap_ci(x, seed=5)
    assert lo < x.mean() < hi


def test_bootstrap_edge_cases():
    assert all(math.isnan(v) for v in stats.bootstrap_ci([], seed=0))
    assert stats.bootstrap_ci([4.0, float("nan")], seed=0) == (4.0, 4.0)  # non-finite values left out


def test_describe():
    d = stats.describe([1.0, 2.0, 3.0, 4.0, float("nan")], seed=0)
    assert d["n"] == 4
    assert d["mean"] == 2.5 and d["median"] == 2.5
    assert d["std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert d["per_run"] == [1.0, 2.0, 3.0, 4.0, None]
    assert d["ci95"][0] <= 2.5 <= d["ci95"][1]


def test_wilcoxon_exact_value():
    # Five positive differences, no ties: the exact two-sided p is 2 * (1/2)^5 = 0.0625.
    assert stats.wilcoxon_p([1, 2, 3, 4, 5], [0, 0, 0, 0, 0]) == pytest.approx(0.0625)
    assert stats.wilcoxon_p([0, 0, 0, 0, 0], [1, 2, 3, 4, 5]) == pytest.approx(0.0625)


def test_wilcoxon_all_ties_is_one():
    assert stats.wilcoxon_p([1.0, 2.0], [1.0, 2.0]) == 1.0


def test_paired_comparison_counts():
    c = stats.paired_comparison([1.0, 2.0, 3.0], [2.0, 2.0, 1.0], seed=0, against="b")
    assert (c["n"], c["wins"], c["ties"], c["losses"]) == (3, 1, 1, 1)
    assert c["win_rate"] == pytest.approx(1 / 3)
    assert c["win_rate_excluding_ties"] == pytest.approx(1 / 2)
    assert c["mean_difference"] == pytest.approx(1 / 3)
    assert c["median_difference"] == 0.0
    assert c["against"] == "b"
    assert 0.0 <= c["p_value"] <= 1.0


def test_paired_comparison_rejects_unequal_lengths():
    with pytest.raises(ValueError):
        stats.paired_comparison([1.0], [1.0, 2.0], seed=0)


def test_wilson_interval_hand_values():
    z = 1.959963984540054
    lo, hi = stats.wilson_interval(5, 10)
    p, n = 0.5, 10
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (lo, hi) == pytest.approx((centre - half, centre + half))
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = stats.wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(z * z / (10 + z * z))


def test_rate():
    r = stats.rate([True, False, True, True])
    assert (r["k"], r["n"], r["rate"]) == (3, 4, 0.75)
    assert r["ci95"][0] < 0.75 < r["ci95"][1]


def test_mcnemar_exact():
    assert stats.mcnemar_exact(0, 5) == pytest.approx(0.0625)  # 2 * (1/2)^5
    assert stats.mcnemar_exact(3, 3) == 1.0
    assert stats.mcnemar_exact(0, 0) == 1.0


def test_paired_rate_difference():
    a = [False, False, True, False]
    b = [True, True, True, False]
    d = stats.paired_rate_difference(a, b, seed=0)
    assert d["difference"] == pytest.approx(-0.5)
    assert (d["only_a"], d["only_b"]) == (0, 2)
    assert d["mcnemar_p"] == pytest.approx(0.5)  # 2 * (1/2)^2
    assert d["ci95"][0] <= -0.5 <= d["ci95"][1]


def test_rounding_noise_is_a_tie():
    c = stats.paired_comparison([1.0, 2.0], [1.0 + 1e-15, 2.0 - 1e-15], seed=0)
    assert (c["wins"], c["ties"], c["losses"]) == (0, 2, 0)
    assert c["mean_difference"] == 0.0 and c["p_value"] == 1.0


def test_higher_is_better():
    c = stats.paired_comparison([3.0, 1.0, 2.0], [1.0, 2.0, 2.0], seed=0, lower_is_better=False)
    assert (c["wins"], c["ties"], c["losses"]) == (1, 1, 1)
    assert c["mean_difference"] == pytest.approx(1 / 3) and c["lower_is_better"] is False
