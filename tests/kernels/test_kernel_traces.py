"""Sparse replacing traces (list + position map) equal dense traces e[A, F] over random transitions."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.kernels.traces import trace_capacity, trace_clear, trace_replace, trace_update_cut, trace_update_decay

N_TILINGS, PER_TILING, A = 4, 12, 3
F = N_TILINGS * PER_TILING


class Dense:
    """Dense Watkins Q(lambda) / SARSA(lambda) with replacing traces (Singh & Sutton 1996)."""

    def __init__(self, w, sarsa, alpha, gamma, lam, thr):
        self.w, self.e = w.copy(), np.zeros_like(w)
        self.sarsa, self.alpha, self.gamma, self.lam, self.thr = sarsa, alpha, gamma, lam, thr

    def update(self, x, a, r, x2, a2, greedy, term, trunc):
        q2 = self.w[:, x2].sum(1)
        q_sa = self.w[a, x].sum()
        self.e[:, x] = 0.0  # replacing: other actions' traces of the active features cleared
        self.e[a, x] = 1.0
        target = q2[a2] if self.sarsa else q2.max()
        delta = r + self.gamma * (0.0 if term else 1.0) * target - q_sa  # terminal value 0; truncation bootstraps
        self.w += self.alpha * delta * self.e
        if term or trunc or (not self.sarsa and not greedy):  # episode end (reset) or Watkins cut
            self.e[:] = 0.0
        else:
            self.e *= self.gamma * self.lam
            self.e[self.e < self.thr] = 0.0


class Sparse:
    def __init__(self, w, sarsa, alpha, gamma, lam, thr):
        self.w = w.copy()
        self.cap = trace_capacity(N_TILINGS, gamma, lam, thr, F)
        self.feat = np.zeros(self.cap, np.int32)
        self.act = np.zeros(self.cap, np.int32)
        self.val = np.zeros(self.cap)
        self.pos = np.full(F, -1, np.int32)
        self.count = 0
        self.sarsa, self.alpha, self.gamma, self.lam, self.thr = sarsa, alpha, gamma, lam, thr

    def update(self, x, a, r, x2, a2, greedy, term, trunc):
        q2 = self.w[:, x2].sum(1)
        q_sa = self.w[a, x].sum()
        self.count = trace_replace(self.feat, self.act, self.val, self.pos, self.count, x, a)
        target = q2[a2] if self.sarsa else q2.max()
        delta = r + self.gamma * (0.0 if term else 1.0) * target - q_sa
        step = self.alpha * delta
        if term or trunc or (not self.sarsa and not greedy):
            self.count = trace_update_cut(self.w, self.feat, self.act, self.val, self.pos, self.count, step)
        else:
            self.count = trace_update_decay(self.w, self.feat, self.act, self.val, self.pos, self.count, step,
                                            self.gamma * self.lam, self.thr)

    def dense(self):
        e = np.zeros_like(self.w)
        n = self.count
        e[self.act[:n], self.feat[:n]] = self.val[:n]
        assert len(set(self.feat[:n].tolist())) == n, "one entry per feature"
        live = self.pos >= 0
        assert live.sum() == n and (self.feat[self.pos[live]] == np.flatnonzero(live)).all()
        return e


@pytest.mark.parametrize("sarsa", [False, True])
@pytest.mark.parametrize("gamma,lam,thr", [(1.0, 0.95, 1e-3), (0.9, 0.6, 0.05)])
def test_sparse_equals_dense(sarsa, gamma, lam, thr):
    rng = np.random.default_rng(int(sarsa) + int(10 * lam))
    w0 = rng.normal(size=(A, F))
    dense, sparse = Dense(w0, sarsa, 0.05, gamma, lam, thr), Sparse(w0, sarsa, 0.05, gamma, lam, thr)
    # Features revisit a small pool often, so replacing (same feature, other action) happens a lot.
    feats = lambda: np.arange(N_TILINGS) * PER_TILING + rng.integers(0, PER_TILING, N_TILINGS)  # noqa: E731
    x = feats()
    max_count = shrank = 0
    for _ in range(4000):
        x2 = feats()
        a, a2 = int(rng.integers(A)), int(rng.integers(A))
        u = rng.random()
        term, trunc = u < 0.01, 0.01 <= u < 0.02
        greedy = rng.random() > 0.05
        r = float(rng.normal())
        before = sparse.count
        dense.update(x, a, r, x2, a2, greedy, term, trunc)
        sparse.update(x, a, r, x2, a2, greedy, term, trunc)
        shrank += before + N_TILINGS > sparse.count > 0  # a replaced or dropped entry
        max_count = max(max_count, sparse.count)
        np.testing.assert_allclose(sparse.w, dense.w, rtol=0, atol=1e-5)
        np.testing.assert_allclose(sparse.dense(), dense.e, rtol=0, atol=1e-12)
        assert sparse.count <= sparse.cap
        x = feats() if term or trunc else x2
    assert shrank > 100 and max_count > 2 * N_TILINGS


def test_clear_touches_only_live_entries():
    feat, act, val = np.zeros(8, np.int32), np.zeros(8, np.int32), np.zeros(8)
    pos = np.full(100, -1, np.int32)
    n = trace_replace(feat, act, val, pos, 0, np.array([3, 50, 99]), 1)
    assert n == 3 and pos[[3, 50, 99]].tolist() == [0, 1, 2]
    n = trace_replace(feat, act, val, pos, n, np.array([50, 7]), 2)  # 50 replaced under action 2, 7 appended
    assert n == 4 and act[:4].tolist() == [1, 2, 1, 2]
    assert trace_clear(feat, pos, n) == 0 and (pos == -1).all()


def test_capacity():
    # (0.95)^134 = 1.03e-3 >= 1e-3 > (0.95)^135: a trace lives 135 steps (ages 0..134).
    assert trace_capacity(14, 1.0, 0.95, 1e-3, 10**6) == 14 * 135
    assert trace_capacity(32, 1.0, 0.95, 1e-3, 100) == 100
    assert trace_capacity(4, 1.0, 1.0, 1e-3, 77) == 77


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_value_after_update_reads_like_the_updated_table(dtype):
    """The shared-list SARSA(lambda)+PTS path reads Phi_new(x', a') before writing it: bit for bit the same."""
    from pts_torchrl.kernels.behaviour import linear_value
    from pts_torchrl.kernels.traces import value_after_update

    rng = np.random.default_rng(5)
    sp = Sparse(rng.normal(size=(A, F)), True, 0.1, 1.0, 0.9, 1e-3)
    w = rng.normal(size=(A, F)).astype(dtype)
    for _ in range(200):
        x = np.arange(N_TILINGS) * PER_TILING + rng.integers(0, PER_TILING, N_TILINGS)
        sp.count = trace_replace(sp.feat, sp.act, sp.val, sp.pos, sp.count, x, int(rng.integers(A)))
        x2 = np.arange(N_TILINGS) * PER_TILING + rng.integers(0, PER_TILING, N_TILINGS)
        a2, step = int(rng.integers(A)), float(rng.normal())
        predicted = value_after_update(w, x2, a2, sp.act, sp.val, sp.pos, step, np.empty(1, dtype))
        sp.count = trace_update_decay(w, sp.feat, sp.act, sp.val, sp.pos, sp.count, step, 0.9, 1e-3)
        assert predicted == linear_value(w, x2, a2)
