"""The TOST margin is a fraction of |base's mean|: equivalence on returns (negative means) is tested, not NaN."""
from __future__ import annotations

import math

import numpy as np

from pts_torchrl.analysis.results import EpisodeTable, curve_rows
from pts_torchrl.analysis.stats import pairwise_stats


def _table(base_returns: np.ndarray, pts_returns: np.ndarray) -> EpisodeTable:
    rows = []
    for method, returns in (("base", base_returns), ("pts", pts_returns)):
        rows += curve_rows("mc", "target", 25, method, -returns.astype(np.int64), returns)
    return EpisodeTable.from_rows(rows)


def test_equivalence_of_two_negative_mean_return_curves_is_tested_with_a_positive_margin():
    rng = np.random.default_rng(0)
    base = -400.0 + rng.normal(0.0, 2.0, size=(30, 20))
    pts = -400.0 + rng.normal(0.0, 2.0, size=(30, 20))
    rows = pairwise_stats(_table(base, pts), "mc", ["base", "pts"], "return")
    assert {r.window for r in rows} >= {"area"}
    for row in rows:
        assert row.mean_a < 0 and row.margin > 0 and math.isclose(row.margin, 0.05 * abs(row.mean_a))
        assert row.p_equivalence < 0.05, row  # 2-return noise against a 20-return margin: equivalent


def test_two_negative_mean_curves_far_apart_are_not_equivalent():
    rng = np.random.default_rng(1)
    base = -400.0 + rng.normal(0.0, 2.0, size=(30, 20))
    rows = pairwise_stats(_table(base, base - 100.0), "mc", ["base", "pts"], "return")
    assert all(0.5 < row.p_equivalence <= 1.0 for row in rows)
