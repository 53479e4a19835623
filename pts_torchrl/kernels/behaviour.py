"""Linear values, epsilon-greedy, R_pi and PPR for one trial (numba scalars), over any source record
(:mod:`pts_torchrl.kernels.sources`).

Draw slots: :mod:`pts_torchrl.facts.draw_slots` (``u_reuse``, ``u_chi``, ``u_rho``, ``u_explore``,
``u_action``, ``u_tie``).

- epsilon-greedy: ``u_explore < epsilon`` -> ``floor(u_action A)``; else the ``floor(u_tie n_ties)``-th
  maximising action in index order.
- PPR (Fernandez & Veloso 2006): ``u_reuse < psi`` -> ``rho_A(pi_src(chi_S(s)))``, the state-mapping
  alternative sampled with ``u_chi``, source ties broken with ``u_tie``, ``rho_A`` sampled with ``u_rho``.
- ``R_pi(s, a) = mean_i pi_src(chi_S,i(s), chi_A(a))``, ``pi_src`` = 1 on every tied greedy source action
  (Brys et al. 2015).
- An ambiguous mapping with cumulative probabilities ``c`` picks the first ``i`` with ``u < c_i``.
"""
from __future__ import annotations

import math

from pts_torchrl.kernels._dispatch import implements, protocol
from pts_torchrl.kernels._jit import inlined_leaf, leaf
from pts_torchrl.kernels.sources import TabularSource, TiledSource, source_values
from pts_torchrl.facts.draw_slots import U_ACTION, U_CHI, U_EXPLORE, U_REUSE, U_RHO, U_TIE


@inlined_leaf
def linear_value(w, x, a):
    """``sum_k w[a, x_k]``, summed in tiling order in float64."""
    acc = 0.0
    for k in range(x.shape[0]):
        acc += w[a, x[k]]
    return acc


@inlined_leaf
def max_value(q):
    m = q[0]
    for a in range(1, q.shape[0]):
        if q[a] > m:
            m = q[a]
    return m


@inlined_leaf
def greedy_tie(q, u_tie):
    """The ``floor(u_tie n_ties)``-th maximising action of ``q`` in index order."""
    m = max_value(q)
    n_ties = 0
    for a in range(q.shape[0]):
        if q[a] == m:
            n_ties += 1
    pick = min(int(math.floor(u_tie * n_ties)), n_ties - 1)
    for a in range(q.shape[0]):
        if q[a] == m:
            if pick == 0:
                return a
            pick -= 1
    return q.shape[0] - 1


@inlined_leaf
def epsilon_greedy(q, epsilon, u_explore, u_action, u_tie):
    if u_explore < epsilon:
        return min(int(math.floor(u_action * q.shape[0])), q.shape[0] - 1)
    return greedy_tie(q, u_tie)


@leaf
def pick_alternative(cum, u):
    """First ``i`` with ``u < cum[i]`` (the last one if rounding leaves none)."""
    for i in range(cum.shape[0]):
        if u < cum[i]:
            return i
    return cum.shape[0] - 1


@leaf
def pick_in_row(cum, row, u):
    """``pick_alternative(cum[row], u)`` without taking a view."""
    for i in range(cum.shape[1]):
        if u < cum[row, i]:
            return i
    return cum.shape[1] - 1


@protocol
def r_pi_all(src, w_src, obs, sc, out):
    """``out[a] = R_pi(s, a)`` for every target action ``a`` (``obs``: the env kernel's observation of ``s``)."""


@protocol
def ppr_action(src, w_src, obs, u, sc):
    """The reused action ``rho_A(pi_src(chi_S(s)))`` from draws ``u`` (slots ``u_chi``, ``u_rho``, ``u_tie``)."""


def _one_source_r_pi(src, w_src, obs, sc, out):
    """One source: the mean over its state alternatives of ``pi_src = 1`` on every tied greedy source action."""
    n_alt = src.chi_cum.shape[0]
    q_src = sc.q_src
    for a in range(out.shape[0]):
        out[a] = 0.0
    for i in range(n_alt):
        source_values(src, w_src, obs, i, sc)
        m = max_value(q_src)
        for a in range(out.shape[0]):
            if q_src[src.chi_a[a]] == m:
                out[a] += 1.0
    for a in range(out.shape[0]):
        out[a] /= n_alt


def _one_source_ppr_action(src, w_src, obs, u, sc):
    """One source: the sampled alternative, the source's tie-broken greedy action, a sampled ``rho_A``."""
    alt = pick_alternative(src.chi_cum, u[U_CHI])
    source_values(src, w_src, obs, alt, sc)
    a_src = greedy_tie(sc.q_src, u[U_TIE])
    return src.rho_a[a_src, pick_in_row(src.rho_cum, a_src, u[U_RHO])]


_one_source_r_pi, _one_source_ppr_action = leaf(_one_source_r_pi), leaf(_one_source_ppr_action)
for _record in (TiledSource, TabularSource):
    implements(r_pi_all, _record)(_one_source_r_pi)
    implements(ppr_action, _record)(_one_source_ppr_action)


@inlined_leaf
def behave(q_sel, obs, u, epsilon, use_ppr, psi, src, w_src, sc):
    """Behaviour action: PPR with probability ``psi`` (``u_reuse < psi``), else epsilon-greedy on ``q_sel``."""
    if use_ppr and u[U_REUSE] < psi:
        return ppr_action(src, w_src, obs, u, sc)
    return epsilon_greedy(q_sel, epsilon, u[U_EXPLORE], u[U_ACTION], u[U_TIE])
