"""The torch path's steps of lazily applied traces on the CPU: the fused engine's trace functions over B trials.

:class:`pts_torchrl.learners.LazyTraces` (backend ``"kernels"``) calls these on its tensors' memory, so a step of
the torch path's traces is two compiled calls and a read one more, not hundreds of torch operations, and the
float64 operations are the fused engine's (:mod:`pts_torchrl.kernels.traces`), the same bits.
"""
from __future__ import annotations

import numba as nb

from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels.traces import NOW, append, begin, end, trial_traces, value, values, visit

OUT_OF_RANGE, DUPLICATE = 1, 2
"""The answers of :func:`start_step` and :func:`read_values` that refuse their input (nothing was changed): a
feature outside ``[0, F)`` or an action outside ``[0, A)``; a trial's features not distinct."""


@nb.njit(cache=CACHE)
def _check(x, n_features, a, n_actions, distinct):
    """0, :data:`OUT_OF_RANGE` or (with ``distinct``) :data:`DUPLICATE` for features ``x`` ``[B, n]`` and actions
    ``a`` ``[B]`` (``n_actions = 0``: no actions)."""
    for b in range(x.shape[0]):
        if n_actions > 0 and not 0 <= a[b] < n_actions:
            return OUT_OF_RANGE
        for i in range(x.shape[1]):
            if not 0 <= x[b, i] < n_features:
                return OUT_OF_RANGE
            if distinct:
                for j in range(i):
                    if x[b, i] == x[b, j]:
                        return DUPLICATE
    return 0


@nb.njit(cache=CACHE)
def start_step(tr, w, w2, x, a, active, do_visit, out):
    """Per trial ``b``: if ``active[b]``, begin step ``now`` and (``do_visit``) visit ``(x[b], a[b])``; then every
    trial reads ``out[b] = Q_0(x[b], a[b])``. Returns 0, or the refusal of :func:`_check` (nothing changed)."""
    refused = _check(x, w.shape[2], a, w.shape[1], do_visit)
    if refused:
        return refused
    for b in range(x.shape[0]):
        t = trial_traces(tr, b)
        if active[b]:
            begin(t)
            if do_visit:
                visit(t, w[b], w2[b], x[b], a[b])
        out[b] = value(t, w[b], 0, x[b], a[b], t.clock[NOW])
    return 0


@nb.njit(cache=CACHE)
def finish_step(tr, w, w2, c, cut, active):
    """Per active trial ``b``: table ``k``'s coefficient ``c[k, b]`` of step ``now``, then end it (``cut[b]``)."""
    for b in range(cut.shape[0]):
        if active[b]:
            t = trial_traces(tr, b)
            for k in range(c.shape[0]):
                append(t, k, c[k, b])
            end(t, w[b], w2[b], cut[b])


@nb.njit(cache=CACHE)
def read_values(tr, w, k, x, out):
    """``out[b, :] = Q_k(x[b], .)`` with the pending updates (nothing written); 0, or :data:`OUT_OF_RANGE`."""
    refused = _check(x, w.shape[2], x[:, 0], 0, False)
    if refused:
        return refused
    for b in range(x.shape[0]):
        t = trial_traces(tr, b)
        values(t, w[b], k, x[b], t.clock[NOW], out[b])
    return 0


@nb.njit(cache=CACHE)
def read_value(tr, w, k, x, a, out):
    """``out[b] = Q_k(x[b], a[b])`` with the pending updates (nothing written); 0, or :data:`OUT_OF_RANGE`."""
    refused = _check(x, w.shape[2], a, w.shape[1], False)
    if refused:
        return refused
    for b in range(x.shape[0]):
        t = trial_traces(tr, b)
        out[b] = value(t, w[b], k, x[b], a[b], t.clock[NOW])
    return 0
