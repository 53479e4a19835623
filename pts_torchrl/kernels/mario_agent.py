"""The fused Mario agent: game tick + 7072-state abstraction + tabular Q(lambda) + PTS/PPR in one numba loop.

The same agent-step contract (docs/architecture.md) as :mod:`pts_torchrl.kernels.agent`, for Mario:

- the game tick is the numba kernel of :mod:`pts_torchrl.envs.mario.physics_numba` (equal to the torch
  step), run on one-row views of the trial's state arrays;
- the feature is the single tabular index of :func:`~pts_torchrl.envs.mario.abstraction.mario_state_index`
  (one active feature: the lazily applied traces of :mod:`pts_torchrl.kernels.traces` with ``n_active = 1``,
  ``L = 9`` for ``gamma lambda = 0.45``);
- the source policy is greedy on the source Q table at ``chi_S(s) = mario_source_state(s)``
  (``s - s % 442 + 441``), ``chi_A`` / ``rho_A`` come from the mapping (identity for Mario);
- episodes end only by the game (win, death, time-out after ``time_limit`` ticks, counted as a death):
  there is no truncation;
- under the authors' ending (``MarioLearnerParams.episode_end``, the Mario code's, docs/authors_code.md)
  every step bootstraps, Q's traces take :func:`~pts_torchrl.kernels.step.authors_episode_end` and Phi's
  run on across episodes.

One numba thread per trial (``prange``); a trial advances over its own rows ``cursor[b]:T`` of the
draws chunk and stops consuming once it has finished its episodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.facts.agent_options import AgentOptions
from pts_torchrl.facts.draw_slots import N_DRAWS, NEXT, RESET, U_ACTION, U_EXPLORE, U_REUSE, U_RHO, U_TIE
from pts_torchrl.facts.mario import N_ACTIONS, N_STATES, MarioParams
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels.buffers import allocate_traces, as_draws, check_outputs, check_traces, exact_tables, expect
from pts_torchrl.kernels.mario_game import (
    MarioArrays, MarioLevelArrays, _index_of, _reset, _row, _tick, level_arrays, mario_arrays, source_state,
    tick_scratch,
)
from pts_torchrl.kernels.behaviour import epsilon_greedy, greedy_tie, max_value, pick_in_row
from pts_torchrl.kernels.step import (
    EPISODE_END_STANDARD, SHAPING_DYNAMIC, SHAPING_NONE, SHAPING_STATIC, episode_end_id, shape_and_update,
    shares_phi_traces,
)
from pts_torchrl.kernels.traces import NOW, LazyTraces, trial_traces, values

_SHAPING_IDS = {"none": SHAPING_NONE, "dynamic": SHAPING_DYNAMIC, "static": SHAPING_STATIC}
NO_CAP = np.iinfo(np.int64).max


class MarioLearnerParams(NamedTuple):
    sarsa: bool  # False: Watkins Q(lambda)
    alpha: float
    gamma: float
    lmbda: float
    epsilon: float
    trace_threshold: float
    corrected_selection: bool  # greedy choice on Q + Phi (PTS)
    shaping: int  # SHAPING_NONE | SHAPING_DYNAMIC | SHAPING_STATIC
    beta: float  # Phi's step size (dynamic PTS)
    cap: int  # trainer cap (truncation); NO_CAP for Mario's own time limit
    episode_end: int  # step.EPISODE_END_*


class MarioSourceParams(NamedTuple):
    """A source policy greedy on a tabular Q with chi_S = mario_source_state and the action maps."""

    weights: np.ndarray  # [B, A_src, 7072] source Q per trial
    chi_a: np.ndarray  # [A] int64: chi_A, target action -> source action
    rho_a: np.ndarray  # [A_src, n_rho] int64: rho_A alternatives
    rho_cum: np.ndarray  # [A_src, n_rho] float64 cumulative probabilities


@leaf
def source_values(w_src, s_src, out):
    for a in range(w_src.shape[0]):
        out[a] = 0.0 + w_src[a, s_src]


@leaf
def r_pi_all(src, w_src, index, q_src, out):
    """``out[a] = R_pi(s, a) = pi_src(chi_S(s), chi_A(a))``: 1 for every tied greedy source action."""
    source_values(w_src, source_state(index), q_src)
    m = max_value(q_src)
    for a in range(out.shape[0]):
        out[a] = 1.0 if q_src[src.chi_a[a]] == m else 0.0


@leaf
def behave(q_sel, index, u, epsilon, use_ppr, psi, src, w_src, q_src):
    """PPR with probability psi (``rho_A(pi_src(chi_S(s)))``, source ties by ``u_tie``), else epsilon-greedy."""
    if use_ppr and u[U_REUSE] < psi:
        source_values(w_src, source_state(index), q_src)
        a_src = greedy_tie(q_src, u[U_TIE])
        return src.rho_a[a_src, pick_in_row(src.rho_cum, a_src, u[U_RHO])]
    return epsilon_greedy(q_sel, epsilon, u[U_EXPLORE], u[U_ACTION], u[U_TIE])


@leaf
def _selection(q, pot, x, pw, tr, ptr, lp, src, w_src, q_src, out):
    """Values the greedy choice uses: ``q``, or ``q + Phi(x, .)`` when corrected (dynamic or static PTS); a
    dynamic Phi is read through its traces (``tr``'s table 1 when shared, :func:`shares_phi_traces`, else ``ptr``)."""
    if not lp.corrected_selection or lp.shaping == SHAPING_NONE:
        for a in range(q.shape[0]):
            out[a] = q[a]
        return
    if shares_phi_traces(lp.shaping, lp.sarsa, lp.episode_end):
        values(tr, pw, 1, x, tr.clock[NOW], pot)
    elif lp.shaping == SHAPING_DYNAMIC:
        values(ptr, pw, 0, x, ptr.clock[NOW], pot)
    else:
        r_pi_all(src, w_src, x[0], q_src, pot)
    for a in range(q.shape[0]):
        out[a] = q[a] + pot[a]


@nb.njit(cache=CACHE)
def _run_trial(b, lv, ms, ini, lp, src, use_ppr, ppr_decay, action, t, ret, episodes, theta, tr, phi, ptr, psi,
               pot0, draws, cursor, max_episodes, steps_out, returns_out):
    n_rows = draws.shape[0]
    c = cursor[b]
    ep = episodes[b]
    if c >= n_rows or ep >= max_episodes:
        return
    n_actions = theta.shape[1]
    max_fb = lv.ic[3]
    dynamic = lp.shaping == SHAPING_DYNAMIC
    static = lp.shaping == SHAPING_STATIC
    standard = lp.episode_end == EPISODE_END_STANDARD
    row = _row(ms, b)
    act1 = np.empty(1, np.int64)
    rew1 = np.empty(1, np.float32)
    term1 = np.empty(1, np.bool_)
    sc = tick_scratch(row.x.shape[1])
    x = np.empty(1, np.int64)
    x_next = np.empty(1, np.int64)
    q_next = np.empty(n_actions)
    q_sel = np.empty(n_actions)
    pot = np.empty(n_actions)
    r_s = np.empty(n_actions)
    r_n = np.empty(n_actions)
    w_src = src.weights[b]
    q_src = np.empty(w_src.shape[0])
    w = theta[b]
    pw = phi[b]
    trb = trial_traces(tr, b)
    ptrb = trial_traces(ptr, b)
    a = action[b]
    tb = t[b]
    rb = ret[b]
    ps = psi[b]
    x[0] = _index_of(row, max_fb)
    while c < n_rows and ep < max_episodes:
        u = draws[c, b]
        act1[0] = a
        _tick(lv, row, act1, rew1, term1, sc)
        r = rew1[0]
        term = term1[0]
        tb += 1
        done = term or tb >= lp.cap
        cont = 0.0 if term and standard else 1.0
        x_next[0] = _index_of(row, max_fb)
        values(trb, w, 0, x_next, trb.clock[NOW], q_next)
        _selection(q_next, pot, x_next, pw, trb, ptrb, lp, src, w_src, q_src, q_sel)
        a_next = behave(q_sel, x_next[0], u[NEXT], lp.epsilon, use_ppr, ps, src, w_src, q_src)
        greedy = q_next[a_next] == max_value(q_next)
        if dynamic or static:
            r_pi_all(src, w_src, x[0], q_src, r_s)
        if static:
            r_pi_all(src, w_src, x_next[0], q_src, r_n)
        shape_and_update(w, pw, trb, ptrb, x, a, x_next, a_next, r, cont, done, tb == 1, greedy, q_next, r_s, r_n,
                         pot0[b:b + 1], lp.shaping, lp.beta, lp)
        rb += r
        if done:
            steps_out[b, ep] = tb
            returns_out[b, ep] = rb
            ep += 1
            tb = 0
            rb = 0.0
            if use_ppr:
                ps *= ppr_decay
            _reset(row, ini)
            x_next[0] = _index_of(row, max_fb)
            values(trb, w, 0, x_next, trb.clock[NOW], q_next)
            _selection(q_next, pot, x_next, pw, trb, ptrb, lp, src, w_src, q_src, q_sel)
            a_next = behave(q_sel, x_next[0], u[RESET], lp.epsilon, use_ppr, ps, src, w_src, q_src)
        x[0] = x_next[0]
        a = a_next
        c += 1
    action[b] = a
    t[b] = tb
    ret[b] = rb
    episodes[b] = ep
    cursor[b] = c
    psi[b] = ps


@nb.njit(cache=CACHE, parallel=True)
def run_chunk_kernel(lv, ms, ini, lp, src, use_ppr, ppr_decay, action, t, ret, episodes, theta, tr, phi, ptr, psi,
                     pot0, draws, cursor, max_episodes, steps_out, returns_out):
    """Advance every trial over its remaining rows of ``draws`` ``[T, B, 2, 6]`` or until ``max_episodes``.

    Numba's parallel regions take no tuples holding arrays: they are unpacked here, rebuilt per trial.
    """
    l0, l1, l2, l3, l4, l5, l6, l7, l8, l9, l10, l11, l12, l13, l14 = lv
    m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15 = ms
    i0, i1, i2, i3, i4, i5, i6, i7, i8, i9, i10, i11, i12, i13, i14, i15 = ini
    s0, s1, s2, s3 = src
    q0, q1, q2, q3, q4, q5, q6, q7 = tr
    p0, p1, p2, p3, p4, p5, p6, p7 = ptr
    for b in nb.prange(action.shape[0]):
        _run_trial(b, MarioLevelArrays(l0, l1, l2, l3, l4, l5, l6, l7, l8, l9, l10, l11, l12, l13, l14),
                   MarioArrays(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15),
                   MarioArrays(i0, i1, i2, i3, i4, i5, i6, i7, i8, i9, i10, i11, i12, i13, i14, i15),
                   lp, MarioSourceParams(s0, s1, s2, s3), use_ppr, ppr_decay, action, t, ret, episodes, theta,
                   LazyTraces(q0, q1, q2, q3, q4, q5, q6, q7), phi, LazyTraces(p0, p1, p2, p3, p4, p5, p6, p7), psi,
                   pot0, draws, cursor, max_episodes, steps_out, returns_out)


@nb.njit(cache=CACHE)
def initial_action_kernel(lv, ms, lp, src, use_ppr, action, theta, tr, phi, ptr, psi, draws):
    """``action[b] = behaviour(Q(x(s_b), .), s_b, draws[b])`` for the current state of every trial."""
    n_actions = theta.shape[1]
    x = np.empty(1, np.int64)
    q = np.empty(n_actions)
    q_sel = np.empty(n_actions)
    pot = np.empty(n_actions)
    q_src = np.empty(src.weights.shape[1])
    for b in range(action.shape[0]):
        row = _row(ms, b)
        x[0] = _index_of(row, lv.ic[3])
        trb = trial_traces(tr, b)
        ptrb = trial_traces(ptr, b)
        values(trb, theta[b], 0, x, trb.clock[NOW], q)
        _selection(q, pot, x, phi[b], trb, ptrb, lp, src, src.weights[b], q_src, q_sel)
        action[b] = behave(q_sel, x[0], draws[b], lp.epsilon, use_ppr, psi[b], src, src.weights[b], q_src)


@dataclass
class MarioFusedState:
    """Every array the Mario loop mutates (B trials, A = 12 actions, F = 7072 states); ``theta``/``phi`` raw, exact
    with the traces' pending updates added (:meth:`MarioFusedAgent.exact_weights`)."""

    game: MarioArrays  # the game state of every copy
    action: np.ndarray  # [B] int64, the action chosen for the current state
    t: np.ndarray  # [B] int64, step within the episode
    ret: np.ndarray  # [B] float64, environment return (points) of the episode so far
    episodes: np.ndarray  # [B] int64, finished episodes
    cursor: np.ndarray  # [B] int64, next row of the draws chunk
    theta: np.ndarray  # [B, A, F]
    traces: LazyTraces  # Q's (and Phi's, table 1, with SARSA(lambda) + dynamic PTS)
    phi: np.ndarray  # [B, A, F] (dynamic PTS) or [B, 1, 1]
    phi_traces: LazyTraces  # own Phi traces (dynamic PTS with Q(lambda)) or a [B, 1]-feature stand-in
    psi: np.ndarray  # [B] float64
    initial_potential: np.ndarray  # [B] float64, the potential of the episode's first step (authors' ending)


@dataclass(frozen=True)
class MarioFusedAgent:
    """Fixed configuration of the fused Mario loop; build it with :meth:`create`.

    Example:
        >>> import numpy as np
        >>> from pts_torchrl.envs.mario import MarioParams, generate_level
        >>> from pts_torchrl.envs.mario.level import level_tensors
        >>> from pts_torchrl.envs.mario.physics import mario_initial_state
        >>> p = MarioParams(time_limit=50)
        >>> level = level_tensors(generate_level(0, length=40, enemies=False), p)
        >>> from pts_torchrl.kernels import AgentOptions
        >>> options = AgentOptions("q_lambda", alpha=0.01, gamma=0.9, lmbda=0.5, epsilon=0.05)
        >>> agent = MarioFusedAgent.create(level, p, mario_initial_state(level, p, 1), options, batch=2)
        >>> st = agent.allocate()
        >>> rng = np.random.default_rng(0)
        >>> agent.initial_action(st, rng.random((2, 6)))
        >>> steps, returns = np.zeros((2, 2), np.int32), np.zeros((2, 2))
        >>> while not agent.run_chunk(st, rng.random((64, 2, 2, 6)), 2, steps, returns):
        ...     st.cursor[:] = 0
        >>> steps.tolist()
        [[50, 50], [50, 50]]
    """

    level: MarioLevelArrays
    initial: MarioArrays  # one row: the level's start
    learner: MarioLearnerParams
    source: MarioSourceParams
    ppr_decay: float | None
    batch: int

    n_actions = N_ACTIONS
    n_features = N_STATES

    @property
    def shared_traces(self) -> bool:
        """SARSA(lambda) + dynamic PTS with the standard ending: ``traces`` has two tables, Q's and Phi's."""
        lp = self.learner
        return shares_phi_traces(lp.shaping, lp.sarsa, lp.episode_end)

    @property
    def own_phi_traces(self) -> bool:
        """Dynamic PTS whose Phi keeps its own traces (see ``FusedAgent.own_phi_traces``)."""
        return self.learner.shaping == SHAPING_DYNAMIC and not self.shared_traces

    @property
    def clock_steps_per_row(self) -> int:
        """The steps of Q's trace clock one row of draws can take: 2 under the authors' ending (an episode's
        last step and its end update), else 1."""
        return 1 if self.learner.episode_end == EPISODE_END_STANDARD else 2

    def _traces_layout(self) -> tuple[tuple, tuple]:
        """:func:`allocate_traces`'s arguments for ``traces`` and ``phi_traces``."""
        lp, b = self.learner, self.batch
        gl = lp.gamma * lp.lmbda
        q = (b, N_STATES, 1, gl, lp.trace_threshold, 2 if self.shared_traces else 1)
        p = (b, N_STATES, 1, gl, lp.trace_threshold, 1) if self.own_phi_traces else (b, 1, 1, gl, lp.trace_threshold, 1)
        return q, p

    @classmethod
    def create(cls, level, params: MarioParams, initial_state, options: AgentOptions, *, batch: int,
               source_weights: np.ndarray | None = None, chi_a: np.ndarray | None = None,
               rho_a: np.ndarray | None = None, rho_prob: np.ndarray | None = None) -> MarioFusedAgent:
        """The agent of ``options`` (:class:`~pts_torchrl.facts.agent_options.AgentOptions`; ``shaping`` "none",
        "dynamic" or "static", ``episode_end`` ``standard`` or ``mario_code``) on ``level``, for ``batch`` trials.
        PTS and PPR need ``source_weights`` ``[B, A_src, 7072]``; ``chi_a``, ``rho_a``, ``rho_prob`` default to
        identity. ``initial_state`` is the level's start (one copy's
        :class:`~pts_torchrl.envs.mario.physics.MarioState`). ``options.cap`` is an extra trainer cap
        (truncation); ``None``: the game's time limit ends episodes."""
        o = options
        if o.shaping not in _SHAPING_IDS:
            raise ValueError(f"shaping must be one of {sorted(_SHAPING_IDS)}, got {o.shaping!r}")
        if o.uses_source:
            if source_weights is None:
                raise ValueError("PTS and PPR need source_weights")
            if source_weights.shape[0] != batch or source_weights.shape[2] != N_STATES:
                raise ValueError(f"source_weights must be [B={batch}, A_src, {N_STATES}], got {source_weights.shape}")
            weights = np.ascontiguousarray(source_weights)
        else:
            weights = np.zeros((batch, N_ACTIONS, 1))
        n_src = weights.shape[1]
        chi_a = np.arange(N_ACTIONS) if chi_a is None else np.asarray(chi_a)
        rho_a = np.arange(n_src)[:, None] if rho_a is None else np.asarray(rho_a)
        rho_prob = np.ones(rho_a.shape) if rho_prob is None else np.asarray(rho_prob, dtype=np.float64)
        rho_cum = np.cumsum(rho_prob, axis=1)
        rho_cum[:, -1] = 1.0
        if chi_a.shape != (N_ACTIONS,) or rho_a.shape[0] != n_src:
            raise ValueError("chi_a must map the 12 target actions, rho_a every source action")
        source = MarioSourceParams(weights, np.ascontiguousarray(chi_a, dtype=np.int64),
                                   np.ascontiguousarray(rho_a, dtype=np.int64), np.ascontiguousarray(rho_cum))
        learner = MarioLearnerParams(o.algorithm == "sarsa_lambda", float(o.alpha), float(o.gamma), float(o.lmbda),
                                     float(o.epsilon), float(o.trace_threshold), bool(o.corrected_selection),
                                     _SHAPING_IDS[o.shaping], float(o.beta), NO_CAP if o.cap is None else int(o.cap),
                                     episode_end_id(o.episode_end))
        initial = mario_arrays(initial_state)
        return cls(level_arrays(level, params), initial, learner, source,
                   None if o.ppr_decay is None else float(o.ppr_decay),
                   int(batch))

    def allocate(self, dtype=np.float64, initial_value: float = 0.0, psi0: float = 1.0) -> MarioFusedState:
        """Fresh state: copies at the level's start, Q = ``initial_value``, Phi 0, empty traces, ``psi = psi0``."""
        b, a, f = self.batch, N_ACTIONS, N_STATES
        dynamic = self.learner.shaping == SHAPING_DYNAMIC
        game = MarioArrays(*(np.ascontiguousarray(np.repeat(v, b, axis=0)) for v in self.initial))
        q_layout, phi_layout = self._traces_layout()
        return MarioFusedState(
            game=game, action=np.zeros(b, np.int64), t=np.zeros(b, np.int64), ret=np.zeros(b),
            episodes=np.zeros(b, np.int64), cursor=np.zeros(b, np.int64),
            theta=np.full((b, a, f), initial_value, dtype=dtype),
            traces=allocate_traces(*q_layout),
            phi=np.zeros((b, a, f) if dynamic else (b, 1, 1), dtype=dtype),
            phi_traces=allocate_traces(*phi_layout),
            psi=np.full(b, float(psi0)), initial_potential=np.zeros(b))

    def initial_action(self, st: MarioFusedState, initial_draws: np.ndarray) -> None:
        """``st.action`` = behaviour at the current states from ``initial_draws`` ``[B, 6]`` float64."""
        draws = as_draws(initial_draws, (self.batch, N_DRAWS))
        initial_action_kernel(self.level, st.game, self.learner, self.source, self.ppr_decay is not None, st.action,
                              st.theta, st.traces, st.phi, st.phi_traces, st.psi, draws)

    def run_chunk(self, st: MarioFusedState, draws: np.ndarray, max_episodes: int, steps_out: np.ndarray,
                  returns_out: np.ndarray) -> bool:
        """Advance every trial over rows ``st.cursor[b]:T`` of ``draws`` ``[T, B, 2, 6]`` until it has finished
        ``max_episodes``; episode ``i``'s steps and points go to ``steps_out[b, i]`` (int32) and
        ``returns_out[b, i]`` (float64). Returns whether every trial is finished. Set ``st.cursor[:] = 0``
        before passing the next chunk."""
        b = self.batch
        draws = as_draws(draws, (draws.shape[0], b, 2, N_DRAWS))
        check_outputs(steps_out, returns_out, (b, max_episodes))
        expect("initial_potential", st.initial_potential, (b,), np.float64)
        if st.theta.shape != (b, N_ACTIONS, N_STATES) or not st.theta.flags.c_contiguous:
            raise ValueError(f"theta must be C-contiguous {(b, N_ACTIONS, N_STATES)}")
        q_layout, phi_layout = self._traces_layout()
        check_traces("traces", st.traces, *q_layout, draws.shape[0] * self.clock_steps_per_row)
        check_traces("phi_traces", st.phi_traces, *phi_layout, draws.shape[0])
        run_chunk_kernel(self.level, st.game, self.initial, self.learner, self.source, self.ppr_decay is not None,
                         0.0 if self.ppr_decay is None else self.ppr_decay, st.action, st.t, st.ret, st.episodes,
                         st.theta, st.traces, st.phi, st.phi_traces, st.psi, st.initial_potential, draws, st.cursor,
                         int(max_episodes), steps_out, returns_out)
        return bool((st.episodes >= max_episodes).all())

    def exact_weights(self, st: MarioFusedState) -> tuple[np.ndarray, np.ndarray]:
        """Copies of ``theta`` and ``phi`` with every pending trace update applied (the trace state unchanged)."""
        return exact_tables(st.traces, st.phi_traces, st.theta, st.phi, self.shared_traces, self.own_phi_traces)
