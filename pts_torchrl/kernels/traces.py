"""Sparse replacing eligibility traces for one trial (Singh & Sutton 1996).

The live traces are a list of distinct features ``feat[:count]`` with their action ``act`` and trace
``val``, plus a position map ``pos[n_features]`` (-1 = no live trace). Because replacing sets the trace
of ``(f, a)`` to 1 and those of ``(f, b != a)`` to 0, a feature has at most one live action, so one
entry per feature suffices. Every operation costs O(live entries), never O(n_features):

- replace at ``(x, a)``: ``e[a, f] = 1``, ``e[b, f] = 0`` for ``b != a``, for each active ``f`` of ``x``;
- update-and-decay: ``w += step * e``; ``e <- gamma lambda e``; entries below the threshold dropped;
- update-and-cut: ``w += step * e``; ``e <- 0`` (Watkins 1989 cut, episode end).
"""
from __future__ import annotations

from pts_torchrl.kernels._jit import leaf


def trace_capacity(n_tilings: int, gamma: float, lmbda: float, trace_threshold: float, n_features: int) -> int:
    """Most live entries: ``n_tilings`` per step for the steps a trace of 1 survives decay, capped by ``n_features``.

    A trace survives ``L`` decays while ``(gamma lambda)^L >= trace_threshold``; the list holds ``L + 1`` steps.

    >>> trace_capacity(14, 1.0, 0.95, 1e-3, 10**6)
    1890
    """
    gl = gamma * lmbda
    if gl <= 0.0:
        return min(n_tilings, n_features)
    if gl >= 1.0 or trace_threshold <= 0.0:
        return n_features
    value, decays = 1.0, 0
    while value * gl >= trace_threshold:
        value *= gl
        decays += 1
    return min(n_tilings * (decays + 1), n_features)


@leaf
def trace_replace(feat, act, val, pos, count, x, a):
    """Set the traces of the active features ``x`` under action ``a`` to 1 (others' to 0); returns the count."""
    for k in range(x.shape[0]):
        f = x[k]
        i = pos[f]
        if i < 0:
            i = count
            count += 1
            feat[i] = f
            pos[f] = i
        act[i] = a
        val[i] = 1.0
    return count


@leaf
def trace_drop(feat, act, val, pos, count, i):
    """Drop live entry ``i`` (its trace fell under the threshold); the last entry takes its slot. Returns the count."""
    pos[feat[i]] = -1
    count -= 1
    if i != count:
        g = feat[count]
        feat[i] = g
        act[i] = act[count]
        val[i] = val[count]
        pos[g] = i
    return count


@leaf
def trace_update_decay(w, feat, act, val, pos, count, step, gl, threshold):
    """``w[act, feat] += step * val``; ``val *= gl``; drop entries under ``threshold``; returns the count.

    Walks the list from the end, so a dropped entry is replaced by one already visited.
    """
    for i in range(count - 1, -1, -1):
        f = feat[i]
        v = val[i]
        w[act[i], f] += step * v
        v *= gl
        if v < threshold:
            count = trace_drop(feat, act, val, pos, count, i)
        else:
            val[i] = v
    return count


@leaf
def trace_update_cut(w, feat, act, val, pos, count, step):
    """``w[act, feat] += step * val`` then clear the live list; returns 0."""
    for i in range(count):
        f = feat[i]
        w[act[i], f] += step * val[i]
        pos[f] = -1
    return 0


@leaf
def trace_clear(feat, pos, count):
    """Clear the live list (``e <- 0``); returns 0."""
    for i in range(count):
        pos[feat[i]] = -1
    return 0


@leaf
def trace_update_decay2(w, w2, feat, act, val, pos, count, step, step2, gl, threshold):
    """``trace_update_decay`` for two weight tables sharing one trace list (``w2 += step2 * val`` too)."""
    for i in range(count - 1, -1, -1):
        f = feat[i]
        a = act[i]
        v = val[i]
        w[a, f] += step * v
        w2[a, f] += step2 * v
        v *= gl
        if v < threshold:
            count = trace_drop(feat, act, val, pos, count, i)
        else:
            val[i] = v
    return count


@leaf
def trace_update_cut2(w, w2, feat, act, val, pos, count, step, step2):
    """``trace_update_cut`` for two weight tables sharing one trace list."""
    for i in range(count):
        f = feat[i]
        w[act[i], f] += step * val[i]
        w2[act[i], f] += step2 * val[i]
        pos[f] = -1
    return 0


@leaf
def value_after_update(w, x, a, act, val, pos, step, tmp):
    """``sum_k w[a, x_k]`` as it will read after ``w += step * e``, bit for bit, without writing ``w``.

    ``tmp`` is a one-element array of ``w``'s dtype, so each term is rounded as the stored weight will be.
    """
    acc = 0.0
    for k in range(x.shape[0]):
        f = x[k]
        i = pos[f]
        if i >= 0 and act[i] == a:
            tmp[0] = w[a, f] + step * val[i]
            acc += tmp[0]
        else:
            acc += w[a, f]
    return acc
