"""Lazily applied replacing eligibility traces for one trial (Singh & Sutton 1996).

The algorithm: docs/architecture.md, "Sparse traces"; its scalar reference, which this file follows operation
for operation: tests/lazy_reference.py.

With replacing traces a feature ``f`` has at most one live (action, visit time) pair ``(vis_a[f], vis_t[f])``.
A visit at step ``t_f`` receives, at steps ``u = t_f .. end``, the update ``c(u) gl^(u - t_f)`` (``c = alpha
delta`` or ``beta delta_phi``, ``gl = gamma lambda``), ``end = min(t_f + L - 1, first cut >= t_f, now - 1)``
with ``L = trace_length(gl, threshold)``. Instead of touching every live trace per step, each table ``k``
keeps the block prefix sums ``P_k(t) = sum_{u = block start}^{t} c_k(u) gl^(u - block start)`` over blocks of
``Lb = ceil(L / 2)`` steps, so a visit's pending update is read in O(1) (:func:`pending`). A visit's update is
written into ``w`` once: when its feature is visited again (:func:`visit`) or when its window has closed
(:func:`end`). Reads add the pending update of the live action (:func:`values`, :func:`value`).

Per-step work: O(active features x actions), independent of ``L`` and the table size. Layout (the float
operations and their order are the spec's; the storage is this engine's): the step rings have ``R``
entries, ``R`` the power of two ``>= L + 1`` (``x % R`` is a mask); the visit ring has the same ``R`` slots and
a slot is cleared when its step's visits expire. One trial's traces are a :class:`LazyTraces` of per-trial
views (:func:`trial_traces`); ``K = sums.shape[0]`` tables share the visits (SARSA(lambda) + dynamic PTS:
``k = 0`` Q, ``k = 1`` Phi), so the update functions take two tables ``w, w2`` and touch ``w2`` when ``K = 2``.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels._jit import inlined_leaf, leaf

NOW, N_CUTS = 0, 1  # the two entries of ``clock``


class LazyTraces(NamedTuple):
    """Lazily applied traces of B trials, or one trial's views of them (the trial axis dropped)."""

    clock: np.ndarray  # [B, 2] int64: now (the step being taken), n_cuts (cuts recorded)
    sums: np.ndarray  # [B, K, R] float64: P_k(t) at t % R
    cuts_before: np.ndarray  # [B, R] int64: cuts recorded before step t, at t % R
    cut_time: np.ndarray  # [B, R] int64: the step of cut j, at j % R
    vis_t: np.ndarray  # [B, F] int32: visit time of the feature's live visit, -1 none
    vis_a: np.ndarray  # [B, F] int8: its action
    ring: np.ndarray  # [B, R, n_active] int32: the features visited at step t, at t % R; -1 empty
    powers: np.ndarray  # [L] float64: gl^j by repeated multiplication (shared by the trials)


def ring_length(length: int) -> int:
    """``R``: the power of two ``>= L + 1``."""
    r = 1
    while r < length + 1:
        r *= 2
    return r


@nb.njit(cache=CACHE)
def trial_traces(tr, b):
    """Trial ``b``'s views of the traces of B trials."""
    return LazyTraces(tr.clock[b], tr.sums[b], tr.cuts_before[b], tr.cut_time[b], tr.vis_t[b], tr.vis_a[b],
                      tr.ring[b], tr.powers)


