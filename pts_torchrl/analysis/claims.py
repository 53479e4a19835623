"""The paper's nine claims (SPEC 4) as explicit checks over per-trial curves.

Each claim is a conjunction of *checks*. A check is a Student's t-test (two-sided, equal
variance, at ``alpha`` = 0.05) between per-trial window values, or a stated threshold on a
descriptive number. "Better" is oriented per family: fewer steps (Mountain Car), more steps
balanced (Cart Pole), more points (Mario). A check passes when the test is significant *in the
stated direction*. A sameness check ("no jumpstart", "starts like", "no differences") is an
equivalence test, never a non-significant difference (which flips with the number of trials): two
one-sided Welch t-tests (TOST) that the means differ by less than ``margin`` (5%) of the base
learner's mean in the same window, passing when p < alpha, with the plain Student's t p kept beside
it; claim 6's "matches" is the one-sided half (PTS not worse by the margin). A claim holds when all
of its checks pass, fails when one fails, and is *not evaluable* (``None``) when a check needs more
episodes than the run has. Windows of per-trial means:

- ``first w``: episodes 1..w with w = 10 (jumpstart); ``area``: all episodes; ``last 10%``.
- Claims 1, 4, 7 (source curves of E episodes, w = E // 10): first = 1..w, middle = E/2-w+1..E/2
  (41-50 for E = 100), last = E-w+1..E (91-100).

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> curves = {"base": 1000 + rng.normal(0, 5, (10, 50)), "pts": 500 + rng.normal(0, 5, (10, 50)),
    ...           "ppr": 2000 + rng.normal(0, 5, (10, 50))}
    >>> CLAIMS[2].check(curves, ClaimContext(higher_is_better=False)).holds
    True
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from pts_torchrl.analysis.figures import Family
from pts_torchrl.analysis.results import Phase
from pts_torchrl.analysis.stats import EQUIVALENCE_MARGIN, TTest, episode_mean, non_inferiority, one_sample_t, \
    student_t, tost, window_values

__all__ = ["CLAIMS", "Check", "Claim", "ClaimContext", "ClaimResult"]

Curves = Mapping[str, np.ndarray]
_NAMES = {"base": "base", "ppr": "PPR", "pts": "PTS", "pts+ppr": "PTS+PPR"}


@dataclass(frozen=True)
class ClaimContext:
    """What a check needs beyond the curves.

    Attributes:
        higher_is_better: direction of the metric (False for Mountain Car steps).
        alpha: significance level.
        episode_cap: the phase's ``max_episode_steps`` (claim 4: the optimum is the cap).
        margin: a sameness check's margin, as a fraction of base's mean in the same window.
    """

    higher_is_better: bool
    alpha: float = 0.05
    episode_cap: int | None = None
    margin: float = EQUIVALENCE_MARGIN


@dataclass(frozen=True)
class Check:
    """One verified statement: its test, statistic, p-value (NaN if no test) and verdict.

    ``plain_p`` is a sameness check's plain Student's t p, kept beside its equivalence p (else NaN).
    """

    statement: str
    test: str
    statistic: float
    p: float
    passed: bool | None
    plain_p: float = math.nan


@dataclass(frozen=True)
class ClaimResult:
    """The verdict of a claim (None: not evaluable with this run) and its checks."""

    holds: bool | None
    checks: tuple[Check, ...]


@dataclass(frozen=True)
class Claim:
    """A claim of the paper, where its data lives, and its check function."""

    number: int
    family: Family
    phase: Phase
    source_episodes: int
    methods: tuple[str, ...]
    statement: str
    operationalisation: str
    check: Callable[[Curves, ClaimContext], ClaimResult]


def _verdict(checks: list[Check]) -> ClaimResult:
    passed = [c.passed for c in checks]
    holds = False if False in passed else (None if None in passed else True)
    return ClaimResult(holds, tuple(checks))


def _score(values: np.ndarray, ctx: ClaimContext) -> np.ndarray:
    return values if ctx.higher_is_better else -values


def _t_text(r: TTest) -> str:
    return f"Student's t (df {r.df}): mean {r.mean_a:.4g} vs {r.mean_b:.4g}"


def _better(ctx: ClaimContext, what: str, a: np.ndarray, b: np.ndarray, name_a: str, name_b: str) -> Check:
    """``a`` significantly better than ``b`` (per-trial window values)."""
    r = student_t(a, b)
    better = float(_score(np.array([r.mean_a - r.mean_b]), ctx)[0]) > 0
    return Check(f"{what}: {name_a} better than {name_b}", _t_text(r), r.t, r.p, bool(r.p < ctx.alpha and better))


def _margin(ctx: ClaimContext, base: np.ndarray) -> float:
    return ctx.margin * abs(float(np.mean(base)))


def _equivalent(ctx: ClaimContext, what: str, a: np.ndarray, b: np.ndarray, base: np.ndarray, name_a: str,
                name_b: str) -> Check:
    """``a`` equivalent to ``b``: TOST (Welch) within ``ctx.margin`` of base's mean; plain t beside it."""
    e, r = tost(a, b, _margin(ctx, base)), student_t(a, b)
    statement = f"{what}: {name_a} equivalent to {name_b} (margin {ctx.margin:.3g} x base's mean = {e.margin:.4g})"
    test = f"TOST, Welch (df {e.df:.1f}): mean {e.mean_a:.4g} vs {e.mean_b:.4g}"
    return Check(statement, test, e.t, e.p, bool(e.p < ctx.alpha), r.p)


