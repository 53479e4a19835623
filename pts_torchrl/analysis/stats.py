"""Statistics over per-trial learning curves: windows, Student's t-tests, confidence bands (SPEC 4).

Curves are ``[trials, episodes]`` arrays. A *window* reduces each trial's curve to one number:
``first10`` (mean of the first 10 episodes: jumpstart), ``area`` (mean over all episodes: the
area under the curve divided by its length) and ``last10pct`` (mean of the last 10% of
episodes, at least one: asymptotic performance). Methods are compared with two-sided Student's
t-tests with equal variances (``scipy.stats.ttest_ind``), the paper's test at p = 0.05. Sameness is
shown, not assumed from a non-significant difference: :func:`tost` is Schuirmann's two one-sided
Welch t-tests against a margin, by default :data:`EQUIVALENCE_MARGIN` (5%) of the base learner's
mean in the same window.

Example:
    >>> import numpy as np
    >>> a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    >>> round(student_t(a, b).t, 4), student_t(a, b).df
    (-3.6742, 4)
"""
from __future__ import annotations

import csv
import io
import itertools
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.stats

from pts_torchrl._atomic import write_atomic
from pts_torchrl.analysis.results import EpisodeTable, Metric

__all__ = ["EQUIVALENCE_MARGIN", "STATS_COLUMNS", "WINDOWS", "Equivalence", "StatRow", "TTest", "Window",
           "confidence_band", "episode_mean", "non_inferiority", "one_sample_t", "pairwise_stats", "student_t",
           "tost", "window_values", "write_stats"]

Window = Literal["first10", "area", "last10pct"]
WINDOWS: tuple[Window, ...] = ("first10", "area", "last10pct")
EQUIVALENCE_MARGIN = 0.05
"""Equivalence margin as a fraction of the base learner's mean (the same window): 5% of base."""


def episode_mean(curves: np.ndarray, first: int, last: int) -> np.ndarray:
    """Per-trial mean over episodes ``first..last`` (1-based, inclusive)."""
    if not 1 <= first <= last <= curves.shape[1]:
        raise ValueError(f"episodes {first}..{last} outside 1..{curves.shape[1]}")
    return curves[:, first - 1:last].mean(axis=1)


def window_values(curves: np.ndarray, window: Window) -> np.ndarray:
    """Per-trial value of ``window`` for ``[trials, episodes]`` curves."""
    n = curves.shape[1]
    if window == "first10":
        return episode_mean(curves, 1, min(10, n))
    if window == "area":
        return curves.mean(axis=1)
    if window == "last10pct":
        return episode_mean(curves, n - max(1, math.ceil(0.1 * n)) + 1, n)
    raise ValueError(f"unknown window {window!r}; allowed: {', '.join(WINDOWS)}")


@dataclass(frozen=True)
class TTest:
    """A t-test's sample means, statistic, two-sided p-value and degrees of freedom."""

    mean_a: float
    mean_b: float
    t: float
    p: float
    df: int


def student_t(a: np.ndarray, b: np.ndarray) -> TTest:
    """Two-sided two-sample Student's t-test with pooled variance (df = n_a + n_b - 2).

    Two constant samples (zero pooled variance) give t = 0, p = 1 when their means are equal and
    t = +-inf, p = 0 otherwise; fewer than 3 values in all give NaN.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    df = len(a) + len(b) - 2
    mean_a, mean_b = float(a.mean()), float(b.mean())
    if df < 1 or min(len(a), len(b)) < 1:
        return TTest(mean_a, mean_b, math.nan, math.nan, max(df, 0))
    if a.var() == 0.0 and b.var() == 0.0:
        if mean_a == mean_b:
            return TTest(mean_a, mean_b, 0.0, 1.0, df)
        return TTest(mean_a, mean_b, math.copysign(math.inf, mean_a - mean_b), 0.0, df)
    with warnings.catch_warnings():  # scipy warns of "precision loss" when one sample is constant
        warnings.simplefilter("ignore", RuntimeWarning)
        result = scipy.stats.ttest_ind(a, b, equal_var=True)
    return TTest(mean_a, mean_b, float(result.statistic), float(result.pvalue), df)


def one_sample_t(a: np.ndarray, popmean: float) -> TTest:
    """Two-sided one-sample t-test of mean(a) = popmean (df = n - 1); ``mean_b`` is ``popmean``.

    A constant sample gives t = 0, p = 1 if it equals popmean, else t = +-inf, p = 0.
    """
    a = np.asarray(a, dtype=np.float64)
    mean_a, df = float(a.mean()), len(a) - 1
    if df < 1:
        return TTest(mean_a, popmean, math.nan, math.nan, 0)
    if a.var() == 0.0:
        if mean_a == popmean:
            return TTest(mean_a, popmean, 0.0, 1.0, df)
        return TTest(mean_a, popmean, math.copysign(math.inf, mean_a - popmean), 0.0, df)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = scipy.stats.ttest_1samp(a, popmean)
    return TTest(mean_a, popmean, float(result.statistic), float(result.pvalue), df)


@dataclass(frozen=True)
class Equivalence:
    """A one-sided Welch test or a TOST: the means, the absolute margin, the binding t, its p and df."""

    mean_a: float
    mean_b: float
    margin: float
    t: float
    p: float
    df: float


def non_inferiority(a: np.ndarray, b: np.ndarray, margin: float) -> Equivalence:
    """One-sided Welch t-test that ``a`` is not below ``b`` by ``margin`` or more.

    With ``d = mean_a - mean_b``, ``se = sqrt(s_a^2 / n_a + s_b^2 / n_b)`` and the Welch-Satterthwaite
    df, H0: ``d <= -margin`` against H1: ``d > -margin``; ``t = (d + margin) / se``, ``p = P(T_df >= t)``.
    Two constant samples give p = 0 when ``d > -margin``, else p = 1; fewer than 2 values in a sample
    give NaN.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    mean_a, mean_b = float(a.mean()), float(b.mean())
    if min(len(a), len(b)) < 2 or not margin >= 0.0:
        return Equivalence(mean_a, mean_b, margin, math.nan, math.nan, math.nan)
    shift = mean_a - mean_b + margin
    va, vb = float(a.var(ddof=1)) / len(a), float(b.var(ddof=1)) / len(b)
    if va + vb == 0.0:
        df = float(len(a) + len(b) - 2)
        return Equivalence(mean_a, mean_b, margin, math.copysign(math.inf, shift), 0.0 if shift > 0 else 1.0, df)
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    t = shift / math.sqrt(va + vb)
    return Equivalence(mean_a, mean_b, margin, t, float(scipy.stats.t.sf(t, df)), df)


