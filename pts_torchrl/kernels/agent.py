"""The fused online agent loop, written once for every env: B trials, each advanced over its rows of a draws chunk.

The loop is generic over an env kernel (:mod:`pts_torchrl.kernels.env_kernel`: classic control, Mario) and a
source record (:mod:`pts_torchrl.kernels.sources`); numba compiles it per record type. Each trial runs the
agent-step contract of docs/architecture.md over its rows of the draws chunk:

1. ``s', r, term = env(s, a)``; ``t += 1``; ``trunc = t >= cap and not term``; ``done = term or trunc``
   (``cap``: the env kernel's).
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
7. If done: ``psi *= decay`` (several sources: the ended episode's return folded into its source's gain, the
   next episode's source chosen), reset to the copy's start, ``a' = behaviour(Q(x0, .), s0, u[1])``.

Under the authors' ending (``LearnerParams.episode_end``, docs/authors_code.md) ``c = 1`` on every step,
the cap ends an episode as a failure does, step 5 ends with :func:`~pts_torchrl.kernels.step.authors_episode_end`
and Phi's traces are never cut.

The trials are independent: :func:`run_trials` (compiled ``nogil``) advances a range of them, and
:class:`~pts_torchrl.kernels.fused.FusedAgent` runs the ranges on threads. The traces are applied lazily
(:mod:`pts_torchrl.kernels.traces`): every read of Q or Phi adds the pending updates (``values(..., now)``),
and ``theta``/``phi`` are exact only after ``materialize``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.facts.draw_slots import NEXT, RESET
from pts_torchrl.kernels._jit import inlined_leaf, leaf
from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels.behaviour import behave, max_value, r_pi_all
from pts_torchrl.kernels.env_kernel import (
    features, n_active, observation, observation_size, open_trial, previous_observation, reset, step,
)
from pts_torchrl.kernels.sources import library_choose, library_record, source_scratch
from pts_torchrl.kernels.step import (
    EPISODE_END_STANDARD, SHAPING_DYNAMIC, SHAPING_STATE, SHAPING_STATIC, shape_and_update, shares_phi_traces,
)
from pts_torchrl.kernels.trace_kinds import NOW, trial_traces, values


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


class Tables(NamedTuple):
    """What the loop learns, for B trials (``theta``/``phi`` exact with the traces' pending updates added)."""

    theta: np.ndarray  # [B, A, F]
    traces: object  # LazyTraces | AccumulatingTraces: Q's (and Phi's, table 1, when shared)
    phi: np.ndarray  # [B, A, F] (dynamic PTS) or [B, 1, 1]
    phi_traces: object  # the same kind: Phi's own, or a stand-in
    psi: np.ndarray  # [B] float64, PPR reuse probability
    initial_potential: np.ndarray  # [B] float64 (authors' ending)
    library: object  # LibraryState: PPR's choice among several sources


class Counters(NamedTuple):
    """Per-trial progress: the action chosen for the current state, the episode's step and return, finished
    episodes, the next row of the draws chunk."""

    action: np.ndarray  # [B] int64
    t: np.ndarray  # [B] int64
    ret: np.ndarray  # [B] float64
    episodes: np.ndarray  # [B] int64
    cursor: np.ndarray  # [B] int64


@inlined_leaf
def _selection(q, pot, obs, x, pw, tr, ptr, shaping, lp, src, w_src, sc, out):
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
        r_pi_all(src, w_src, obs, sc, pot)
    for a in range(q.shape[0]):
        out[a] = q[a] + pot[a]


@leaf
def _state_potential(shaping, obs):
    """``P(s) = scale (pi - |s_dim|)`` (the Cart Pole source's potential)."""
    return shaping.scale * (math.pi - abs(obs[shaping.dim]))


@inlined_leaf
def _choose(obs, x, q, q_sel, pot, w, pw, w_src, lp, shaping, src, sc, use_ppr, ps, trb, ptrb, u):
    """``a = behaviour(Q(x, .), s, u)`` for the trial's current state ``s`` with features ``x`` and observation
    ``obs`` (the trial's tables ``w``, ``pw``, ``w_src`` passed as views made once: a view made per step costs its
    reference counting); ``q`` keeps ``Q(x, .)``."""
    values(trb, w, 0, x, trb.clock[NOW], q)
    _selection(q, pot, obs, x, pw, trb, ptrb, shaping, lp, src, w_src, sc, q_sel)
    return behave(q_sel, obs, u, lp.epsilon, use_ppr, ps, src, w_src, sc)


class Scratch(NamedTuple):
    """One trial's buffers for a chunk: the features of ``s`` and ``s'``, ``Q(x', .)``, the selection values, a
    potential row and the potentials of ``s`` and ``s'``."""

    x: np.ndarray  # [n_active] int64
    x_next: np.ndarray
    q_next: np.ndarray  # [A] float64
    q_sel: np.ndarray
    pot: np.ndarray
    r_s: np.ndarray
    r_n: np.ndarray
    obs: np.ndarray  # [observation_size] float64: the observation of s'
    obs_prev: np.ndarray  # of s


@nb.njit(cache=CACHE)
def _run_trial(b, env, lp, shaping, src, use_ppr, ppr_decay, ct, tab, draws, max_episodes, steps_out, returns_out):
    """Trial ``b``'s chunk: its views and buffers made here (reference-counted), the steps in :func:`_advance`."""
    if ct.cursor[b] >= draws.shape[0] or ct.episodes[b] >= max_episodes:
        return
    n_actions = tab.theta.shape[1]
    x = np.empty(n_active(env), np.int64)
    buf = Scratch(x, np.empty_like(x), np.empty(n_actions), np.empty(n_actions), np.empty(n_actions),
                  np.empty(n_actions), np.empty(n_actions), np.empty(observation_size(env)),
                  np.empty(observation_size(env)))
    _advance(b, env, open_trial(env, b), lp, shaping, src, source_scratch(src, tab.library, b), buf, tab.theta[b],
             tab.phi[b], src.weights[b], trial_traces(tab.traces, b), trial_traces(tab.phi_traces, b),
             tab.initial_potential[b:b + 1], use_ppr, ppr_decay, ct, tab, draws, max_episodes, steps_out, returns_out)


@leaf
def _advance(b, env, trial, lp, shaping, src, sc, buf, w, pw, w_src, trb, ptrb, pot0, use_ppr, ppr_decay, ct, tab,
             draws, max_episodes, steps_out, returns_out):
    """The steps of trial ``b`` over its rows ``cursor[b]:T``, compiled without reference counting: every record
    field read per step (an env's dozens of arrays) is then free."""
    n_rows = draws.shape[0]
    c = ct.cursor[b]
    ep = ct.episodes[b]
    dynamic = shaping.mode == SHAPING_DYNAMIC
    static = shaping.mode == SHAPING_STATIC
    standard = lp.episode_end == EPISODE_END_STANDARD
    x, x_next, q_next, q_sel, pot, r_s, r_n, obs_buf, prev_buf = buf
    a = ct.action[b]
    tb = ct.t[b]
    rb = ct.ret[b]
    ps = tab.psi[b]
    features(env, trial, x)
    while c < n_rows and ep < max_episodes:
        u = draws[c, b]
        r, term = step(env, trial, a)
        tb += 1
        done = term or tb >= env.cap
        cont = 0.0 if term and standard else 1.0
        features(env, trial, x_next)
        obs_next = observation(env, trial, x_next, obs_buf)
        a_next = _choose(obs_next, x_next, q_next, q_sel, pot, w, pw, w_src, lp, shaping, src, sc, use_ppr, ps, trb,
                         ptrb, u[NEXT])
        greedy = q_next[a_next] == max_value(q_next)
        obs = previous_observation(env, trial, x, prev_buf)
        if dynamic or static:
            r_pi_all(src, w_src, obs, sc, r_s)
        if static:
            r_pi_all(src, w_src, obs_next, sc, r_n)
        elif shaping.mode == SHAPING_STATE:
            p_s, p_n = _state_potential(shaping, obs), _state_potential(shaping, obs_next)
            for k in range(r_s.shape[0]):
                r_s[k] = p_s
                r_n[k] = p_n
        shape_and_update(w, pw, trb, ptrb, x, a, x_next, a_next, r, cont, done, tb == 1, greedy, q_next, r_s, r_n,
                         pot0, shaping.mode, shaping.beta, lp)
        rb += r
        if done:
            steps_out[b, ep] = tb
            returns_out[b, ep] = rb
            ep += 1
            if use_ppr:
                library_record(src, sc, rb)
                ps *= ppr_decay
                library_choose(src, sc, ep)
            tb = 0
            rb = 0.0
            reset(env, trial, b)
            features(env, trial, x_next)
            a_next = _choose(observation(env, trial, x_next, obs_buf), x_next, q_next, q_sel, pot, w, pw, w_src, lp,
                             shaping, src, sc, use_ppr, ps, trb, ptrb, u[RESET])
        x, x_next = x_next, x
        a = a_next
        c += 1
    ct.action[b] = a
    ct.t[b] = tb
    ct.ret[b] = rb
    ct.episodes[b] = ep
    ct.cursor[b] = c
    tab.psi[b] = ps


@nb.njit(cache=CACHE, nogil=True)
def run_trials(first, stop, env, lp, shaping, src, use_ppr, ppr_decay, ct, tab, draws, max_episodes, steps_out,
               returns_out):
    """Advance trials ``first:stop`` over their remaining rows of ``draws`` ``[T, B, 2, 6]`` or until
    ``max_episodes``; the GIL released, so ranges of trials run on threads."""
    for b in range(first, stop):
        _run_trial(b, env, lp, shaping, src, use_ppr, ppr_decay, ct, tab, draws, max_episodes, steps_out,
                   returns_out)


@leaf
def _initial_action(b, env, trial, lp, shaping, src, sc, use_ppr, ct, tab, w, pw, w_src, trb, ptrb, draws, x, q, q_sel,
                    pot, obs):
    """Trial ``b``'s first action (several sources: its first episode's source chosen first). The scratch ``sc``
    comes as an argument: numba 0.68 lost loop writes to the arrays of a record made by an inlined call in the
    same function."""
    if use_ppr:
        library_choose(src, sc, ct.episodes[b])
    features(env, trial, x)
    ct.action[b] = _choose(observation(env, trial, x, obs), x, q, q_sel, pot, w, pw, w_src, lp, shaping, src, sc,
                           use_ppr, tab.psi[b], trb, ptrb, draws[b])


@nb.njit(cache=CACHE)
def initial_action_kernel(env, lp, shaping, src, use_ppr, ct, tab, draws):
    """``action[b] = behaviour(Q(x(s_b), .), s_b, draws[b])`` for the current state of every trial."""
    n_actions = tab.theta.shape[1]
    x = np.empty(n_active(env), np.int64)
    q = np.empty(n_actions)
    q_sel = np.empty(n_actions)
    pot = np.empty(n_actions)
    obs = np.empty(observation_size(env))
    for b in range(ct.action.shape[0]):
        _initial_action(b, env, open_trial(env, b), lp, shaping, src, source_scratch(src, tab.library, b), use_ppr,
                        ct, tab, tab.theta[b], tab.phi[b], src.weights[b], trial_traces(tab.traces, b),
                        trial_traces(tab.phi_traces, b), draws, x, q, q_sel, pot, obs)