def _w(curves: Curves, method: str, window: str) -> np.ndarray:
    return window_values(curves[method], window)  # type: ignore[arg-type]


def _worst_block(values: np.ndarray, ctx: ClaimContext, block: int = 10) -> tuple[int, np.ndarray]:
    """First episode of the worst ``block``-episode block after the first (by the trial mean)."""
    n_blocks = values.shape[1] // block
    means = [float(values[:, i * block:(i + 1) * block].mean()) for i in range(1, n_blocks)]
    i = 1 + int(np.argmin(_score(np.array(means), ctx)))
    return i * block + 1, episode_mean(values, i * block + 1, (i + 1) * block)


def _converged_by_half(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    """Claims 1 and 7: at least 90% of the improvement is done by mid-run, and it is significant."""
    values = curves["base"]
    n = values.shape[1]
    if n < 20:
        return _verdict([Check("needs at least 20 source episodes", "-", math.nan, math.nan, None)])
    w = n // 10
    first, mid, last = episode_mean(values, 1, w), episode_mean(values, n // 2 - w + 1, n // 2), \
        episode_mean(values, n - w + 1, n)
    span = f"episodes {n // 2 - w + 1}-{n // 2}"
    total = float(_score(np.array([last.mean() - first.mean()]), ctx)[0])
    done = float(_score(np.array([mid.mean() - first.mean()]), ctx)[0])
    fraction = done / total if total > 0 else math.nan
    return _verdict([
        _better(ctx, f"{span} vs episodes 1-{w}", mid, first, span, f"episodes 1-{w}"),
        Check(f"share of the improvement from episodes 1-{w} to {n - w + 1}-{n} reached by {span} >= 0.9",
              "fraction of mean improvement", fraction, math.nan, bool(fraction >= 0.9)),
    ])


def _claim2(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    return _verdict([_better(ctx, "area", _w(curves, "pts", "area"), _w(curves, "base", "area"), "PTS", "base"),
                     _better(ctx, "area", _w(curves, "base", "area"), _w(curves, "ppr", "area"), "base", "PPR")])


def _claim3(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    if curves["ppr"].shape[1] < 20:
        return _verdict([Check("needs at least 20 target episodes", "-", math.nan, math.nan, None)])
    first = {m: _w(curves, m, "first10") for m in curves}
    checks = [_better(ctx, "first 10", first["ppr"], first["base"], "PPR", "base")]
    start, worst = _worst_block(curves["ppr"], ctx)
    block = f"episodes {start}-{start + 9} (PPR's worst block)"
    checks.append(_better(ctx, f"PPR degrades: first 10 vs {block}", first["ppr"], worst, "first 10", "worst"))
    checks.append(_better(ctx, f"PPR then improves: last 10% vs {block}", _w(curves, "ppr", "last10pct"),
                          worst, "last 10%", "worst"))
    checks.append(_better(ctx, "area", _w(curves, "pts", "area"), _w(curves, "base", "area"), "PTS", "base"))
    checks.append(_equivalent(ctx, "first 10 (no jumpstart)", first["pts"], first["base"], first["base"], "PTS",
                              "base"))
    checks.append(_equivalent(ctx, "first 10", first["pts+ppr"], first["ppr"], first["base"], "PTS+PPR", "PPR"))
    drops = {m: _score(first[m] - _worst_block(curves[m], ctx)[1], ctx) for m in ("ppr", "pts+ppr")}
    r = student_t(drops["pts+ppr"], drops["ppr"])
    checks.append(Check("drop from first 10 to own worst 10-episode block: PTS+PPR smaller than PPR",
                        _t_text(r), r.t, r.p, bool(r.p < ctx.alpha and r.mean_a < r.mean_b)))
    return _verdict(checks)


def _claim4(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    values = curves["base"]
    n = values.shape[1]
    w = max(1, n // 10)
    if ctx.episode_cap is None:
        return _verdict([Check("needs the episode cap", "-", math.nan, math.nan, None)])
    r = one_sample_t(episode_mean(values, n - w + 1, n), float(ctx.episode_cap))
    return _verdict([Check(f"episodes {n - w + 1}-{n} significantly below the {ctx.episode_cap}-step optimum",
                           f"one-sample t (df {r.df}): mean {r.mean_a:.4g} vs {r.mean_b:.4g}", r.t, r.p,
                           bool(r.p < ctx.alpha and r.mean_a < r.mean_b))])


def _claim5(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    area = {m: _w(curves, m, "area") for m in curves}
    return _verdict([
        _better(ctx, "first 10", _w(curves, "ppr", "first10"), _w(curves, "base", "first10"), "PPR", "base"),
        _better(ctx, "area", area["pts"], area["ppr"], "PTS", "PPR"),
        _better(ctx, "area", area["pts"], area["base"], "PTS", "base"),
    ])


def _catch_up_episode(curves: Curves, ctx: ClaimContext, block: int = 50) -> int | None:
    """First episode of the earliest 50-episode block from which PTS matches PPR and PTS+PPR in every
    later block: not worse than either by ``ctx.margin`` of base's block mean (one-sided Welch t,
    :func:`non_inferiority`, p < alpha). None if even the last block fails."""
    n_blocks = curves["pts"].shape[1] // block
    start = None
    for i in reversed(range(n_blocks)):
        span = (i * block + 1, (i + 1) * block)
        pts = _score(episode_mean(curves["pts"], *span), ctx)
        margin = _margin(ctx, episode_mean(curves["base"], *span))
        matched = all(non_inferiority(pts, _score(episode_mean(curves[m], *span), ctx), margin).p < ctx.alpha
                      for m in ("ppr", "pts+ppr"))
        if not matched:
            break
        start = span[0]
    return start


def _claim6(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    first = {m: _w(curves, m, "first10") for m in curves}
    area = {m: _w(curves, m, "area") for m in curves}
    checks = [_better(ctx, "first 10", first["ppr"], first["base"], "PPR", "base"),
              _better(ctx, "first 10", first["ppr"], first["pts"], "PPR", "PTS")]
    n = curves["pts"].shape[1]
    k = _catch_up_episode(curves, ctx)
    if k is not None and k < 400:
        passed: bool | None = False
    elif n < 800:
        passed = None
    else:
        passed = k is not None and k <= 800
    checks.append(Check(f"PTS first matches PPR and PTS+PPR (in every later 50-episode block not worse than either "
                        f"by {ctx.margin:.3g} x base's block mean) between episodes 400 and 800",
                        "episode of catch-up (one-sided Welch t per block)",
                        math.nan if k is None else float(k), math.nan, passed))
    scores = {m: float(_score(area[m], ctx).mean()) for m in area}
    best = max(scores, key=scores.get)
    checks.append(Check("area: PTS+PPR has the best mean of all methods", f"best: {_NAMES[best]}",
                        float(area["pts+ppr"].mean()), math.nan, best == "pts+ppr"))
    checks.append(_better(ctx, "area", area["pts+ppr"], area["base"], "PTS+PPR", "base"))
    return _verdict(checks)


def _claim8(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    area = {m: _w(curves, m, "area") for m in curves}
    transfer = ("ppr", "pts", "pts+ppr")
    checks = [_better(ctx, "area", area[m], area["base"], _NAMES[m], "base") for m in transfer]
    checks += [_equivalent(ctx, "area", area[a], area[b], area["base"], _NAMES[a], _NAMES[b])
               for a, b in itertools.combinations(transfer, 2)]
    return _verdict(checks)


def _claim9(curves: Curves, ctx: ClaimContext) -> ClaimResult:
    last = {m: _w(curves, m, "last10pct") for m in curves}
    checks = [_better(ctx, "first 10", _w(curves, "ppr", "first10"), _w(curves, "pts", "first10"), "PPR", "PTS")]
    checks += [_better(ctx, "last 10%", last["pts"], last[m], "PTS", _NAMES[m]) for m in ("base", "ppr", "pts+ppr")]
    return _verdict(checks)


_ALL = ("base", "ppr", "pts", "pts+ppr")
_CONVERGED = ("converged by mid-run: the per-trial mean of the middle window (episodes 41-50 of 100) is "
              "significantly better than the first 10% (Student's t), and at least 90% of the mean "
              "improvement from the first 10% to the last 10% (91-100) is reached by then")
CLAIMS: dict[int, Claim] = {c.number: c for c in (
    Claim(1, "mountain_car", "source", 0, ("base",),
          "Base Q(lambda) on MC2D converges after about 50 episodes.", _CONVERGED, _converged_by_half),
    Claim(2, "mountain_car", "target", 25, ("base", "ppr", "pts"),
          "MC3D after 25 source episodes: PTS learns faster than base; PPR does worse than base.",
          "area (mean steps over all episodes): PTS significantly below base, and PPR significantly above base",
          _claim2),
    Claim(3, "mountain_car", "target", 100, _ALL,
          "MC3D after 100 source episodes: PPR jumps ahead at first, then degrades before improving; PTS is "
          "consistently better than base without a jumpstart; PTS+PPR starts like PPR and drops less.",
          "PPR first 10 episodes better than base; PPR's first 10 better than its worst later 10-episode block "
          "(chosen on the trial mean), and its last 10% better than that block; PTS area better than base and "
          "PTS first 10 equivalent to base's (TOST, Welch, margin 5% by default of base's first-10 mean); "
          "PTS+PPR first 10 equivalent to PPR's (same test and margin); the per-trial drop (first 10 minus own "
          "worst block) significantly smaller for PTS+PPR than for PPR",
          _claim3),
    Claim(4, "cart_pole", "source", 0, ("base",),
          "Base Q(lambda) on standard Cart Pole has not converged within 100 episodes.",
          "the per-trial mean steps balanced over the last 10% of episodes is significantly below the "
          "episode cap, the optimum (one-sample Student's t)", _claim4),
    Claim(5, "cart_pole", "target", 25, ("base", "ppr", "pts"),
          "Heavy CP after 25 source episodes: PPR jumps ahead; PTS benefits much more overall.",
          "PPR first 10 better than base; PTS area better than PPR and better than base", _claim5),
    Claim(6, "cart_pole", "target", 100, _ALL,
          "Heavy CP after 100 source episodes: PPR is best early; PTS matches PPR and PTS+PPR only after about "
          "600 episodes; PTS+PPR is the best overall.",
          "PPR first 10 better than base and than PTS; over 50-episode blocks, the block from which PTS is "
          "in every later block not worse than PPR or PTS+PPR by the margin (5% by default) of base's block mean "
          "(one-sided Welch t) starts between episodes 400 and 800 (needs >= 800 episodes); PTS+PPR has the best "
          "mean area and is significantly better than base", _claim6),
    Claim(7, "mario", "source", 0, ("base",),
          "Base Q(lambda) on Mario without enemies converges after about 50 episodes.", _CONVERGED,
          _converged_by_half),
    Claim(8, "mario", "target", 10, _ALL,
          "Mario after 10 source episodes: PPR, PTS and PTS+PPR all beat base, without significant "
          "differences among them.",
          "area (mean points over all episodes) of PPR, PTS and PTS+PPR each significantly above base; every "
          "pair among the three equivalent (TOST, Welch, margin: 5% by default of base's area)", _claim8),
    Claim(9, "mario", "target", 100, _ALL,
          "Mario after 100 source episodes: PPR has a much larger jumpstart; PTS catches up and converges to "
          "significantly better policies than base, PPR and PTS+PPR.",
          "PPR first 10 significantly better than PTS; PTS last 10% significantly better than base, PPR and "
          "PTS+PPR", _claim9),
)}
"""Claim number -> claim, for Figs. 1-9."""