def tost(a: np.ndarray, b: np.ndarray, margin: float) -> Equivalence:
    """Two one-sided Welch t-tests (Schuirmann 1987) that ``|mean_a - mean_b| < margin``.

    H0: ``|d| >= margin``; ``p = max(p_low, p_high)`` of :func:`non_inferiority` in both directions
    (``t_low = (d + margin) / se``, ``t_high = (d - margin) / se``); ``t`` is the binding one.
    Equivalent at level alpha when ``p < alpha``.
    """
    low, high = non_inferiority(a, b, margin), non_inferiority(b, a, margin)
    if not high.p > low.p:
        return low
    return Equivalence(low.mean_a, low.mean_b, margin, -high.t, high.p, high.df)


def confidence_band(curves: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-episode mean and the ``level`` t-interval: mean +- t_{(1+level)/2, n-1} sd / sqrt(n).

    Returns ``(mean, low, high)``, each of shape ``[episodes]``; one trial gives a zero-width band.
    """
    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    mean = curves.mean(axis=0)
    if n < 2:
        return mean, mean.copy(), mean.copy()
    half = scipy.stats.t.ppf(0.5 + level / 2.0, n - 1) * curves.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


@dataclass(frozen=True)
class StatRow:
    """One pairwise comparison, a row of ``stats.csv``."""

    experiment: str
    source_episodes: int
    window: Window
    method_a: str
    method_b: str
    mean_a: float
    mean_b: float
    t: float
    p: float
    df: int
    margin: float
    p_equivalence: float


STATS_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(StatRow))


def pairwise_stats(table: EpisodeTable, experiment: str, methods: Sequence[str], metric: Metric,
                   *, margin: float = EQUIVALENCE_MARGIN, allow_incomplete: bool = False) -> list[StatRow]:
    """Every window and every pair of ``methods`` (in the given order) at every transfer point.

    Each row has Student's t and the :func:`tost` p against ``margin`` times base's mean in that
    window (NaN without a ``base`` method).
    """
    rows: list[StatRow] = []
    points = sorted({k for e, phase, k, _ in table.groups() if e == experiment and phase == "target"})
    for k in points:
        present = {m for e, phase, kk, m in table.groups() if e == experiment and phase == "target" and kk == k}
        curves = {m: table.curves("target", m, k, metric, experiment=experiment,
                                  allow_incomplete=allow_incomplete) for m in methods if m in present}
        for window in WINDOWS:
            values = {m: window_values(c, window) for m, c in curves.items()}
            delta = margin * abs(float(values["base"].mean())) if "base" in values else math.nan
            for a, b in itertools.combinations(values, 2):
                r = student_t(values[a], values[b])
                e = tost(values[a], values[b], delta)
                rows.append(StatRow(experiment, k, window, a, b, r.mean_a, r.mean_b, r.t, r.p, r.df, delta, e.p))
    return rows


def write_stats(path: str | Path, rows: Iterable[StatRow]) -> Path:
    """Write ``stats.csv`` with header :data:`STATS_COLUMNS`."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(STATS_COLUMNS)
    for row in rows:
        writer.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in astuple(row)])
    return write_atomic(path, text.getvalue())
