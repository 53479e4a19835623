"""Steps 4 and 5 of the agent-step contract (docs/architecture.md), shared by every fused loop.

The classic-control loop (:mod:`pts_torchrl.kernels.agent`) and the Mario loop
(:mod:`pts_torchrl.kernels.mario_agent`) differ in their env, features and source policy; once a
trial's ``x, a, r, x', a'`` and the potentials are known, both call :func:`shape_and_update`. The
traces are touched only through :mod:`pts_torchrl.kernels.traces`, so another trace structure slots
in there.
"""
from __future__ import annotations

from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.behaviour import linear_value, max_value
from pts_torchrl.kernels.traces import (
    trace_replace, trace_update_cut, trace_update_cut2, trace_update_decay, trace_update_decay2, value_after_update,
)

SHAPING_NONE = 0
SHAPING_DYNAMIC = 1  # PTS with Phi learned on -R_pi
SHAPING_STATIC = 2  # PTS with Phi = R_pi (the paper's Eq. 2)
SHAPING_STATE = 3  # a static state potential (Cart Pole source)


@leaf
def q_update(w, pw, feat, act, val, pos, count, x, a, reward, discount, q_next, a_next, greedy, done, shared,
             step_phi, gl, lp):
    """Step 5: the Q(lambda) / SARSA(lambda) update; returns the new trace count.

    Replace the traces of ``(x, a)`` (unless ``shared``: SARSA + dynamic PTS, whose Phi update already
    did), ``delta = reward + discount target - Q(x, a)`` with ``target = Q(x', a')`` (SARSA, Rummery &
    Niranjan 1994) or ``max Q(x', .)`` (Watkins 1989), ``w += alpha delta e`` (and ``pw += step_phi e``
    when shared), then cut the traces at an episode end or after a non-greedy ``a'`` (Watkins), else
    decay them by ``gl`` (replacing traces, Singh & Sutton 1996).
    """
    q_sa = linear_value(w, x, a)
    if not shared:
        count = trace_replace(feat, act, val, pos, count, x, a)
    target = q_next[a_next] if lp.sarsa else max_value(q_next)
    step = lp.alpha * (reward + discount * target - q_sa)
    if shared and done:
        return trace_update_cut2(w, pw, feat, act, val, pos, count, step, step_phi)
    if shared:
        return trace_update_decay2(w, pw, feat, act, val, pos, count, step, step_phi, gl, lp.trace_threshold)
    if done or not (lp.sarsa or greedy):
        return trace_update_cut(w, feat, act, val, pos, count, step)
    return trace_update_decay(w, feat, act, val, pos, count, step, gl, lp.trace_threshold)


@leaf
def shape_and_update(w, pw, tmp, feat, act, val, pos, count, pfeat, pact, pval, ppos, pcount, x, a, x_next, a_next,
                     r, cont, done, greedy, q_next, pot, pot_next, mode, beta, lp):
    """Steps 4-5 for one trial: the shaping reward F, Phi's update, then Q's; returns ``(count, pcount)``.

    ``c = cont = 1 - terminated``. Dynamic PTS (Brys et al. 2015; Harutyunyan et al. 2015), ``pot[a] =
    R_pi(s, a)``: ``delta_phi = -R_pi(s, a) + gamma c Phi(x', a') - Phi(x, a)``, ``Phi += beta delta_phi
    e_phi`` and ``F = gamma c Phi_new(x', a') - Phi(x, a)``; with SARSA(lambda) Phi's traces are Q's
    (``feat``...; one pass updates both tables), else Phi keeps its own (``pfeat``...). Static PTS or a
    state potential, ``pot = Phi(s, .)``, ``pot_next = Phi(s', .)``: ``F = gamma c pot_next[a'] - pot[a]``.
    Then :func:`q_update` on ``r + F``.
    """
    gamma = lp.gamma
    gl = gamma * lp.lmbda
    shared = mode == SHAPING_DYNAMIC and lp.sarsa
    f_shape = 0.0
    step_phi = 0.0
    if shared:
        phi_sa = linear_value(pw, x, a)
        count = trace_replace(feat, act, val, pos, count, x, a)
        step_phi = beta * (-pot[a] + gamma * cont * linear_value(pw, x_next, a_next) - phi_sa)
        phi_next = value_after_update(pw, x_next, a_next, act, val, pos, step_phi, tmp)
        f_shape = gamma * cont * phi_next - phi_sa
    elif mode == SHAPING_DYNAMIC:
        phi_sa = linear_value(pw, x, a)
        pcount = trace_replace(pfeat, pact, pval, ppos, pcount, x, a)
        delta_phi = -pot[a] + gamma * cont * linear_value(pw, x_next, a_next) - phi_sa
        pcount = trace_update_decay(pw, pfeat, pact, pval, ppos, pcount, beta * delta_phi, gl, lp.trace_threshold)
        f_shape = gamma * cont * linear_value(pw, x_next, a_next) - phi_sa
    elif mode == SHAPING_STATIC or mode == SHAPING_STATE:
        f_shape = gamma * cont * pot_next[a_next] - pot[a]
    count = q_update(w, pw, feat, act, val, pos, count, x, a, r + f_shape, gamma * cont, q_next, a_next, greedy,
                     done, shared, step_phi, gl, lp)
    return count, pcount
