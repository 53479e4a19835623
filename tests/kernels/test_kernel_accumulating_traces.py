"""Accumulating traces for the fused loop (kernels/accumulating_traces.py), driven through the lazy traces' function
names: equal to dense float64 accumulating traces (``e(x, a) += 1``, ``e <- gamma lambda e``, drop under the
threshold, ``e <- 0`` at a cut), the tables bit for bit, the reads within 1e-12."""
from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from pts_torchrl.facts.traces import accumulating_length
from pts_torchrl.kernels.accumulating_traces import (
    LIVE, NOW, allocate_accumulating_traces, append, begin, end, materialize_kernel, trial_traces, value, values, visit,
)

from test_kernel_traces import SETTINGS, A, F, Dense  # the replacing traces' oracle and settings


class DenseAccumulating(Dense):
    """Dense accumulating traces ``e[A, F]`` over K tables (Sutton & Barto 2018, eq. 12.5 for binary features)."""

    def visit(self, x, a):
        self.e[a, x] += 1.0

    def read(self, k, x, cs=None):
        """``Q_k(x, .)``; with the step's coefficients ``cs``, as after its update."""
        w = self.w[k] if cs is None else self.w[k] + cs[k] * self.e
        return w[:, x].sum(1)


def live_traces(tr) -> np.ndarray:
    """The entries as a dense ``e[A, F]``."""
    e, n = np.zeros((A, F)), tr.clock[LIVE]
    e[tr.action[:n], tr.feature[:n]] = tr.trace[:n]
    return e


@pytest.mark.parametrize("gl,thr", SETTINGS)
@pytest.mark.parametrize("n_tables", [1, 2])
@pytest.mark.parametrize("n_active", [1, 5])
def test_accumulating_traces_equal_dense_traces(gl, thr, n_tables, n_active):
    rng = np.random.default_rng(int(1000 * gl) + 10 * n_tables + n_active)
    ws0 = rng.uniform(-1, 1, size=(n_tables, A, F))
    trs = allocate_accumulating_traces(1, F, n_active, gl, thr, n_tables)
    tr, w = trial_traces(trs, 0), ws0.copy()
    w2 = w[n_tables - 1]
    dense, out, worst, most = DenseAccumulating(ws0, gl, thr), np.empty(A), 0.0, 0
    pool = np.arange(12)  # a small pool: many revisits, under other actions too
    for step in range(3000):
        x, x_read = rng.choice(pool, n_active, replace=False), rng.choice(pool, n_active, replace=False)
        a = int(rng.integers(A))
        cs, cut, visiting = rng.normal(size=n_tables) * 0.1, rng.random() < 0.05, rng.random() >= 0.02
        now = tr.clock[NOW]
        assert now == step
        begin(tr)
        if visiting:
            visit(tr, w[0], w2, x, a)
            dense.visit(x, a)
        most = max(most, tr.clock[LIVE])
        for k in range(n_tables):
            append(tr, k, cs[k])
        for k in range(n_tables):  # with the step's update pending (now + 1), as F reads Phi, and without
            for now_k, pending in ((now, None), (now + 1, cs)):
                values(tr, w[k], k, x_read, now_k, out)
                truth = dense.read(k, x_read, pending)
                assert value(tr, w[k], k, x_read, a, now_k) == out[a]
                worst = max(worst, np.abs(out - truth).max() / max(1.0, np.abs(truth).max()))
        end(tr, w[0], w2, cut)
        dense.step(cs, cut)
        assert np.array_equal(live_traces(tr), dense.e), "the live entries are the dense traces, the drop included"
        assert np.array_equal(w, dense.w), "the tables are the dense traces' bit for bit"
    assert worst < 1e-12
    assert 0 < most <= trs.feature.shape[1]
    materialize_kernel(trs, w[None, 0], w2[None])
    assert np.array_equal(w, dense.w)


