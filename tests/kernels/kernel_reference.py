"""Plain numpy oracle of the agent-step contract (docs/architecture.md), one trial.

Written straight from the contract, with the spec's lazily applied traces (:mod:`lazy_reference`, checked
against dense traces ``e <- gamma lambda e`` in test_kernel_traces.py): their reads differ from dense traces
in the last bits, enough to flip exact ties of ``Q(x', a') == max Q(x', .)``, so the oracle reads as the
engines do. It shares only the scalar physics with the kernels (tested against gymnasium separately).
"""
from __future__ import annotations

import math

import numpy as np
from lazy_reference import LazyTraces

from pts_torchrl.facts.mappings import Mapping
from pts_torchrl.kernels.physics import env_step


def ref_features(s, n_tilings, n, lows, highs, offsets):
    """The contract's tile-coding formula, one state."""
    d = len(lows)
    feats = []
    for k in range(n_tilings):
        flat = 0
        for j in range(d):
            z = (min(max(s[j], lows[j]), highs[j]) - lows[j]) * (n / (highs[j] - lows[j]))
            c = min(math.floor(z + offsets[k][j]), n)
            flat += c * (n + 1) ** j
        feats.append(k * (n + 1) ** d + flat)
    return np.array(feats)


def q_values(w, x):
    out = np.zeros(w.shape[0])
    for a in range(w.shape[0]):
        for f in x:
            out[a] += w[a, f]
    return out


def lin(w, x, a):
    """``sum_k w[a, x_k]`` in tiling order (the kernels' summation order)."""
    acc = 0.0
    for f in x:
        acc += w[a, f]
    return acc


def pick(cum, u):
    return next((i for i, c in enumerate(cum) if u < c), len(cum) - 1)


def tie_pick(q, u_tie):
    ties = [a for a in range(len(q)) if q[a] == q.max()]
    return ties[min(math.floor(u_tie * len(ties)), len(ties) - 1)]


class RefSource:
    """Greedy source policy on a linear Q with chi_S / chi_A / rho_A."""

    def __init__(self, w, tiles, mapping):
        self.w, self.tiles, self.m = w, tiles, mapping

    def q(self, s, alt):
        t = self.tiles
        s_src = [s[j] for j in self.m.chi_dims[alt]]
        return q_values(self.w, ref_features(s_src, t.n_tilings, t.n, t.lows, t.highs, t.offsets))

    def r_pi(self, s, a):
        vals = []
        for i in range(len(self.m.chi_dims)):
            q = self.q(s, i)
            vals.append(1.0 if q[self.m.chi_a[a]] == q.max() else 0.0)
        return sum(vals) / len(vals)

    def reuse(self, s, u):
        alt = pick(self.m.chi_cum, u[1])
        a_src = tie_pick(self.q(s, alt), u[5])
        return int(self.m.rho_a[a_src][pick(self.m.rho_cum[a_src], u[2])])


