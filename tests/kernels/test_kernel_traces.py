"""Lazily applied replacing traces (kernels/traces.py): bit for bit the scalar reference, and within 1e-12 of dense
traces (``e <- gamma lambda e``, drop under the threshold) over long random sequences."""
from __future__ import annotations

import numpy as np
import pytest
from lazy_reference import LazyTraces as Reference

from pts_torchrl.kernels.buffers import allocate_traces
from pts_torchrl.facts.traces import trace_length
from pts_torchrl.kernels.traces import (
    append, begin, end, materialize, materialize_kernel, ring_length, trial_traces, value, values, visit,
)

F, A = 60, 3
# (gamma lambda, threshold): the paper's MC / Cart Pole traces, Mario's short ones, a long one, none
SETTINGS = [(0.95, 1e-3), (0.45, 1e-3), (0.9, 1e-6), (0.0, 1e-3)]


class Dense:
    """Dense replacing traces ``e[A, F]`` over K tables (Singh & Sutton 1996)."""

    def __init__(self, ws, gl, thr):
        self.w, self.e, self.gl, self.thr = np.array(ws, dtype=np.float64), np.zeros((A, F)), gl, thr

    def visit(self, x, a):
        self.e[:, x] = 0.0
        self.e[a, x] = 1.0

    def step(self, cs, cut):
        for k, c in enumerate(cs):
            self.w[k] += c * self.e
        if cut:
            self.e[:] = 0.0
        else:
            self.e *= self.gl
            self.e[self.e < self.thr] = 0.0


def random_steps(rng, n_steps, n_active, pool):
    """Distinct features in arbitrary slots from a small pool (revisits, same feature under another action),
    cuts (Watkins' and episode ends: 5%), a few steps without a visit."""
    for _ in range(n_steps):
        x = None if rng.random() < 0.02 else rng.choice(pool, n_active, replace=False)
        yield x, int(rng.integers(A)), rng.normal(size=2) * 0.1, rng.random() < 0.05, rng.choice(pool, n_active,
                                                                                                   replace=False)


@pytest.mark.parametrize("gl,thr", SETTINGS)
@pytest.mark.parametrize("n_tables", [1, 2])
@pytest.mark.parametrize("n_active", [1, 5])
def test_kernels_equal_the_reference_bit_for_bit_and_dense_traces(gl, thr, n_tables, n_active):
    rng = np.random.default_rng(int(1000 * gl) + 10 * n_tables + n_active)
    ws0 = rng.uniform(-1, 1, size=(n_tables, A, F))
    ref, ref_ws = Reference(F, n_active, gl, thr, n_tables), ws0.tolist()
    tr = trial_traces(allocate_traces(1, F, n_active, gl, thr, n_tables), 0)
    w = ws0.copy()
    w2 = w[1] if n_tables == 2 else w[0]
    dense = Dense(ws0, gl, thr)
    out, worst = np.empty(A), 0.0
    for x, a, cs, cut, x_read in random_steps(rng, 3000, n_active, np.arange(F)):
        now = int(tr.clock[0])
        assert now == ref.now
        begin(tr)
        ref.begin()
        if x is not None:
            visit(tr, w[0], w2, x, a)
            ref.visit(ref_ws, x.tolist(), a)
            dense.visit(x, a)
        for k in range(n_tables):
            append(tr, k, cs[k])
            ref.append(k, float(cs[k]))
        # Phi(x', a') with the step's update pending, as F reads it
        assert value(tr, w[n_tables - 1], n_tables - 1, x_read, a, now + 1) == ref.value(
            ref_ws[n_tables - 1], n_tables - 1, x_read.tolist(), a, now + 1)
        end(tr, w[0], w2, cut)
        ref.end(ref_ws, cut)
        dense.step(cs[:n_tables], cut)
        assert np.array_equal(w, np.array(ref_ws)), "the raw weights are the reference's, bit for bit"
        for k in range(n_tables):
            values(tr, w[k], k, x_read, now + 1, out)
            expected = [0.0] * A
            ref.values(ref_ws[k], k, x_read.tolist(), now + 1, expected)
            assert out.tolist() == expected
            truth = dense.w[k][:, x_read].sum(1)
            worst = max(worst, np.abs(out - truth).max() / max(1.0, np.abs(truth).max()))
    assert worst < 1e-12
    exact = w.copy()
    materialize(tr, exact[0], exact[1] if n_tables == 2 else exact[0])
    ref.materialize(ref_ws)
    assert np.array_equal(exact, np.array(ref_ws))
    np.testing.assert_allclose(exact, dense.w, rtol=1e-12, atol=1e-12 * np.abs(dense.w).max())


def test_tile_coded_features_in_any_slot_order():
    """The tile coder's layout (slot i holds a feature of tiling i) is not needed: shuffled slots give the same
    weights as dense traces."""
    rng = np.random.default_rng(3)
    n_tilings, per = 4, 15
    gl, thr = 0.95, 1e-3
    tr = trial_traces(allocate_traces(1, n_tilings * per, n_tilings, gl, thr), 0)
    w = np.zeros((1, A, n_tilings * per))
    dense = Dense(w, gl, thr)
    for _ in range(2000):
        x = rng.permutation(np.arange(n_tilings) * per + rng.integers(0, per, n_tilings))
        a, c, cut = int(rng.integers(A)), float(rng.normal()), rng.random() < 0.03
        begin(tr)
        visit(tr, w[0], w[0], x, a)
        dense.visit(x, a)
        append(tr, 0, c)
        end(tr, w[0], w[0], cut)
        dense.step([c], cut)
    exact = w.copy()
    materialize(tr, exact[0], exact[0])
    np.testing.assert_allclose(exact, dense.w, rtol=0, atol=1e-12 * np.abs(dense.w).max())


def test_materialize_kernel_applies_every_trial_and_leaves_the_state():
    gl, thr = 0.9, 1e-3
    trs = allocate_traces(2, F, 2, gl, thr, 2)
    w, w2 = np.zeros((2, A, F)), np.zeros((2, A, F))
    for b in range(2):
        tb = trial_traces(trs, b)
        begin(tb)
        visit(tb, w[b], w2[b], np.array([b, 10 + b]), 1)
        append(tb, 0, 1.0)
        append(tb, 1, 2.0)
        end(tb, w[b], w2[b], False)
    before = [arr.copy() for arr in trs]
    materialize_kernel(trs, w, w2)
    assert all(np.array_equal(x, y) for x, y in zip(before, trs))
    assert w[0, 1, [0, 10]].tolist() == [1.0, 1.0] and w2[1, 1, [1, 11]].tolist() == [2.0, 2.0]
    assert w.sum() == 4.0 and w2.sum() == 8.0


def test_trace_length_and_ring():
    # (0.95)^134 = 1.03e-3 >= 1e-3 > (0.95)^135: a visit receives 135 updates (ages 0..134).
    assert trace_length(0.95, 1e-3) == 135 and ring_length(135) == 256 and ring_length(1) == 2
    with pytest.raises(ValueError, match="threshold"):
        trace_length(1.0, 1e-3)
