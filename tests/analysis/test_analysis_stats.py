"""Windows, Student's t-tests and TOST (against hand computation and scipy) and the confidence band."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from pts_torchrl.analysis.results import EpisodeTable, curve_rows
from pts_torchrl.analysis.stats import (
    STATS_COLUMNS,
    confidence_band,
    non_inferiority,
    one_sample_t,
    pairwise_stats,
    student_t,
    tost,
    window_values,
    write_stats,
)


def test_student_t_by_hand():
    # means 2 and 5, both sample variances 1, pooled variance 1: t = -3 / sqrt(1/3 + 1/3)
    r = student_t(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    assert r.t == pytest.approx(-3.0 / math.sqrt(2.0 / 3.0))
    assert r.df == 4
    assert r.p == pytest.approx(2 * scipy.stats.t.sf(3.0 / math.sqrt(2.0 / 3.0), 4))
    assert (r.mean_a, r.mean_b) == (2.0, 5.0)


def test_student_t_unequal_sizes_by_hand():
    # a: mean 5, SS 20; b: mean 2, SS 2; pooled var 22 / 4; se = sqrt(5.5 (1/4 + 1/2))
    r = student_t(np.array([2.0, 4.0, 6.0, 8.0]), np.array([1.0, 3.0]))
    assert r.t == pytest.approx(3.0 / math.sqrt(5.5 * 0.75))
    assert r.df == 4


def test_student_t_constant_samples():
    assert student_t(np.ones(3), np.ones(4)).p == 1.0
    r = student_t(np.ones(3), np.zeros(3))
    assert r.t == math.inf and r.p == 0.0


def test_one_sample_t_matches_scipy():
    a = np.array([3.0, 5.0, 4.0, 8.0])
    r = one_sample_t(a, 10.0)
    expected = scipy.stats.ttest_1samp(a, 10.0)
    assert (r.t, r.p, r.df) == pytest.approx((expected.statistic, expected.pvalue, 3))
    assert one_sample_t(np.full(5, 1000.0), 1000.0).p == 1.0


def test_tost_by_hand_and_against_scipy():
    a, b = np.array([10.0, 12.0, 11.0, 13.0]), np.array([9.0, 11.0, 10.0])
    # d = 11.5 - 10 = 1.5; s_a^2 = 5/3, s_b^2 = 1; se^2 = 5/12 + 1/3 = 3/4; Welch-Satterthwaite df
    se, va, vb = math.sqrt(0.75), 5.0 / 12.0, 1.0 / 3.0
    df = 0.75 ** 2 / (va ** 2 / 3 + vb ** 2 / 2)
    low, high = non_inferiority(a, b, 2.0), non_inferiority(b, a, 2.0)
    assert (low.t, low.df) == pytest.approx(((1.5 + 2.0) / se, df))
    assert low.p == pytest.approx(scipy.stats.t.sf((1.5 + 2.0) / se, df))
    assert high.p == pytest.approx(scipy.stats.t.cdf((1.5 - 2.0) / se, df))
    # scipy's one-sided Welch tests of the shifted samples: H1 d > -margin and H1 d < margin
    ref_low = scipy.stats.ttest_ind(a + 2.0, b, equal_var=False, alternative="greater")
    ref_high = scipy.stats.ttest_ind(a - 2.0, b, equal_var=False, alternative="less")
    r = tost(a, b, 2.0)
    assert r.p == pytest.approx(max(ref_low.pvalue, ref_high.pvalue)) and r.p == pytest.approx(high.p)
    assert r.t == pytest.approx(ref_high.statistic)  # the binding side
    assert (r.mean_a, r.mean_b, r.margin) == (11.5, 10.0, 2.0)


def test_tost_equivalent_only_within_the_margin():
    rng = np.random.default_rng(3)
    base = 1000.0 + rng.normal(0.0, 1.0, 30)
    margin = 0.05 * base.mean()
    close = base.mean() * 1.001 + rng.normal(0.0, 1.0, 30)  # 0.1% apart, tiny variance
    far = base.mean() * 1.2 + rng.normal(0.0, 1.0, 30)  # 20% apart
    assert tost(close, base, margin).p < 1e-20
    assert student_t(close, base).p < 0.05  # yet significantly different
    assert tost(far, base, margin).p > 0.999
    assert tost(base, far, margin).p > 0.999
    assert tost(close, base, 0.0).p >= 0.5  # a zero margin can never be shown


def test_tost_constant_samples():
    assert tost(np.full(5, 4000.0), np.full(5, 3999.0), 1.5).p == 0.0
    assert tost(np.full(5, 4000.0), np.full(5, 3990.0), 1.5).p == 1.0
    one = tost(np.full(5, 4000.0), np.array([3990.0, 4000.0, 4010.0]), 200.0)
    assert one.df == pytest.approx(2.0)  # Welch: only the varying sample's df
    assert math.isnan(tost(np.ones(1), np.ones(3), 1.0).p)


def test_windows():
    curves = np.arange(50, dtype=float).reshape(2, 25)  # trial 0: 0..24, trial 1: 25..49
    np.testing.assert_allclose(window_values(curves, "first10"), [4.5, 29.5])
    np.testing.assert_allclose(window_values(curves, "area"), [12.0, 37.0])
    np.testing.assert_allclose(window_values(curves, "last10pct"), [23.0, 48.0])  # ceil(2.5) = 3 episodes
    short = np.array([[1.0, 2.0, 3.0]])
    assert window_values(short, "first10").tolist() == [2.0]
    assert window_values(short, "last10pct").tolist() == [3.0]
    with pytest.raises(ValueError, match="unknown window"):
        window_values(short, "middle")  # type: ignore[arg-type]


def test_confidence_band_by_hand():
    mean, low, high = confidence_band(np.array([[1.0, 0.0], [3.0, 0.0]]))
    half = scipy.stats.t.ppf(0.975, 1) * math.sqrt(2.0) / math.sqrt(2.0)  # 12.706
    np.testing.assert_allclose(mean, [2.0, 0.0])
    np.testing.assert_allclose(low, [2.0 - half, 0.0])
    np.testing.assert_allclose(high, [2.0 + half, 0.0])
    mean, low, high = confidence_band(np.array([[5.0, 6.0]]))
    np.testing.assert_array_equal(low, mean)


def test_pairwise_stats_rows_and_csv(tmp_path):
    rng = np.random.default_rng(0)
    rows = curve_rows("mc", "source", 0, "base", rng.integers(100, 200, (4, 20)), np.zeros((4, 20)))
    methods = ("base", "ppr", "pts", "pts+ppr")
    for k in (25, 100):
        for m in methods:
            steps = rng.integers(100, 200, (4, 20))
            rows += curve_rows("mc", "target", k, m, steps, -steps)
    table = EpisodeTable.from_rows(rows)
    stats = pairwise_stats(table, "mc", methods, "steps")
    assert len(stats) == 2 * 3 * 6
    first = stats[0]
    assert (first.source_episodes, first.window, first.method_a, first.method_b) == (25, "first10", "base", "ppr")
    a = window_values(table.curves("target", "base", 25), "first10")
    b = window_values(table.curves("target", "ppr", 25), "first10")
    assert first.t == pytest.approx(scipy.stats.ttest_ind(a, b).statistic)
    assert first.df == 6
    margin = 0.05 * a.mean()
    assert first.margin == pytest.approx(margin) and first.p_equivalence == pytest.approx(tost(a, b, margin).p)
    assert all(row.margin == pytest.approx(0.1 * window_values(table.curves("target", "base", row.source_episodes),
                                                                row.window).mean())
               for row in pairwise_stats(table, "mc", methods, "steps", margin=0.1))
    assert math.isnan(pairwise_stats(table, "mc", ("ppr", "pts"), "steps")[0].p_equivalence)  # no base
    text = write_stats(tmp_path / "stats.csv", stats).read_text().splitlines()
    assert text[0] == ",".join(STATS_COLUMNS)
    assert STATS_COLUMNS == ("experiment", "source_episodes", "window", "method_a", "method_b", "mean_a",
                             "mean_b", "t", "p", "df", "margin", "p_equivalence")
    assert len(text) == 1 + len(stats)
