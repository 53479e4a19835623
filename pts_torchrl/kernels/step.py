"""Steps 4 and 5 of the agent-step contract (docs/architecture.md): the fused loop's update.

Once a trial's ``x, a, r, x', a'`` and the potentials are known, the loop (:mod:`pts_torchrl.kernels.agent`,
for every env) calls :func:`shape_and_update`. The traces are touched only through
:mod:`pts_torchrl.kernels.trace_kinds`' functions, compiled for the structure ``learner.traces`` chose (lazily
applied replacing traces, or accumulating ones).
"""
from __future__ import annotations

from pts_torchrl.kernels._jit import inlined_leaf, leaf
from pts_torchrl.kernels.behaviour import linear_value, max_value
from pts_torchrl.kernels.trace_kinds import NOW, append, begin, end, value, visit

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
    """Whether Phi's visits are Q's (one trace structure, two tables): dynamic PTS, SARSA(lambda), ``standard``.

    Under the authors' ending Q's traces take one more step at an episode end and are cut there, while
    Phi's run on across episodes, so Phi keeps its own structure.
    """
    return mode == SHAPING_DYNAMIC and sarsa and episode_end == EPISODE_END_STANDARD


@leaf
def q_cut(done, greedy, lp):
    """Whether Q's step ends with a cut: after a non-greedy ``a'`` (Watkins 1989), or at an episode end under
    ``standard`` (the authors' ending cuts one step later, in :func:`authors_episode_end`)."""
    return (done and lp.episode_end == EPISODE_END_STANDARD) or not (lp.sarsa or greedy)


@inlined_leaf
def q_update(w, pw, tr, x, a, reward, discount, q_next, a_next, greedy, done, shared, lp):
    """Step 5: the Q(lambda) / SARSA(lambda) update on the lazily applied traces ``tr``.

    Replacing traces at ``(x, a)`` (unless ``shared``: SARSA + dynamic PTS, whose Phi step already visited),
    ``delta = reward + discount target - Q(x, a)`` with ``target = Q(x', a')`` (SARSA, Rummery & Niranjan
    1994) or ``max Q(x', .)`` (Watkins 1989), ``theta += alpha delta e`` (Phi's coefficient of a shared ``tr``
    is already appended), then a cut where :func:`q_cut` says, else the decay by ``gamma lambda`` (replacing
    traces, Singh & Sutton 1996). ``Q(x, a)`` right after the visit is the stored sum (a visit of step
    ``now`` has nothing pending), so it is read without the traces.
    """
    if not shared:
        begin(tr)
        visit(tr, w, w, x, a)
    q_sa = linear_value(w, x, a)
    target = q_next[a_next] if lp.sarsa else max_value(q_next)
    append(tr, 0, lp.alpha * (reward + discount * target - q_sa))
    end(tr, w, pw, q_cut(done, greedy, lp))


@leaf
def authors_episode_end(w, tr, x_end, a_end, f_end, lp):
    """The extra update at an episode end of the authors' code (``QLambdaAgent.endEpisode``), exact on the lazy
    traces: one more step of the trial's clock, ``delta_end = F_end - Q(x_T, a_T)`` (reward 0, no bootstrap,
    Q after step T's update), ``theta += alpha delta_end e``, then a cut (``cmac.resetEs()``).

    Without a visit (the framework: the trace of ``(x_T, a_T)`` is set before each update, never for this one)
    a visit of step ``t_f`` receives ``alpha delta_end gl^(T + 1 - t_f)`` if it is still within ``L`` steps
    and uncut: step T's decay then the update, the 0.001 drop included. ``mario_code`` sets the trace of
    ``(x_T, a_T)`` to 1 after step T's update (replacing): the step visits it first.
    """
    begin(tr)
    if lp.episode_end == EPISODE_END_MARIO:
        visit(tr, w, w, x_end, a_end)
    append(tr, 0, lp.alpha * (f_end - value(tr, w, 0, x_end, a_end, tr.clock[NOW])))
    end(tr, w, w, True)


@leaf
def end_shaping(mode, episode_end, gamma, pot0, pot_end):
    """``F_end`` of :func:`authors_episode_end`: ``gamma P_0 - P(x_T, a_T)`` (framework,
    ``PotentialBasedShaping.dummyShape``: the dummy end state has the episode's first potential), ``-P(x_T, a_T)``
    (Mario code: terminal potential 0), 0 without shaping."""
    if mode == SHAPING_NONE:
        return 0.0
    if episode_end == EPISODE_END_FRAMEWORK:
        return gamma * pot0 - pot_end
    return -pot_end


@inlined_leaf
def shape_and_update(w, pw, tr, ptr, x, a, x_next, a_next, r, cont, done, first, greedy, q_next, pot, pot_next, pot0,
                     mode, beta, lp):
    """Steps 4-5 for one trial: the shaping reward F, Phi's update, then Q's (docs/architecture.md, "Sparse traces").

    ``c = cont = 1 - terminated``. Dynamic PTS (Brys et al. 2015; Harutyunyan et al. 2015), ``pot[a] =
    R_pi(s, a)``: ``delta_phi = -R_pi(s, a) + gamma c Phi(x', a') - Phi(x, a)``, ``Phi += beta delta_phi
    e_phi`` and ``F = gamma c Phi_new(x', a') - Phi(x, a)`` (read with the step's update pending,
    ``now + 1``); with SARSA(lambda) and the standard ending Phi's traces are Q's (``tr`` serves both tables,
    ``k = 1`` Phi), else Phi keeps its own ``ptr`` (cut at a standard episode end). Static PTS or a state
    potential, ``pot = Phi(s, .)``, ``pot_next = Phi(s', .)``: ``F = gamma c pot_next[a'] - pot[a]``. Then
    :func:`q_update` on ``r + F``.

    Under the authors' ending (``lp.episode_end``, docs/authors_code.md) the caller passes ``cont = 1``
    (every step bootstraps, the cap is a terminal); the framework reads ``Phi(x, a)`` in F of an episode's
    ``first`` step after Phi's update; ``pot0[0]`` keeps that step's potential; Phi's traces are never cut;
    at ``done`` :func:`authors_episode_end` runs with :func:`end_shaping`'s ``F_end`` (``P`` the potential:
    Phi after step T's update, ``R_pi`` or the state potential).
    """
    gamma = lp.gamma
    standard = lp.episode_end == EPISODE_END_STANDARD
    shared = shares_phi_traces(mode, lp.sarsa, lp.episode_end)
    f_shape = 0.0
    pot_end = 0.0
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
        if first and lp.episode_end == EPISODE_END_FRAMEWORK:
            phi_sa = value(ptr, pw, 0, x, a, now + 1)
        pot_end = value(ptr, pw, 0, x_next, a_next, now + 1)
        f_shape = gamma * cont * pot_end - phi_sa
        if first:
            pot0[0] = phi_sa
        end(ptr, pw, pw, done and standard)
    elif mode == SHAPING_STATIC or mode == SHAPING_STATE:
        pot_end = pot_next[a_next]
        f_shape = gamma * cont * pot_end - pot[a]
        if first:
            pot0[0] = pot[a]
    q_update(w, pw, tr, x, a, r + f_shape, gamma * cont, q_next, a_next, greedy, done, shared, lp)
    if done and not standard:
        authors_episode_end(w, tr, x_next, a_next, end_shaping(mode, lp.episode_end, gamma, pot0[0], pot_end), lp)
