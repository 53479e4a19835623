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
from pts_torchrl.kernels.traces import NOW, append, begin, end, value, visit

SHAPING_NONE = 0
SHAPING_DYNAMIC = 1  # PTS with Phi learned on -R_pi
SHAPING_STATIC = 2  # PTS with Phi = R_pi (the paper's Eq. 2)
SHAPING_STATE = 3  # a static state potential (Cart Pole source)


@leaf
def q_update(w, pw, tr, x, a, reward, discount, q_next, a_next, greedy, done, shared, lp):
    """Step 5: the Q(lambda) / SARSA(lambda) update on the lazily applied traces ``tr``.

    Replacing traces at ``(x, a)`` (unless ``shared``: SARSA + dynamic PTS, whose Phi step already visited),
    ``delta = reward + discount target - Q(x, a)`` with ``target = Q(x', a')`` (SARSA, Rummery & Niranjan
    1994) or ``max Q(x', .)`` (Watkins 1989), ``theta += alpha delta e`` (Phi's coefficient of a shared ``tr``
    is already appended), then a cut at an episode end or after a non-greedy ``a'`` (Watkins), else the decay by
    ``gamma lambda`` (replacing traces, Singh & Sutton 1996). ``Q(x, a)`` right after the visit is the stored
    sum (a visit of step ``now`` has nothing pending), so it is read without the traces.
    """
    if not shared:
        begin(tr)
        visit(tr, w, w, x, a)
    q_sa = linear_value(w, x, a)
    target = q_next[a_next] if lp.sarsa else max_value(q_next)
    append(tr, 0, lp.alpha * (reward + discount * target - q_sa))
    end(tr, w, pw, done or not (lp.sarsa or greedy))


@leaf
def shape_and_update(w, pw, tr, ptr, x, a, x_next, a_next, r, cont, done, greedy, q_next, pot, pot_next, mode, beta,
                     lp):
    """Steps 4-5 for one trial: the shaping reward F, Phi's update, then Q's (/work/spec/lazy_traces.md).

    ``c = cont = 1 - terminated``. Dynamic PTS (Brys et al. 2015; Harutyunyan et al. 2015), ``pot[a] =
    R_pi(s, a)``: ``delta_phi = -R_pi(s, a) + gamma c Phi(x', a') - Phi(x, a)``, ``Phi += beta delta_phi
    e_phi`` and ``F = gamma c Phi_new(x', a') - Phi(x, a)`` (read with the step's update pending,
    ``now + 1``); with SARSA(lambda) Phi's traces are Q's (``tr`` serves both tables, ``k = 1`` Phi), else
    Phi keeps its own ``ptr`` (cut at the episode end). Static PTS or a state potential, ``pot = Phi(s, .)``,
    ``pot_next = Phi(s', .)``: ``F = gamma c pot_next[a'] - pot[a]``. Then :func:`q_update` on ``r + F``.
    """
    gamma = lp.gamma
    shared = mode == SHAPING_DYNAMIC and lp.sarsa
    f_shape = 0.0
    if shared:
        begin(tr)
        visit(tr, w, pw, x, a)
        now = tr.clock[NOW]
        phi_sa = linear_value(pw, x, a)
        step_phi = beta * (-pot[a] + gamma * cont * value(tr, pw, 1, x_next, a_next, now) - phi_sa)
        append(tr, 1, step_phi)
        f_shape = gamma * cont * value(tr, pw, 1, x_next, a_next, now + 1) - phi_sa
    elif mode == SHAPING_DYNAMIC:
        begin(ptr)
        visit(ptr, pw, pw, x, a)
        now = ptr.clock[NOW]
        phi_sa = linear_value(pw, x, a)
        delta_phi = -pot[a] + gamma * cont * value(ptr, pw, 0, x_next, a_next, now) - phi_sa
        append(ptr, 0, beta * delta_phi)
        f_shape = gamma * cont * value(ptr, pw, 0, x_next, a_next, now + 1) - phi_sa
        end(ptr, pw, pw, done)
    elif mode == SHAPING_STATIC or mode == SHAPING_STATE:
        f_shape = gamma * cont * pot_next[a_next] - pot[a]
    q_update(w, pw, tr, x, a, r + f_shape, gamma * cont, q_next, a_next, greedy, done, shared, lp)