@inlined_leaf
def block_offset(tr):
    """``now mod Lb``: one division per call of :func:`values`, :func:`visit`, :func:`end` or :func:`materialize`;
    :func:`pending` derives each visit's ``t_f mod Lb`` from it by subtraction."""
    return tr.clock[NOW] % ((tr.powers.shape[0] + 1) // 2)


@inlined_leaf
def window(tr, tf, now_k, now, s_now):
    """``(end, s)`` of a live visit at ``t_f <= now``: ``end = min(now_k - 1, t_f + L - 1, first cut >= t_f)``
    and ``s = t_f mod Lb``, from ``s_now = now mod Lb`` (``s_now - (now - t_f)`` plus ``Lb`` until ``>= 0``)."""
    n = tr.powers.shape[0]
    mask = tr.cut_time.shape[0] - 1
    lb = (n + 1) // 2
    end = min(now_k - 1, tf + n - 1)
    j = tr.cuts_before[tf & mask]
    if j < tr.clock[N_CUTS]:
        end = min(end, tr.cut_time[j & mask])
    s = s_now - (now - tf)
    while s < 0:
        s += lb
    return end, s


@inlined_leaf
def window_sum(tr, k, tf, end, s):
    """Table ``k``'s update of a visit at ``t_f`` over steps ``t_f .. end`` (``end >= t_f``, ``s = t_f mod Lb``).

    With ``S = t_f - s``, ``base = P(t_f - 1)`` if ``s > 0`` else 0: ``acc = (P(min(end, S + Lb - 1)) - base)
    / gl^s``, plus ``P(S + 2 Lb - 1) gl^(S + Lb - t_f)`` for a whole middle block and ``P(end) gl^(B - t_f)``
    for the last one (``B`` its start).
    """
    mask = tr.cut_time.shape[0] - 1
    lb = (tr.powers.shape[0] + 1) // 2
    start = tf - s
    base = tr.sums[k, (tf - 1) & mask] if s > 0 else 0.0
    acc = (tr.sums[k, min(end, start + lb - 1) & mask] - base) / tr.powers[s]
    if end >= start + 2 * lb:
        acc = acc + tr.sums[k, (start + 2 * lb - 1) & mask] * tr.powers[start + lb - tf]
        acc = acc + tr.sums[k, end & mask] * tr.powers[start + 2 * lb - tf]
    elif end >= start + lb:
        acc = acc + tr.sums[k, end & mask] * tr.powers[start + lb - tf]
    return acc


@inlined_leaf
def pending(tr, k, f, now_k, now, s_now):
    """Table ``k``'s not yet applied update of ``w[vis_a[f], f]`` from the steps ``< now_k`` (the spec's formula,
    :func:`window_sum` over :func:`window`); 0.0 without a live visit or before its first update."""
    tf = np.int64(tr.vis_t[f])
    if tf < 0:
        return 0.0
    end, s = window(tr, tf, now_k, now, s_now)
    if end < tf:
        return 0.0
    return window_sum(tr, k, tf, end, s)


@inlined_leaf
def values(tr, w, k, x, now_k, out):
    """``out[b] = sum_i (w[b, x_i] + pending if b is x_i's live action else w[b, x_i])``, left to right from 0."""
    now = tr.clock[NOW]
    s_now = block_offset(tr)
    for b in range(out.shape[0]):
        out[b] = 0.0
    for i in range(x.shape[0]):
        f = x[i]
        p = pending(tr, k, f, now_k, now, s_now)
        live_a = tr.vis_a[f] if tr.vis_t[f] >= 0 else -1
        for b in range(out.shape[0]):
            if b == live_a:
                out[b] += w[b, f] + p
            else:
                out[b] += w[b, f]


@inlined_leaf
def value(tr, w, k, x, a, now_k):
    """``sum_i term(i, a)`` with the terms of :func:`values`."""
    now = tr.clock[NOW]
    s_now = block_offset(tr)
    acc = 0.0
    for i in range(x.shape[0]):
        f = x[i]
        if tr.vis_t[f] >= 0 and tr.vis_a[f] == a:
            acc += w[a, f] + pending(tr, k, f, now_k, now, s_now)
        else:
            acc += w[a, f]
    return acc


@inlined_leaf
def begin(tr):
    """Start step ``now``: ``cuts_before[now] = n_cuts``."""
    now = tr.clock[NOW]
    tr.cuts_before[now & (tr.cut_time.shape[0] - 1)] = tr.clock[N_CUTS]


@inlined_leaf
def flush(tr, w, w2, f, now_k, now, s_now):
    """Apply and retire the live visit of ``f``: ``w[vis_a[f], f] += pending(0)`` (and ``w2 += pending(1)``, on
    the same window)."""
    tf = np.int64(tr.vis_t[f])
    if tf < 0:
        return
    a = tr.vis_a[f]
    end, s = window(tr, tf, now_k, now, s_now)
    p0 = window_sum(tr, 0, tf, end, s) if end >= tf else 0.0
    w[a, f] = w[a, f] + p0
    if tr.sums.shape[0] == 2:
        p1 = window_sum(tr, 1, tf, end, s) if end >= tf else 0.0
        w2[a, f] = w2[a, f] + p1
    tr.vis_t[f] = -1


@inlined_leaf
def visit(tr, w, w2, x, a):
    """Replacing traces at ``(x, a)`` for step ``now``: per active feature (distinct), flush its old visit,
    then ``(vis_t, vis_a) = (now, a)`` and record it in the step's ring slot."""
    now = tr.clock[NOW]
    s_now = block_offset(tr)
    slot = now & (tr.cut_time.shape[0] - 1)
    for i in range(x.shape[0]):
        f = x[i]
        flush(tr, w, w2, f, now, now, s_now)
        tr.vis_t[f] = now
        tr.vis_a[f] = a
        tr.ring[slot, i] = f


@inlined_leaf
def append(tr, k, c):
    """Table ``k``'s coefficient of step ``now``: ``P = c`` at a block start, else ``P(now - 1) + c gl^(now % Lb)``."""
    now = tr.clock[NOW]
    mask = tr.cut_time.shape[0] - 1
    s = block_offset(tr)
    if s == 0:
        tr.sums[k, now & mask] = c
    else:
        tr.sums[k, now & mask] = tr.sums[k, (now - 1) & mask] + c * tr.powers[s]


@inlined_leaf
def end(tr, w, w2, cut):
    """End step ``now``: record a cut (Watkins 1989, episode end); flush the visits of step ``now - L + 1``
    (their last update, ``now_k = now + 1``) and clear their ring slot; ``now += 1``."""
    now = tr.clock[NOW]
    mask = tr.cut_time.shape[0] - 1
    if cut:
        tr.cut_time[tr.clock[N_CUTS] & mask] = now
        tr.clock[N_CUTS] += 1
    e = now - tr.powers.shape[0] + 1
    if e >= 0:
        s_now = block_offset(tr)
        slot = e & mask
        for i in range(tr.ring.shape[1]):
            f = tr.ring[slot, i]
            if f >= 0 and tr.vis_t[f] == e:
                flush(tr, w, w2, f, now + 1, now, s_now)
            tr.ring[slot, i] = -1
    tr.clock[NOW] = now + 1


@leaf
def materialize(tr, w, w2):
    """Add every live visit's pending update to ``w`` (and ``w2``) without changing the trace state: the exact
    weights, written into copies (or the raw tables once nothing more runs)."""
    now = tr.clock[NOW]
    s_now = block_offset(tr)
    mask = tr.cut_time.shape[0] - 1
    for t in range(max(0, now - tr.powers.shape[0] + 1), now):
        for i in range(tr.ring.shape[1]):
            f = tr.ring[t & mask, i]
            if f >= 0 and tr.vis_t[f] == t:
                a = tr.vis_a[f]
                w[a, f] = w[a, f] + pending(tr, 0, f, now, now, s_now)
                if tr.sums.shape[0] == 2:
                    w2[a, f] = w2[a, f] + pending(tr, 1, f, now, now, s_now)


@nb.njit(cache=CACHE)
def materialize_kernel(tr, w, w2):
    """:func:`materialize` for every trial ``b`` into ``w[b]`` (and ``w2[b]`` when ``K = 2``)."""
    for b in range(w.shape[0]):
        materialize(trial_traces(tr, b), w[b], w2[b])
