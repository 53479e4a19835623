"""The claim checks on fabricated curves where the claim clearly holds or clearly fails."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from pts_torchrl.analysis.claims import CLAIMS, ClaimContext

LOWER = ClaimContext(higher_is_better=False)
HIGHER = ClaimContext(higher_is_better=True)
RNG = np.random.default_rng(1)


def _noisy(mean_curve: np.ndarray, trials: int = 20, sd: float = 5.0) -> np.ndarray:
    return mean_curve[None, :] + RNG.normal(0.0, sd, (trials, len(mean_curve)))


def test_claim1_converges_by_half():
    episodes = np.arange(1, 101)
    fast = _noisy(150 + 1500 * np.exp(-episodes / 8.0))
    assert CLAIMS[1].check({"base": fast}, LOWER).holds is True
    linear = _noisy(1600 - 14.0 * episodes)  # only half of the improvement done by episode 50
    result = CLAIMS[1].check({"base": linear}, LOWER)
    assert result.holds is False and result.checks[1].statistic < 0.6


def test_claim1_too_short_is_not_evaluable():
    assert CLAIMS[1].check({"base": np.ones((5, 10))}, LOWER).holds is None


def test_claim2_direction_matters():
    flat = np.full(50, 1000.0)
    curves = {"base": _noisy(flat), "pts": _noisy(flat - 300), "ppr": _noisy(flat + 300)}
    assert CLAIMS[2].check(curves, LOWER).holds is True
    assert CLAIMS[2].check(curves, HIGHER).holds is False  # fewer steps is worse when higher is better


def test_claim3_ppr_dip():
    e = np.arange(1, 201)
    base = 2000 * np.exp(-e / 40.0) + 300
    ppr = np.where(e <= 20, 400.0, np.where(e <= 60, 2500.0, 300.0))
    both = np.where(e <= 20, 400.0, np.where(e <= 60, 900.0, 300.0))
    pts = np.where(e <= 10, base, 0.6 * base + 120)
    curves = {"base": _noisy(base), "ppr": _noisy(ppr), "pts": _noisy(pts), "pts+ppr": _noisy(both)}
    result = CLAIMS[3].check(curves, LOWER)
    assert [c.passed for c in result.checks] == [True] * 7 and result.holds is True
    curves["pts+ppr"] = _noisy(ppr)  # drops as much as PPR
    assert CLAIMS[3].check(curves, LOWER).holds is False


def test_claim3_no_jumpstart_is_equivalence_not_non_significance():
    # the 100-trial Mountain Car run: base's first 10 episodes all hit the 4000-step cap, PTS's average
    # 3997 (a 0.1% difference, Student's t p = 0.03): the old "not significantly different" rule failed
    # claim 3 on it; TOST against 5% of base's mean (200 steps) shows PTS starts like base.
    e = np.arange(1, 201)
    later = 2000 * np.exp(-e / 40.0) + 300
    base = np.where(e <= 10, 4000.0, _noisy(later, trials=100))
    pts_start = np.array([4000.0] * 95 + [3930.0] * 4 + [3980.0])
    pts = np.where(e <= 10, pts_start[:, None], _noisy(0.6 * later + 120, trials=100))
    ppr = _noisy(np.where(e <= 20, 400.0, np.where(e <= 60, 2500.0, 300.0)), trials=100)
    both = _noisy(np.where(e <= 20, 400.0, np.where(e <= 60, 900.0, 300.0)), trials=100)
    curves = {"base": base, "ppr": ppr, "pts": pts, "pts+ppr": both}
    result = CLAIMS[3].check(curves, LOWER)
    jump = result.checks[4]
    assert "no jumpstart" in jump.statement and "TOST, Welch" in jump.test and "3997 vs 4000" in jump.test
    se = pts_start.std(ddof=1) / 10.0  # pooled: sqrt(s^2 / 2 * 2 / 100); Welch's se, df 99 are PTS's alone
    assert jump.plain_p == pytest.approx(2 * scipy.stats.t.sf(3.0 / se, 198)) and 0.03 < jump.plain_p < 0.035
    assert jump.statistic == pytest.approx((-3.0 + 200.0) / se)  # the binding side: d > -margin
    assert jump.p == pytest.approx(scipy.stats.t.sf((-3.0 + 200.0) / se, 99)) and jump.passed is True
    assert result.checks[5].passed is True and result.holds is True
    tight = CLAIMS[3].check(curves, ClaimContext(higher_is_better=False, margin=0.0005))  # 2 steps < 3
    assert tight.checks[4].passed is False and tight.holds is False


def test_claim4_below_cap():
    ctx = ClaimContext(higher_is_better=True, episode_cap=1000)
    assert CLAIMS[4].check({"base": _noisy(np.full(100, 300.0))}, ctx).holds is True
    assert CLAIMS[4].check({"base": np.full((20, 100), 1000.0)}, ctx).holds is False


def test_claim6_catch_up_episode():
    e = np.arange(1, 1001)
    ppr = np.full(1000, 800.0)
    both = np.full(1000, 850.0)
    base = np.full(1000, 300.0)
    pts = np.where(e <= 600, 400.0, 850.0)
    curves = {"base": _noisy(base), "ppr": _noisy(ppr), "pts": _noisy(pts), "pts+ppr": _noisy(both)}
    result = CLAIMS[6].check(curves, HIGHER)
    assert result.checks[2].statistic == 601 and result.holds is True
    early = {**curves, "pts": _noisy(np.full(1000, 850.0))}
    assert CLAIMS[6].check(early, HIGHER).checks[2].passed is False  # matched from the start
    short = {m: c[:, :300] for m, c in curves.items()}
    assert CLAIMS[6].check(short, HIGHER).holds is None  # cannot see episode 600
    # equal means, but too noisy to show PTS within 5% of base's mean (15 steps): a non-significant
    # difference is not a match, so there is no catch-up episode
    noisy = {m: _noisy(np.full(1000, 800.0), trials=5, sd=400.0) for m in ("ppr", "pts", "pts+ppr")}
    catch_up = CLAIMS[6].check({**noisy, "base": _noisy(base)}, HIGHER).checks[2]
    assert np.isnan(catch_up.statistic) and catch_up.passed is False


def test_claim8_no_differences_among_transfer_methods():
    flat = np.full(100, 500.0)
    same = {"base": _noisy(flat), "ppr": _noisy(flat + 200), "pts": _noisy(flat + 200),
            "pts+ppr": _noisy(flat + 200)}
    assert CLAIMS[8].check(same, HIGHER).holds is True
    apart = {**same, "pts": _noisy(flat + 400)}
    assert CLAIMS[8].check(apart, HIGHER).holds is False


def test_claim9_pts_converges_best():
    e = np.arange(1, 301)
    curves = {"base": _noisy(np.full(300, 200.0)), "ppr": _noisy(np.where(e <= 20, 900.0, 600.0)),
              "pts+ppr": _noisy(np.where(e <= 20, 900.0, 650.0)), "pts": _noisy(np.where(e <= 20, 300.0, 1000.0))}
    assert CLAIMS[9].check(curves, HIGHER).holds is True
