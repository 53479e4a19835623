"""The fused online agent loop: all B trials at once, one numba thread per trial (``prange``).

Each trial runs the agent-step contract of docs/architecture.md over its rows of the draws chunk:

1. ``s', r, term = env(s, a)``; ``t += 1``; ``trunc = t >= cap and not term``; ``done = term or trunc``.
2. ``x' = features(s')``; ``q' = Q(x', .)`` before any update of this step.
3. ``a' = behaviour(q', s', u[0])``; ``greedy = q'[a'] == max q'``.
4. Shaping ``F`` (Brys et al. 2015): dynamic Phi learned by SARSA(lambda) on ``-R_pi`` with step beta,
   ``delta_phi = -R_pi(s, a) + gamma c Phi(x', a') - Phi(x, a)``, ``F = gamma c Phi_new(x', a') - Phi(x, a)``
   (with SARSA(lambda) Phi's traces equal Q's at every step, so one trace structure serves both tables);
   static ``F = gamma c R_pi(s', a') - R_pi(s, a)``; state potential ``F = gamma c P(s') - P(s)`` with
   ``P(s) = scale (pi - |s_dim|)``; ``c = 1 - term``.
5. ``delta = r + F + gamma c target - Q(x, a)`` with ``target = max q'`` (Watkins 1989 Q(lambda)) or
   ``q'[a']`` (SARSA(lambda), Rummery & Niranjan 1994); replacing traces (Singh & Sutton 1996);
   ``theta += alpha delta e``; cut if ``done`` or (Watkins and not greedy), else decay by ``gamma lambda``.
6. Metrics: steps and environment return per episode.
7. If done: ``psi *= decay``, reset to the copy's start, ``a' = behaviour(Q(x0, .), s0, u[1])``.

Under the authors' ending (``LearnerParams.episode_end``, docs/authors_code.md) ``c = 1`` on every step,
the cap ends an episode as a failure does, step 5 ends with :func:`~pts_torchrl.kernels.step.authors_episode_end`
and Phi's traces are never cut.

The traces are applied lazily (:mod:`pts_torchrl.kernels.traces`): every read of Q or Phi adds the
pending updates (``values(..., now)``), and ``theta``/``phi`` are exact only after ``materialize``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.behaviour import SourceParams, behave, max_value, r_pi_all
from pts_torchrl.kernels.physics import env_step
from pts_torchrl.kernels.step import (
    EPISODE_END_STANDARD, SHAPING_DYNAMIC, SHAPING_STATE, SHAPING_STATIC, shape_and_update, shares_phi_traces,
)
from pts_torchrl.kernels.tiles import TileParams, tile_features
from pts_torchrl.kernels.traces import NOW, LazyTraces, trial_traces, values
from pts_torchrl.facts.draw_slots import NEXT, RESET

class EnvParams(NamedTuple):
    env: int  # physics.MC2D | MC3D | CART_POLE
    cap: int  # episode cap (truncation)
    params: np.ndarray  # physics.env_params(env)
    start: np.ndarray  # [B, d] float64 start state of every copy


class LearnerParams(NamedTuple):
    sarsa: bool  # False: Watkins Q(lambda)
    alpha: float
    gamma: float
    lmbda: float
    epsilon: float
    trace_threshold: float
    corrected_selection: bool  # greedy choice on Q + Phi (dynamic or static PTS)
    episode_end: int  # step.EPISODE_END_*


class ShapingParams(NamedTuple):
    mode: int  # SHAPING_*
    beta: float  # dynamic Phi step size
    scale: float  # state potential scale
    dim: int  # state potential dimension (Cart Pole theta: 2)


class Scratch(NamedTuple):
    s_src: np.ndarray
    x_src: np.ndarray
    q_src: np.ndarray


@nb.njit(cache=CACHE)
def _scratch(src):
    return Scratch(
        np.empty(src.chi_dims.shape[1]),
        np.empty(src.tiles.n_tilings, np.int64),
        np.empty(src.weights.shape[1]),
    )


@leaf
def _selection(q, pot, s, x, pw, tr, ptr, shaping, lp, src, w_src, sc, out):
    """Values the greedy choice uses: ``q``, or ``q + Phi(x, .)`` when corrected (dynamic or static PTS); a
    dynamic Phi is read through its traces (``tr``'s table 1 when shared, :func:`shares_phi_traces`, else ``ptr``)."""
    if not lp.corrected_selection or shaping.mode not in (SHAPING_DYNAMIC, SHAPING_STATIC):
        for a in range(q.shape[0]):
            out[a] = q[a]
        return
    if shares_phi_traces(shaping.mode, lp.sarsa, lp.episode_end):
        values(tr, pw, 1, x, tr.clock[NOW], pot)
    elif shaping.mode == SHAPING_DYNAMIC:
        values(ptr, pw, 0, x, ptr.clock[NOW], pot)
    else:
        r_pi_all(src, w_src, s, sc.s_src, sc.x_src, sc.q_src, pot)
    for a in range(q.shape[0]):
        out[a] = q[a] + pot[a]


@leaf
def _state_potential(shaping, s):
    return shaping.scale * (math.pi - abs(s[shaping.dim]))


@nb.njit(cache=CACHE)
def _run_trial(b, envp, tiles, lp, shaping, src, use_ppr, ppr_decay, state, action, t, ret, episodes,
               theta, tr, phi, ptr, psi, pot0, draws, cursor, max_episodes, steps_out, returns_out):
    n_rows = draws.shape[0]
    c = cursor[b]
    ep = episodes[b]
    if c >= n_rows or ep >= max_episodes:
        return
    n_actions = theta.shape[1]
    dynamic = shaping.mode == SHAPING_DYNAMIC
    static = shaping.mode == SHAPING_STATIC
    standard = lp.episode_end == EPISODE_END_STANDARD
    s = state[b].copy()
    s_next = np.empty_like(s)
    x = np.empty(tiles.n_tilings, np.int64)
    x_next = np.empty_like(x)
    q_next = np.empty(n_actions)
    q_sel = np.empty(n_actions)
    pot = np.empty(n_actions)
    r_s = np.empty(n_actions)
    r_n = np.empty(n_actions)
    sc = _scratch(src)
    w_src = src.weights[b]
    w = theta[b]
    pw = phi[b]
    trb = trial_traces(tr, b)
    ptrb = trial_traces(ptr, b)
    a = action[b]
    tb = t[b]
    rb = ret[b]
    ps = psi[b]
    tile_features(tiles, s, x)
    while c < n_rows and ep < max_episodes:
        u = draws[c, b]
        s_next[:] = s
        r, term = env_step(envp.env, s_next, a, envp.params)
        tb += 1
        done = term or tb >= envp.cap
        cont = 0.0 if term and standard else 1.0
        tile_features(tiles, s_next, x_next)
        values(trb, w, 0, x_next, trb.clock[NOW], q_next)
        _selection(q_next, pot, s_next, x_next, pw, trb, ptrb, shaping, lp, src, w_src, sc, q_sel)
        a_next = behave(q_sel, s_next, u[NEXT], lp.epsilon, use_ppr, ps, src, w_src, sc.s_src, sc.x_src, sc.q_src)
        greedy = q_next[a_next] == max_value(q_next)
        if dynamic or static:
            r_pi_all(src, w_src, s, sc.s_src, sc.x_src, sc.q_src, r_s)
        if static:
            r_pi_all(src, w_src, s_next, sc.s_src, sc.x_src, sc.q_src, r_n)
        elif shaping.mode == SHAPING_STATE:
            r_s[:] = _state_potential(shaping, s)
            r_n[:] = _state_potential(shaping, s_next)
        shape_and_update(w, pw, trb, ptrb, x, a, x_next, a_next, r, cont, done, tb == 1, greedy, q_next, r_s, r_n,
                         pot0[b:b + 1], shaping.mode, shaping.beta, lp)
        rb += r
        if done:
            steps_out[b, ep] = tb
            returns_out[b, ep] = rb
            ep += 1
            tb = 0
            rb = 0.0
            if use_ppr:
                ps *= ppr_decay
            s_next[:] = envp.start[b]
            tile_features(tiles, s_next, x_next)
            values(trb, w, 0, x_next, trb.clock[NOW], q_next)
            _selection(q_next, pot, s_next, x_next, pw, trb, ptrb, shaping, lp, src, w_src, sc, q_sel)
            a_next = behave(q_sel, s_next, u[RESET], lp.epsilon, use_ppr, ps, src, w_src, sc.s_src, sc.x_src,
                            sc.q_src)
        s, s_next = s_next, s
        x, x_next = x_next, x
        a = a_next
        c += 1
    state[b, :] = s
    action[b] = a
    t[b] = tb
    ret[b] = rb
    episodes[b] = ep
    cursor[b] = c
    psi[b] = ps


@nb.njit(cache=CACHE, parallel=True)
def run_chunk_kernel(envp, tiles, lp, shaping, src, use_ppr, ppr_decay, state, action, t, ret, episodes,
                     theta, tr, phi, ptr, psi, pot0, draws, cursor, max_episodes, steps_out, returns_out):
    """Advance every trial over its remaining rows of ``draws`` ``[T, B, 2, 6]`` or until ``max_episodes``.

    Numba's parallel regions take no tuples holding arrays, so the tuples are unpacked here and rebuilt
    per trial.
    """
    e0, e1, e2, e3 = envp
    k0, k1, k2, k3, k4, k5 = tiles
    s0, s1, s2, s3, s4, s5, s6 = src
    j0, j1, j2, j3, j4, j5 = s1
    q0, q1, q2, q3, q4, q5, q6, q7 = tr
    p0, p1, p2, p3, p4, p5, p6, p7 = ptr
    for b in nb.prange(state.shape[0]):
        _run_trial(b, EnvParams(e0, e1, e2, e3), TileParams(k0, k1, k2, k3, k4, k5), lp, shaping,
                   SourceParams(s0, TileParams(j0, j1, j2, j3, j4, j5), s2, s3, s4, s5, s6), use_ppr, ppr_decay,
                   state, action, t, ret, episodes, theta, LazyTraces(q0, q1, q2, q3, q4, q5, q6, q7),
                   phi, LazyTraces(p0, p1, p2, p3, p4, p5, p6, p7), psi, pot0, draws, cursor, max_episodes, steps_out, returns_out)


@nb.njit(cache=CACHE)
def _initial_action(b, tiles, lp, shaping, src, use_ppr, state, action, theta, tr, phi, ptr, psi, draws):
    n_actions = theta.shape[1]
    s = state[b].copy()
    x = np.empty(tiles.n_tilings, np.int64)
    q = np.empty(n_actions)
    q_sel = np.empty(n_actions)
    pot = np.empty(n_actions)
    sc = _scratch(src)
    tile_features(tiles, s, x)
    trb = trial_traces(tr, b)
    ptrb = trial_traces(ptr, b)
    values(trb, theta[b], 0, x, trb.clock[NOW], q)
    _selection(q, pot, s, x, phi[b], trb, ptrb, shaping, lp, src, src.weights[b], sc, q_sel)
    action[b] = behave(q_sel, s, draws[b], lp.epsilon, use_ppr, psi[b], src, src.weights[b], sc.s_src, sc.x_src,
                       sc.q_src)


@nb.njit(cache=CACHE)
def initial_action_kernel(tiles, lp, shaping, src, use_ppr, state, action, theta, tr, phi, ptr, psi, draws):
    """``action[b] = behaviour(Q(x(s_b), .), s_b, draws[b])`` for the current state of every trial."""
    for b in range(state.shape[0]):
        _initial_action(b, tiles, lp, shaping, src, use_ppr, state, action, theta, tr, phi, ptr, psi, draws)