def test_three_steps_by_hand_with_a_watkins_cut_and_the_threshold_drop():
    # gamma lambda 0.5, threshold 0.1, c = 1 per step; features 1..4, actions 0 and 1.
    trs = allocate_accumulating_traces(1, 10, 2, 0.5, 0.1)
    tr, w = trial_traces(trs, 0), np.zeros((A, 10))
    for x, a in (([1, 2], 0), ([2, 3], 0), ([2, 4], 1)):
        begin(tr)
        visit(tr, w, w, np.array(x), a)
        append(tr, 0, 1.0)
        end(tr, w, w, False)
    # e(1,0): 1, .5, .25 -> w 1.75; e(2,0): 1, 1.5, .75 -> w 3.25; e(3,0): 1, .5 -> 1.5; e(2,1), e(4,1): 1
    assert w[0, :5].tolist() == [0.0, 1.75, 3.25, 1.5, 0.0] and w[1, :5].tolist() == [0.0, 0.0, 1.0, 0.0, 1.0]
    # after the decay: e(1,0) .125, e(2,0) .375, e(3,0) .25, e(2,1) .5, e(4,1) .5; e(2,0) and e(2,1) share feature 2
    assert live_traces_at(tr) == {(1, 0): 0.125, (2, 0): 0.375, (3, 0): 0.25, (2, 1): 0.5, (4, 1): 0.5}
    begin(tr)
    append(tr, 0, 0.0)
    end(tr, w, w, False)  # decay: .0625 < 0.1 dropped, the others halve
    assert live_traces_at(tr) == {(2, 0): 0.1875, (3, 0): 0.125, (2, 1): 0.25, (4, 1): 0.25}
    begin(tr)
    visit(tr, w, w, np.array([2, 5]), 1)  # e(2,1) 1.25, e(5,1) 1; e(2,0) untouched
    append(tr, 0, 2.0)
    assert value(tr, w, 0, np.array([2, 5]), 1, tr.clock[NOW] + 1) == (1.0 + 2.5) + 2.0
    end(tr, w, w, True)  # Watkins' cut after the update
    assert w[1, 2] == 3.5 and w[1, 5] == 2.0 and w[0, 2] == 3.25 + 2 * 0.1875
    assert tr.clock[LIVE] == 0 and (tr.head == -1).all() and tr.clock[NOW] == 5


def live_traces_at(tr) -> dict:
    n = tr.clock[LIVE]
    return {(int(f), int(a)): float(e) for f, a, e in zip(tr.feature[:n], tr.action[:n], tr.trace[:n])}


@nb.njit
def _run_trials(trs, w, x, a, c, cut):
    """A fused loop's use: per trial ``b`` its views, then begin, visit, append, read, end per step."""
    for b in range(w.shape[0]):
        tr = trial_traces(trs, b)
        for t in range(x.shape[1]):
            begin(tr)
            visit(tr, w[b], w[b], x[b, t], a[b, t])
            append(tr, 0, c[b, t] - 0.01 * value(tr, w[b], 0, x[b, t], a[b, t], tr.clock[NOW]))
            end(tr, w[b], w[b], cut[b, t])


def test_compiled_caller_over_trials_equals_dense_traces_and_stays_within_capacity():
    gl, thr, n_active, steps = 0.95, 1e-3, 4, 2000
    rng = np.random.default_rng(7)
    x = np.stack([[rng.choice(F, n_active, replace=False) for _ in range(steps)] for _ in range(2)])
    a, c = rng.integers(0, A, (2, steps)), rng.normal(size=(2, steps))
    cut = rng.random((2, steps)) < 0.01
    trs = allocate_accumulating_traces(2, F, n_active, gl, thr)
    assert trs.feature.shape == (2, n_active * accumulating_length(gl, thr))
    w = np.zeros((2, A, F))
    _run_trials(trs, w, x, a, c, cut)
    for b in range(2):
        dense = DenseAccumulating(np.zeros((1, A, F)), gl, thr)
        for t in range(steps):
            dense.visit(x[b, t], a[b, t])
            dense.step([c[b, t] - 0.01 * dense.read(0, x[b, t])[a[b, t]]], cut[b, t])
        np.testing.assert_allclose(w[b], dense.w[0], rtol=1e-12, atol=1e-12 * np.abs(dense.w).max())
        assert np.array_equal(live_traces(trial_traces(trs, b)), dense.e)
