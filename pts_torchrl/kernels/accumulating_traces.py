"""Accumulating eligibility traces for one trial, applied eagerly: the fused loop's trace interface for
``learner.traces: accumulating``.

A visit of ``(x, a)`` adds 1 to the trace of each active feature under ``a`` (``e(f, a) <- e(f, a) + 1``, the
other actions' traces at ``f`` untouched; Sutton & Barto 2018 eq. 12.5 for binary features, MushroomRL's
default), a step's update is ``w_k += c_k e`` (``c = alpha delta`` or ``beta delta_phi``), then ``e <- 0`` at a
cut (Watkins 1989, an episode end) or ``e <- gamma lambda e`` with every (feature, action) trace under the
threshold dropped: the rule of the dense replacing traces (``e[e < threshold] = 0``), per trace value.

Unlike replacing traces a feature may hold one live trace per action, and a trace visited often lives longer
than ``L`` steps, so the updates are not deferred (:mod:`pts_torchrl.kernels.traces`): per trial a list of the
live ``(feature, action, e)`` entries, compacted in ``[0, live)``, with a chain per feature (``head[f]``, then
``link``) to find ``(f, a)`` in at most ``A`` steps. :func:`end` writes the step's update into the tables and
decays every live entry: per-step work O(live entries), at most ``n_active L_max`` (``accumulating_length``),
independent of the table size. Reads are plain sums of the tables, plus the step's appended coefficient times
the trace when ``now_k = now + 1`` (F reads Phi with the step's update pending, as on the lazy traces); between
steps nothing is pending, so :func:`materialize_kernel` has nothing to add. The functions have the names and
signatures of :mod:`pts_torchrl.kernels.traces` (K tables share the visits, ``w2`` touched when ``K = 2``), so
the fused loop can take either structure.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.facts.traces import accumulating_length
from pts_torchrl.kernels._jit import inlined_leaf, leaf
from pts_torchrl.kernels._numba_cache import CACHE

NOW, LIVE = 0, 1  # the two entries of ``clock``


class AccumulatingTraces(NamedTuple):
    """Accumulating traces of B trials, or one trial's views of them (the trial axis dropped)."""

    clock: np.ndarray  # [B, 2] int64: now (the step being taken), live (entries in use)
    coef: np.ndarray  # [B, K] float64: table k's coefficient of step now, written into w_k by end
    feature: np.ndarray  # [B, C] int32: entry j's feature
    action: np.ndarray  # [B, C] int8: its action
    trace: np.ndarray  # [B, C] float64: its trace e(feature, action)
    link: np.ndarray  # [B, C] int32: the next entry of the same feature, -1 none
    head: np.ndarray  # [B, F] int32: the feature's first entry, -1 none
    decay: np.ndarray  # [2] float64: gamma lambda, threshold (shared by the trials)


def allocate_accumulating_traces(batch: int, n_features: int, n_active: int, gamma_lambda: float, threshold: float,
                                 n_tables: int = 1) -> AccumulatingTraces:
    """Empty traces of ``batch`` trials for ``n_tables`` tables: clock 0, no entry; room for the ``n_active
    L_max`` entries a trial can hold (:func:`~pts_torchrl.facts.traces.accumulating_length`)."""
    capacity = n_active * accumulating_length(gamma_lambda, threshold)
    return AccumulatingTraces(
        np.zeros((batch, 2), np.int64), np.zeros((batch, n_tables)), np.zeros((batch, capacity), np.int32),
        np.zeros((batch, capacity), np.int8), np.zeros((batch, capacity)), np.full((batch, capacity), -1, np.int32),
        np.full((batch, n_features), -1, np.int32), np.array([gamma_lambda, threshold]))


def check_accumulating_traces(name: str, tr: AccumulatingTraces, batch: int, n_features: int, n_active: int,
                              gamma_lambda: float, threshold: float, n_tables: int) -> None:
    """``tr`` has :func:`allocate_accumulating_traces`' layout for this configuration and its counts in range."""
    capacity = n_active * accumulating_length(gamma_lambda, threshold)
    layout = (((batch, 2), np.int64), ((batch, n_tables), np.float64), ((batch, capacity), np.int32),
              ((batch, capacity), np.int8), ((batch, capacity), np.float64), ((batch, capacity), np.int32),
              ((batch, n_features), np.int32), ((2,), np.float64))
    for field, arr, (shape, dtype) in zip(tr._fields, tr, layout):
        if arr.shape != shape or arr.dtype != dtype or not arr.flags.c_contiguous:
            raise ValueError(f"{name}.{field} must be C-contiguous {np.dtype(dtype)} {shape}, got {arr.dtype} "
                             f"{arr.shape}")
    if tr.decay[0] != gamma_lambda or tr.decay[1] != threshold:
        raise ValueError(f"{name}.decay must be (gamma lambda, threshold) of this learner")
    live = tr.clock[:, LIVE]
    if (tr.clock[:, NOW] < 0).any() or (live < 0).any() or (live > capacity).any():
        raise ValueError(f"{name}.clock must hold a step >= 0 and a live count in [0, {capacity}]")


