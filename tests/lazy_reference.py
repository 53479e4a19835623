"""Scalar reference of lazily applied replacing traces, ONE trial: the algorithm both engines translate bit for bit.

pts_torchrl/kernels/traces.py (tests/kernels/test_kernel_traces.py) and pts_torchrl/learners/lazy_traces.py
(tests/learners/test_lazy_traces.py) translate it. Everything here is plain Python floats (IEEE float64), so every
operation below is one correctly rounded float64 operation; an engine that performs the same operations in the
same order on float64 gets the same bits.

A ``LazyTraces`` object is one trial's trace structure. It serves ``K`` weight tables ``w[k]`` of shape
``[A, F]`` (K = 1: a Q or a Phi with its own traces; K = 2: SARSA(lambda) + dynamic PTS, where Q (k = 0) and
Phi (k = 1) share one trace structure).
"""
from __future__ import annotations

import math


def trace_length(gamma_lambda: float, threshold: float, max_length: int = 10_000) -> int:
    """``L``: the number of updates one visit receives, ``1 + max{k : (gamma lambda)^k >= threshold}``.

    Same as pts_torchrl.facts.traces.trace_length (pow computed by repeated multiplication).
    """
    length, value = 1, gamma_lambda
    while value >= threshold and length < max_length:
        length, value = length + 1, value * gamma_lambda
    if value >= threshold:
        raise ValueError("traces never fall under the threshold")
    return length


def powers(gamma_lambda: float, length: int) -> list[float]:
    """``pow[j] = (gamma lambda)^j`` for ``j < L`` by repeated multiplication: ``pow[0] = 1``, ``pow[j] = pow[j-1] * gl``."""
    out = [1.0]
    for _ in range(1, length):
        out.append(out[-1] * gamma_lambda)
    return out


