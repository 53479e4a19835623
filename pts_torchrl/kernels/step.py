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

EPISODE_END_STANDARD = 0  # SPEC: terminal value 0, the cap a truncation, traces cut at the end
EPISODE_END_FRAMEWORK = 1  # the authors' RL framework (Cart Pole, Mountain Car; docs/authors_code.md)
EPISODE_END_MARIO = 2  # the authors' Mario code (docs/authors_code.md)
EPISODE_END_IDS = {"standard": EPISODE_END_STANDARD, "framework": EPISODE_END_FRAMEWORK,
                   "mario_code": EPISODE_END_MARIO}


def episode_end_id(name: str) -> int:
    """The kernel id of an episode-end semantics (``standard``, ``framework``, ``mario_code``)."""
    if name not in EPISODE_END_IDS:
        raise ValueError(f"episode_end must be one of {sorted(EPISODE_END_IDS)}, got {name!r}")
    return EPISODE_END_IDS[name]


@leaf
def shares_phi_traces(mode, sarsa, episode_end):
    """Whether Phi's traces are Q's (one list for both tables): dynamic PTS, SARSA(lambda), ``standard`` ending.

    Under the authors' ending Q's traces take one more update and are cleared at an episode end while
    Phi's are kept, so Phi keeps its own list.
    """
    return mode == SHAPING_DYNAMIC and sarsa and episode_end == EPISODE_END_STANDARD


@leaf
def trace_update_keep(w, feat, act, val, pos, count, step):
    """``w[act, feat] += step * val`` with the traces left as they are (a decay by 1, nothing dropped)."""
    return trace_update_decay(w, feat, act, val, pos, count, step, 1.0, 0.0)


@leaf
def authors_episode_end(w, feat, act, val, pos, count, x_end, a_end, f_end, lp):
    """The extra update at an episode end of the authors' code (``QLambdaAgent.endEpisode``); returns 0.

    ``delta_end = F_end - Q(x_T, a_T)`` (reward 0, no bootstrap; ``Q`` after step T's update), then
    ``w += alpha delta_end gamma lambda e`` along step T's traces, not yet decayed (:func:`q_update`
    keeps them at an end): the framework's ``cmac.decay()`` then ``cmac.update``, except that the
    oldest entry, which the decay would drop, takes part at ``(gamma lambda)^L < trace_threshold``.
    The Mario code sets the trace of ``(x_T, a_T)`` to 1 before this update: ``w(x_T, a_T) += alpha
    delta_end`` too. Then ``e <- 0``.
    """
    step = lp.alpha * (f_end - linear_value(w, x_end, a_end))
    count = trace_update_cut(w, feat, act, val, pos, count, step * (lp.gamma * lp.lmbda))
    if lp.episode_end == EPISODE_END_MARIO:
        for k in range(x_end.shape[0]):
            w[a_end, x_end[k]] += step
    return count


@leaf
def q_update(w, pw, feat, act, val, pos, count, x, a, reward, discount, q_next, a_next, greedy, done, shared,
             step_phi, gl, lp):
    """Step 5: the Q(lambda) / SARSA(lambda) update; returns the new trace count.

    Replace the traces of ``(x, a)`` (unless ``shared``: SARSA + dynamic PTS, whose Phi update already
    did), ``delta = reward + discount target - Q(x, a)`` with ``target = Q(x', a')`` (SARSA, Rummery &
    Niranjan 1994) or ``max Q(x', .)`` (Watkins 1989), ``w += alpha delta e`` (and ``pw += step_phi e``
    when shared), then cut the traces after a non-greedy ``a'`` (Watkins) or at an episode end
    (``standard``; under the authors' ending they are kept for :func:`authors_episode_end`), else decay
    them by ``gl`` (replacing traces, Singh & Sutton 1996).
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
    standard = lp.episode_end == EPISODE_END_STANDARD
    if (done and standard) or not (lp.sarsa or greedy):
        return trace_update_cut(w, feat, act, val, pos, count, step)
    if done:
        return trace_update_keep(w, feat, act, val, pos, count, step)
    return trace_update_decay(w, feat, act, val, pos, count, step, gl, lp.trace_threshold)


@leaf
def shape_and_update(w, pw, tmp, feat, act, val, pos, count, pfeat, pact, pval, ppos, pcount, x, a, x_next, a_next,
                     r, cont, done, first, greedy, q_next, pot, pot_next, pot0, mode, beta, lp):
    """Steps 4-5 for one trial: the shaping reward F, Phi's update, then Q's; returns ``(count, pcount)``.

    ``c = cont = 1 - terminated``. Dynamic PTS (Brys et al. 2015; Harutyunyan et al. 2015), ``pot[a] =
    R_pi(s, a)``: ``delta_phi = -R_pi(s, a) + gamma c Phi(x', a') - Phi(x, a)``, ``Phi += beta delta_phi
    e_phi`` and ``F = gamma c Phi_new(x', a') - Phi(x, a)``; with SARSA(lambda) Phi's traces are Q's
    (``feat``...; one pass updates both tables), else Phi keeps its own (``pfeat``...). Static PTS or a
    state potential, ``pot = Phi(s, .)``, ``pot_next = Phi(s', .)``: ``F = gamma c pot_next[a'] - pot[a]``.
    Then :func:`q_update` on ``r + F``.

    Under the authors' ending (``lp.episode_end``, docs/authors_code.md) the caller passes ``cont = 1``
    (every step bootstraps, the cap is a terminal); the framework reads ``Phi(x, a)`` of an episode's
    ``first`` step after Phi's update; ``pot0[0]`` keeps that step's potential; at ``done``
    :func:`authors_episode_end` runs with ``F_end = gamma pot0 - P(x_T, a_T)`` (framework:
    ``PotentialBasedShaping.dummyShape``) or ``-P(x_T, a_T)`` (Mario: terminal potential 0), ``P`` the
    potential (Phi after step T's update, ``R_pi`` or the state potential; 0 without shaping).
    """
    gamma = lp.gamma
    gl = gamma * lp.lmbda
    shared = shares_phi_traces(mode, lp.sarsa, lp.episode_end)
    framework = lp.episode_end == EPISODE_END_FRAMEWORK
    p_end = 0.0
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
        if framework and first:
            phi_sa = linear_value(pw, x, a)
        p_end = linear_value(pw, x_next, a_next)
        f_shape = gamma * cont * p_end - phi_sa
        if first:
            pot0[0] = phi_sa
    elif mode == SHAPING_STATIC or mode == SHAPING_STATE:
        p_end = pot_next[a_next]
        f_shape = gamma * cont * p_end - pot[a]
        if first:
            pot0[0] = pot[a]
    count = q_update(w, pw, feat, act, val, pos, count, x, a, r + f_shape, gamma * cont, q_next, a_next, greedy,
                     done, shared, step_phi, gl, lp)
    if done and lp.episode_end != EPISODE_END_STANDARD:
        f_end = gamma * pot0[0] - p_end if framework else -p_end
        if mode == SHAPING_NONE:
            f_end = 0.0
        count = authors_episode_end(w, feat, act, val, pos, count, x_next, a_next, f_end, lp)
    return count, pcount