class RefAgent:
    """One trial of the contract: ``step(u)`` with ``u`` the ``[2, 6]`` draws of one row."""

    def __init__(self, agent, b, theta, phi, psi, initial_u):
        """``agent``: the ``FusedAgent`` whose configuration to mirror (trial ``b``)."""
        self.env, self.t_, self.lp, self.sh = agent.env, agent.env.tiles, agent.learner, agent.shaping
        self.use_ppr, self.decay = agent.ppr_decay is not None, agent.ppr_decay
        self.src = RefSource(agent.source.weights[b], agent.source.tiles, Mapping(*agent.source[2:]))
        self.start = agent.env.start[b].copy()
        self.w = theta.astype(np.float64).copy()
        self.phi = phi.astype(np.float64).copy()
        n_active, gl, thr = self.t_.n_tilings, self.lp.gamma * self.lp.lmbda, self.lp.trace_threshold
        self.shared = self.sh.mode == 1 and self.lp.sarsa
        self.tr = LazyTraces(self.w.shape[1], n_active, gl, thr, 2 if self.shared else 1)
        self.tr_phi = LazyTraces(self.w.shape[1], n_active, gl, thr, 1)
        self.psi = psi
        self.s = self.start.copy()
        self.x = self.feats(self.s)
        self.t = 0
        self.ret = 0.0
        self.steps, self.returns = [], []
        self.a = self.behave(self.s, self.x, self.q(self.x), initial_u)

    def q(self, x):
        out = [0.0] * self.w.shape[0]
        self.tr.values(self.w, 0, list(x), self.tr.now, out)
        return np.array(out)

    def phi_values(self, x):
        out = [0.0] * self.w.shape[0]
        if self.shared:
            self.tr.values(self.phi, 1, list(x), self.tr.now, out)
        else:
            self.tr_phi.values(self.phi, 0, list(x), self.tr_phi.now, out)
        return np.array(out)

    def feats(self, s):
        t = self.t_
        return ref_features(s, t.n_tilings, t.n, t.lows, t.highs, t.offsets)

    def potential_all(self, s, x):
        if self.sh.mode == 1:
            return self.phi_values(x)
        return np.array([self.src.r_pi(s, a) for a in range(self.w.shape[0])])

    def behave(self, s, x, q, u):
        if self.lp.corrected_selection and self.sh.mode in (1, 2):
            q = q + self.potential_all(s, x)
        if self.use_ppr and u[0] < self.psi:
            return self.src.reuse(s, u)
        if u[3] < self.lp.epsilon:
            return min(math.floor(u[4] * len(q)), len(q) - 1)
        return tie_pick(q, u[5])

    def pot_state(self, s):
        return self.sh.scale * (math.pi - abs(s[self.sh.dim]))

    def step(self, u):
        lp, sh, gamma = self.lp, self.sh, self.lp.gamma
        s, x, a = self.s, self.x, self.a
        s2 = s.copy()
        r, term = env_step(self.env.kind, s2, a, self.env.params)
        self.t += 1
        trunc = self.t >= self.env.cap and not term
        done = term or trunc
        x2 = self.feats(s2)
        q2 = self.q(x2)
        a2 = self.behave(s2, x2, q2, u[0])
        greedy = q2[a2] == q2.max()
        c = 0.0 if term else 1.0
        xl, x2l = list(x), list(x2)
        tr, ws = self.tr, ([self.w, self.phi] if self.shared else [self.w])
        f_shape = 0.0
        if self.shared:  # one trace structure, Q table 0 and Phi table 1
            tr.begin()
            tr.visit(ws, xl, a)
            phi_sa = tr.value(self.phi, 1, xl, a, tr.now)
            step_phi = sh.beta * (-self.src.r_pi(s, a) + gamma * c * tr.value(self.phi, 1, x2l, a2, tr.now) - phi_sa)
            tr.append(1, step_phi)
            f_shape = gamma * c * tr.value(self.phi, 1, x2l, a2, tr.now + 1) - phi_sa
        elif sh.mode == 1:
            pt = self.tr_phi
            pt.begin()
            pt.visit([self.phi], xl, a)
            phi_sa = pt.value(self.phi, 0, xl, a, pt.now)
            delta_phi = -self.src.r_pi(s, a) + gamma * c * pt.value(self.phi, 0, x2l, a2, pt.now) - phi_sa
            pt.append(0, sh.beta * delta_phi)
            f_shape = gamma * c * pt.value(self.phi, 0, x2l, a2, pt.now + 1) - phi_sa
            pt.end([self.phi], done)
        elif sh.mode == 2:
            f_shape = gamma * c * self.src.r_pi(s2, a2) - self.src.r_pi(s, a)
        elif sh.mode == 3:
            f_shape = gamma * c * self.pot_state(s2) - self.pot_state(s)
        if not self.shared:
            tr.begin()
            tr.visit(ws, xl, a)
        q_sa = tr.value(self.w, 0, xl, a, tr.now)
        target = q2[a2] if lp.sarsa else q2.max()
        tr.append(0, lp.alpha * ((r + f_shape) + (gamma * c) * target - q_sa))
        tr.end(ws, done or (not lp.sarsa and not greedy))
        self.ret += r
        if done:
            self.steps.append(self.t)
            self.returns.append(self.ret)
            self.t, self.ret = 0, 0.0
            if self.use_ppr:
                self.psi *= self.decay
            s2 = self.start.copy()
            x2 = self.feats(s2)
            a2 = self.behave(s2, x2, self.q(x2), u[1])
        self.s, self.x, self.a = s2, x2, a2

    def exact_weights(self):
        """``w`` and ``phi`` with the traces' pending updates applied (copies)."""
        w, phi = self.w.copy(), self.phi.copy()
        self.tr.materialize([w, phi] if self.shared else [w])
        if self.sh.mode == 1 and not self.shared:
            self.tr_phi.materialize([phi])
        return w, phi