class LazyTraces:
    def __init__(self, n_features: int, n_active: int, gamma_lambda: float, threshold: float, n_tables: int):
        self.L = trace_length(gamma_lambda, threshold)
        self.pow = powers(gamma_lambda, self.L)
        self.Lb = (self.L + 1) // 2  # block length ceil(L / 2)
        self.R = self.L + 1  # ring length of the per-step history; any R >= L + 1 gives the same numbers
        self.K = n_tables
        self.now = 0  # the clock: index of the step being taken; steps 0 .. now-1 are complete
        self.n_cuts = 0  # cuts recorded so far; cut j happened at step cut_time[j % R]
        self.P = [[0.0] * self.R for _ in range(n_tables)]  # P[k][t % R]: block prefix sum at step t
        self.cuts_before = [0] * self.R  # cuts_before[t % R]: number of cuts at steps < t
        self.cut_time = [0] * self.R
        self.vis_t = [-1] * n_features  # visit time of the feature's one live (action, time) pair, -1 none
        self.vis_a = [0] * n_features
        self.ring = [[-1] * n_active for _ in range(self.L)]  # ring[t % L]: features visited at step t

    # ----------------------------------------------------------------------------------------------
    def pending(self, k: int, f: int, now_k: int) -> float:
        """Table k's not yet applied update of ``w[k][vis_a[f], f]`` from the steps ``< now_k``.

        ``sum_{u = t_f}^{end} c_k(u) gl^(u - t_f)`` with ``end = min(now_k - 1, t_f + L - 1, first cut >= t_f)``,
        from the block prefix sums. Blocks are ``[m Lb, (m + 1) Lb)`` of the clock with ``Lb = ceil(L / 2)``, so a
        window spans at most three blocks and the division amplifies rounding by at most ``gl^-(Lb - 1)``
        (about ``threshold^(-1/2)``). With ``s = t_f mod Lb``, ``S = t_f - s``, ``base = P(t_f - 1)`` if ``s > 0``
        else ``0.0``, ``E = min(end, S + Lb - 1)``:

            acc = (P(E) - base) / pow[s]                          # the visit's own block
            if end >= S + 2 Lb: acc = acc + P(S + 2 Lb - 1) * pow[S + Lb - t_f]   # a whole middle block
            if end >= S + Lb:   acc = acc + P(end) * pow[B - t_f],  B = S + 2 Lb if end >= S + 2 Lb else S + Lb
        """
        tf = self.vis_t[f]
        if tf < 0:
            return 0.0
        L, R, Lb = self.L, self.R, self.Lb
        end = min(now_k - 1, tf + L - 1)
        j = self.cuts_before[tf % R]
        if j < self.n_cuts:
            end = min(end, self.cut_time[j % R])
        if end < tf:
            return 0.0
        P = self.P[k]
        s = tf % Lb
        S = tf - s
        base = P[(tf - 1) % R] if s > 0 else 0.0
        acc = (P[min(end, S + Lb - 1) % R] - base) / self.pow[s]
        if end >= S + 2 * Lb:
            acc = acc + P[(S + 2 * Lb - 1) % R] * self.pow[S + Lb - tf]
            acc = acc + P[end % R] * self.pow[S + 2 * Lb - tf]
        elif end >= S + Lb:
            acc = acc + P[end % R] * self.pow[S + Lb - tf]
        return acc

    # ---------------------------------------------------------------------------------------------- reads
    def values(self, w, k: int, x, now_k: int, out) -> None:
        """``out[b] = sum_i term(i, b)`` left to right from ``0.0``, ``term = w[b][f] + pending`` if ``b == vis_a[f]``
        and ``f`` has a live visit, else ``w[b][f]`` (``f = x[i]``); no write."""
        for b in range(len(out)):
            out[b] = 0.0
        for i in range(len(x)):
            f = x[i]
            p = self.pending(k, f, now_k)
            live = self.vis_t[f] >= 0
            for b in range(len(out)):
                term = w[b][f] + p if (live and b == self.vis_a[f]) else w[b][f]
                out[b] += term

    def value(self, w, k: int, x, a: int, now_k: int) -> float:
        """``sum_i term(i, a)`` left to right from ``0.0`` (the same terms as :meth:`values`)."""
        acc = 0.0
        for i in range(len(x)):
            f = x[i]
            p = self.pending(k, f, now_k)
            live = self.vis_t[f] >= 0
            acc += w[a][f] + p if (live and a == self.vis_a[f]) else w[a][f]
        return acc

    # ---------------------------------------------------------------------------------------------- a step
    def begin(self) -> None:
        """Start step ``now``: ``cuts_before[now % R] = n_cuts``. Call once per step before :meth:`visit` or
        :meth:`append` (also for a step without a visit)."""
        self.cuts_before[self.now % self.R] = self.n_cuts

    def flush(self, ws, f: int, now_k: int) -> None:
        """Apply and retire the live visit of ``f``: ``ws[k][vis_a[f]][f] += pending(k, f, now_k)`` for every table
        (k ascending), then ``vis_t[f] = -1``."""
        if self.vis_t[f] < 0:
            return
        a = self.vis_a[f]
        for k in range(self.K):
            ws[k][a][f] = ws[k][a][f] + self.pending(k, f, now_k)
        self.vis_t[f] = -1

    def visit(self, ws, x, a: int) -> None:
        """Replacing traces at ``(x, a)`` for step ``now`` (Singh & Sutton 1996): for each active feature, in slot
        order, flush its old visit (``now_k = now``), then ``vis_t[f] = now``, ``vis_a[f] = a``,
        ``ring[now % L][i] = f``. Features of one step must be distinct (engines refuse or dedupe)."""
        slot = self.ring[self.now % self.L]
        for i in range(len(x)):
            f = x[i]
            self.flush(ws, f, self.now)
            self.vis_t[f] = self.now
            self.vis_a[f] = a
            slot[i] = f

    def append(self, k: int, c: float) -> None:
        """Table k's update coefficient of step ``now`` (``c = alpha delta`` or ``beta delta_phi``):
        ``P[k][now] = c`` at a block start (``now % Lb == 0``), else ``P[k][now - 1] + c * pow[now % Lb]``."""
        s = self.now % self.Lb
        P = self.P[k]
        P[self.now % self.R] = c if s == 0 else P[(self.now - 1) % self.R] + c * self.pow[s]

    def end(self, ws, cut: bool) -> None:
        """End step ``now`` after every table's :meth:`append`: record a cut (Watkins' cut, episode end:
        ``cut_time[n_cuts % R] = now``, ``n_cuts += 1``); then expire the visits of step ``e = now - L + 1``
        (they got their last update): for each ``f`` in ``ring[(now + 1) % L]`` (slot order) with
        ``vis_t[f] == e``, :meth:`flush` with ``now_k = now + 1``; clear that ring slot to -1; ``now += 1``."""
        if cut:
            self.cut_time[self.n_cuts % self.R] = self.now
            self.n_cuts += 1
        e = self.now - self.L + 1
        slot = self.ring[(self.now + 1) % self.L]
        for i in range(len(slot)):
            f = slot[i]
            if f >= 0 and self.vis_t[f] == e:
                self.flush(ws, f, self.now + 1)
            slot[i] = -1
        self.now += 1

    def clear(self) -> None:
        """``e <- 0`` between steps (an episode start): a cut at step ``now - 1`` unless one is recorded there."""
        if self.now == 0:
            return
        if self.n_cuts > 0 and self.cut_time[(self.n_cuts - 1) % self.R] == self.now - 1:
            return
        self.cut_time[self.n_cuts % self.R] = self.now - 1
        self.n_cuts += 1

    def materialize(self, ws) -> None:
        """Add every live visit's pending update to ``ws`` (``now_k = now``) WITHOUT changing the trace state:
        ring slots of steps ``max(0, now - L + 1) .. now - 1`` oldest first, slot order within a step, each
        ``f`` with ``vis_t[f] == t``, tables k ascending. ``ws`` may be copies (the exact weights a caller reads
        mid-run, while the raw weights plus this state stay the persisted state), or the raw weights themselves
        at the end of a run (every trial's last step ended with a cut, so nothing is pending after it)."""
        for t in range(max(0, self.now - self.L + 1), self.now):
            slot = self.ring[t % self.L]
            for i in range(len(slot)):
                f = slot[i]
                if f >= 0 and self.vis_t[f] == t:
                    a = self.vis_a[f]
                    for k in range(self.K):
                        ws[k][a][f] = ws[k][a][f] + self.pending(k, f, self.now)
