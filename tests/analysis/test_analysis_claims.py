"""The claim checks on fabricated curves where the claim clearly holds or clearly fails."""
from __future__ import annotations

import numpy as np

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
