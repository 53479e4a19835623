"""Windows, Student's t-tests (against hand computation) and the confidence band."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from pts_torchrl.analysis.results import EpisodeTable, curve_rows
from pts_torchrl.analysis.stats import (
    STATS_COLUMNS,
    confidence_band,
    one_sample_t,
    pairwise_stats,
    student_t,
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
    text = write_stats(tmp_path / "stats.csv", stats).read_text().splitlines()
    assert text[0] == ",".join(STATS_COLUMNS)
    assert STATS_COLUMNS == ("experiment", "source_episodes", "window", "method_a", "method_b", "mean_a",
                             "mean_b", "t", "p", "df")
    assert len(text) == 1 + len(stats)