@nb.njit(cache=CACHE)
def trial_traces(tr, b):
    """Trial ``b``'s views of the traces of B trials."""
    return AccumulatingTraces(tr.clock[b], tr.coef[b], tr.feature[b], tr.action[b], tr.trace[b], tr.link[b],
                              tr.head[b], tr.decay)


@inlined_leaf
def find(tr, f, a):
    """The entry of ``(f, a)``, -1 none."""
    j = tr.head[f]
    while j >= 0 and tr.action[j] != a:
        j = tr.link[j]
    return j


@inlined_leaf
def repoint(tr, j, to):
    """The pointer to entry ``j`` in its feature's chain now points to ``to``."""
    f = tr.feature[j]
    if tr.head[f] == j:
        tr.head[f] = to
        return
    p = tr.head[f]
    while tr.link[p] != j:
        p = tr.link[p]
    tr.link[p] = to


@inlined_leaf
def term(tr, w, k, f, a, pending):
    """``w[a, f]``, plus ``c_k e(f, a)`` with the step's coefficient ``pending``: the value :func:`end` writes."""
    if pending:
        j = find(tr, f, a)
        if j >= 0:
            return w[a, f] + tr.coef[k] * tr.trace[j]
    return w[a, f]


@leaf
def values(tr, w, k, x, now_k, out):
    """``out[b] = sum_i term(x_i, b)`` left to right from 0 (:func:`term`; ``now_k = now + 1``: the step's update
    pending)."""
    pending = now_k > tr.clock[NOW]
    for b in range(out.shape[0]):
        out[b] = 0.0
    for i in range(x.shape[0]):
        for b in range(out.shape[0]):
            out[b] += term(tr, w, k, x[i], b, pending)


@leaf
def value(tr, w, k, x, a, now_k):
    """``sum_i term(x_i, a)``, the terms of :func:`values`."""
    pending = now_k > tr.clock[NOW]
    acc = 0.0
    for i in range(x.shape[0]):
        acc += term(tr, w, k, x[i], a, pending)
    return acc


@inlined_leaf
def begin(tr):
    """Start step ``now``: no coefficient appended yet."""
    for k in range(tr.coef.shape[0]):
        tr.coef[k] = 0.0


@leaf
def visit(tr, w, w2, x, a):
    """Accumulating traces at ``(x, a)``: ``e(f, a) += 1`` per active feature (distinct), a new entry of 1 where
    ``(f, a)`` has none. Nothing is pending, so the tables ``w, w2`` are not touched."""
    for i in range(x.shape[0]):
        f = x[i]
        j = find(tr, f, a)
        if j >= 0:
            tr.trace[j] = tr.trace[j] + 1.0
        else:
            j = tr.clock[LIVE]
            tr.clock[LIVE] = j + 1
            tr.feature[j], tr.action[j], tr.trace[j] = f, a, 1.0
            tr.link[j] = tr.head[f]
            tr.head[f] = j


@inlined_leaf
def append(tr, k, c):
    """Table ``k``'s coefficient of step ``now``."""
    tr.coef[k] = c


@leaf
def end(tr, w, w2, cut):
    """End step ``now``: ``w_k[a, f] += c_k e`` for every live entry (``w2`` when ``K = 2``); then ``e <- 0`` on a
    ``cut``, else ``e <- gamma lambda e`` with the entries under the threshold dropped (the last entry fills the
    hole); ``now += 1``."""
    n = tr.clock[LIVE]
    for j in range(n):
        f, a = tr.feature[j], tr.action[j]
        w[a, f] = w[a, f] + tr.coef[0] * tr.trace[j]
        if tr.coef.shape[0] == 2:
            w2[a, f] = w2[a, f] + tr.coef[1] * tr.trace[j]
    if cut:
        for j in range(n):
            tr.head[tr.feature[j]] = -1
        n = 0
    j = 0
    while j < n:
        e = tr.trace[j] * tr.decay[0]
        if not e < tr.decay[1]:
            tr.trace[j] = e
            j += 1
            continue
        repoint(tr, j, tr.link[j])
        n -= 1
        if j < n:  # entry n moves to j and is decayed there next
            repoint(tr, n, j)
            tr.feature[j], tr.action[j], tr.trace[j], tr.link[j] = tr.feature[n], tr.action[n], tr.trace[n], tr.link[n]
    tr.clock[LIVE] = n
    tr.clock[NOW] += 1


@nb.njit(cache=CACHE)
def materialize_kernel(tr, w, w2):
    """The exact tables of every trial: ``w`` and ``w2`` as they are (the updates are written at each step's
    :func:`end`, so between steps nothing is pending); the fused loop's interface of
    :func:`pts_torchrl.kernels.traces.materialize_kernel`."""
