"""Python API of the fused fast path: numpy arrays in, results written in place.

``FusedAgent`` holds the fixed configuration (environment, tile coder, learner, shaping, source policy,
PPR); ``FusedState`` holds every array the loop mutates, which may be ``.numpy()`` views of torch
tensors. The loop is the agent-step contract of docs/architecture.md, run by ``agent.run_chunk_kernel``.

Example (Mountain Car 2D, Watkins Q(lambda), SPEC section 3):

>>> import numpy as np
>>> from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
>>> tiles = make_tiles(14, 10, [-1.2, -0.07], [0.6, 0.07])
>>> options = AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95, epsilon=0.1)
>>> agent = FusedAgent.create("mc2d", tiles, options, batch=4)
>>> st = agent.allocate(initial_value=-250.0)
>>> rng = np.random.default_rng(0)
>>> agent.initial_action(st, rng.random((4, 6)))
>>> steps, returns = np.zeros((4, 3), np.int32), np.zeros((4, 3))
>>> while not agent.run_chunk(st, rng.random((1000, 4, 2, 6)), 3, steps, returns):
...     st.cursor[:] = 0
>>> bool((steps > 0).all() and (returns == -steps).all())
True
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from pts_torchrl.facts.agent_options import AgentOptions
from pts_torchrl.facts.draw_slots import N_DRAWS
from pts_torchrl.facts.envs import CART_POLE, EPISODE_CAP, MC2D, MC3D, N_ACTIONS, STATE_DIM
from pts_torchrl.facts.mappings import Mapping, identity_tables
from pts_torchrl.facts.mountain_car import MountainCarParams
from pts_torchrl.facts.mountain_car_3d import MountainCar3DParams
from pts_torchrl.kernels.agent import EnvParams, LearnerParams, ShapingParams, initial_action_kernel, run_chunk_kernel
from pts_torchrl.kernels.behaviour import SourceParams
from pts_torchrl.kernels.buffers import allocate_traces, as_draws, check_outputs, check_traces, exact_tables, expect
from pts_torchrl.kernels.physics import env_params
from pts_torchrl.kernels.step import (
    EPISODE_END_STANDARD, SHAPING_DYNAMIC, SHAPING_NONE, SHAPING_STATE, SHAPING_STATIC, episode_end_id,
    shares_phi_traces,
)
from pts_torchrl.kernels.tiles import TileParams, make_tiles
from pts_torchrl.kernels.traces import LazyTraces
from pts_torchrl.kernels.value_checks import check_state_values

EnvName = Literal["mc2d", "mc3d", "cart_pole"]

ENV_IDS = {"mc2d": MC2D, "mc3d": MC3D, "cart_pole": CART_POLE}
_SHAPING_IDS = {"none": SHAPING_NONE, "dynamic": SHAPING_DYNAMIC, "static": SHAPING_STATIC,
                "state": SHAPING_STATE}


def start_states(env: EnvName, batch: int, offsets: np.ndarray | None = None) -> np.ndarray:
    """Start state of every copy, ``[B, d]`` float64 (SPEC section 2).

    MC2D ``(-0.5, 0)``; Cart Pole zeros; MC3D ``x = -pi/6 + offsets[:, 0]``, ``y = -pi/6 + offsets[:, 1]``,
    velocities 0, with ``offsets`` ``[B]`` (one offset for both axes) or ``[B, 2]`` (default 0).
    """
    eid = ENV_IDS[env]
    s = np.zeros((batch, STATE_DIM[eid]))
    if eid == MC2D:
        s[:, 0] = MountainCarParams().start_position
    elif eid == MC3D:
        off = np.zeros((batch, 2)) if offsets is None else np.asarray(offsets, dtype=np.float64)
        off = np.broadcast_to(off.reshape(batch, -1), (batch, 2))
        s[:, 0] = MountainCar3DParams().start_position + off[:, 0]
        s[:, 2] = MountainCar3DParams().start_position + off[:, 1]
    return s


@dataclass
class FusedState:
    """Every array the loop mutates (B trials, A actions, F features); ``theta`` and ``phi`` are the raw tables,
    exact with the traces' pending updates added (:meth:`FusedAgent.exact_weights`)."""

    state: np.ndarray  # [B, d] float64
    action: np.ndarray  # [B] int64, the action chosen for ``state``
    t: np.ndarray  # [B] int64, step within the episode
    ret: np.ndarray  # [B] float64, environment return of the episode so far
    episodes: np.ndarray  # [B] int64, finished episodes
    cursor: np.ndarray  # [B] int64, next row of the draws chunk
    theta: np.ndarray  # [B, A, F] float32 | float64
    traces: LazyTraces  # Q's (and with SARSA(lambda) + dynamic PTS also Phi's, table 1)
    phi: np.ndarray  # [B, A, F] (dynamic PTS) or [B, 1, 1]
    phi_traces: LazyTraces  # Phi's own (dynamic PTS with Q(lambda)) or a [B, 1]-feature stand-in
    psi: np.ndarray  # [B] float64, PPR reuse probability
    initial_potential: np.ndarray  # [B] float64, the potential of the episode's first step (authors' ending)


@dataclass(frozen=True)
class FusedAgent:
    """Fixed configuration of the fused loop; build it with ``FusedAgent.create``."""

    env: EnvParams
    tiles: TileParams
    learner: LearnerParams
    shaping: ShapingParams
    source: SourceParams
    ppr_decay: float | None

    @property
    def batch(self) -> int:
        return self.env.start.shape[0]

    @property
    def n_actions(self) -> int:
        return N_ACTIONS[self.env.env]

    @property
    def own_phi_traces(self) -> bool:
        """Whether Phi keeps its own traces: dynamic PTS with Watkins Q(lambda) or the authors' ending. With
        SARSA(lambda) and the standard ending, Phi's traces equal Q's at every step (same visits, decay and cuts),
        so ``traces`` serves both (table 1)."""
        return self.shaping.mode == SHAPING_DYNAMIC and not self.shared_traces

    @property
    def shared_traces(self) -> bool:
        """SARSA(lambda) + dynamic PTS with the standard ending: ``traces`` has two tables, Q's and Phi's."""
        lp = self.learner
        return shares_phi_traces(self.shaping.mode, lp.sarsa, lp.episode_end)

    @property
    def clock_steps_per_row(self) -> int:
        """The steps of Q's trace clock one row of draws can take: 2 under the authors' ending (an episode's
        last step and its end update), else 1."""
        return 1 if self.learner.episode_end == EPISODE_END_STANDARD else 2

    def _traces_layout(self) -> tuple[tuple, tuple]:
        """:func:`allocate_traces`'s arguments for ``traces`` and ``phi_traces``."""
        lp, b, f, n = self.learner, self.batch, self.tiles.n_features, self.tiles.n_tilings
        gl = lp.gamma * lp.lmbda
        q = (b, f, n, gl, lp.trace_threshold, 2 if self.shared_traces else 1)
        p = (b, f, n, gl, lp.trace_threshold, 1) if self.own_phi_traces else (b, 1, 1, gl, lp.trace_threshold, 1)
        return q, p

    @classmethod
    def create(
        cls,
        env: EnvName,
        tiles: TileParams,
        options: AgentOptions,
        *,
        batch: int,
        params=None,
        start: np.ndarray | None = None,
        source_weights: np.ndarray | None = None,
        source_tiles: TileParams | None = None,
        mapping: Mapping | None = None,
    ) -> FusedAgent:
        """The agent of ``options`` (:class:`~pts_torchrl.facts.agent_options.AgentOptions`: learner, shaping,
        selection, PPR, episode end, cap) on ``env`` with ``tiles``, for ``batch`` trials. PTS and PPR need
        ``source_weights`` ``[B, A_src, F_src]``, ``source_tiles`` and ``mapping``. ``params``: the env's
        ``*Params`` (default: its defaults; Heavy Cart Pole ``CartPoleParams(pole_mass=1.0)``); ``start`` defaults
        to ``start_states(env, batch)``, ``options.cap`` to the env's ``EPISODE_CAP``."""
        o, eid = options, ENV_IDS[env]
        if tiles.dim != STATE_DIM[eid]:
            raise ValueError(f"{env} has {STATE_DIM[eid]} state dimensions, the tile coder {tiles.dim}")
        start = start_states(env, batch) if start is None else np.ascontiguousarray(start, dtype=np.float64)
        if start.shape != (batch, STATE_DIM[eid]):
            raise ValueError(f"start must have shape {(batch, STATE_DIM[eid])}, got {start.shape}")
        if o.uses_source:
            if source_weights is None or source_tiles is None or mapping is None:
                raise ValueError("PTS and PPR need source_weights, source_tiles and mapping")
            if source_weights.shape[0] != batch or source_weights.shape[2] != source_tiles.n_features:
                raise ValueError(f"source_weights must be [B, A_src, {source_tiles.n_features}]")
            source = SourceParams(source_weights, source_tiles, *mapping)
        else:
            m = identity_tables(N_ACTIONS[eid], 1)
            source = SourceParams(np.zeros((batch, 1, 1)), make_tiles(1, 1, [0.0], [1.0]), m.chi_dims,
                                  m.chi_cum, np.zeros(N_ACTIONS[eid], np.int64), m.rho_a[:1], m.rho_cum[:1])
        learner = LearnerParams(o.algorithm == "sarsa_lambda", float(o.alpha), float(o.gamma), float(o.lmbda),
                                float(o.epsilon), float(o.trace_threshold), bool(o.corrected_selection),
                                episode_end_id(o.episode_end))
        return cls(
            EnvParams(eid, int(EPISODE_CAP[eid] if o.cap is None else o.cap), env_params(eid, params), start),
            tiles,
            learner,
            ShapingParams(_SHAPING_IDS[o.shaping], float(o.beta), float(o.potential_scale), int(o.potential_dim)),
            source,
            None if o.ppr_decay is None else float(o.ppr_decay),
        )

    def allocate(self, dtype=np.float64, initial_value: float = 0.0, psi0: float = 1.0) -> FusedState:
        """Fresh state: copies at their start, weights ``initial_value / n_tilings``, Phi 0, empty traces,
        ``psi = psi0``."""
        b, a, f = self.batch, self.n_actions, self.tiles.n_features
        dynamic = self.shaping.mode == SHAPING_DYNAMIC
        q_layout, phi_layout = self._traces_layout()
        return FusedState(
            state=self.env.start.copy(),
            action=np.zeros(b, np.int64),
            t=np.zeros(b, np.int64),
            ret=np.zeros(b),
            episodes=np.zeros(b, np.int64),
            cursor=np.zeros(b, np.int64),
            theta=np.full((b, a, f), initial_value / self.tiles.n_tilings, dtype=dtype),
            traces=allocate_traces(*q_layout),
            phi=np.zeros((b, a, f) if dynamic else (b, 1, 1), dtype=dtype),
            phi_traces=allocate_traces(*phi_layout),
            psi=np.full(b, psi0),
            initial_potential=np.zeros(b),
        )

    def initial_action(self, st: FusedState, initial_draws: np.ndarray) -> None:
        """Write ``st.action`` = behaviour at ``st.state`` from ``initial_draws`` ``[B, 6]`` float64."""
        self._check(st)
        draws = as_draws(initial_draws, (self.batch, N_DRAWS))
        initial_action_kernel(self.tiles, self.learner, self.shaping, self.source, self.ppr_decay is not None,
                              st.state, st.action, st.theta, st.traces, st.phi, st.phi_traces, st.psi, draws)

    def run_chunk(self, st: FusedState, draws: np.ndarray, max_episodes: int, steps_out: np.ndarray,
                  returns_out: np.ndarray) -> bool:
        """Advance every trial over rows ``st.cursor[b]:T`` of ``draws`` ``[T, B, 2, 6]`` float64 until it has
        finished ``max_episodes`` episodes; writes episode ``i``'s steps and return to ``steps_out[b, i]``
        (``[B, max_episodes]`` int32) and ``returns_out[b, i]`` (float64). Mutates ``st`` in place; returns
        whether every trial is finished. Set ``st.cursor[:] = 0`` before passing the next chunk."""
        draws = as_draws(draws, (draws.shape[0], self.batch, 2, N_DRAWS))
        self._check(st, draws.shape[0])
        check_outputs(steps_out, returns_out, (self.batch, max_episodes))
        check_state_values(st, self.n_actions, draws.shape[0])
        run_chunk_kernel(self.env, self.tiles, self.learner, self.shaping, self.source, self.ppr_decay is not None,
                         0.0 if self.ppr_decay is None else self.ppr_decay, st.state, st.action, st.t, st.ret,
                         st.episodes, st.theta, st.traces, st.phi, st.phi_traces, st.psi, st.initial_potential,
                         draws, st.cursor, int(max_episodes), steps_out, returns_out)
        return bool((st.episodes >= max_episodes).all())

    def exact_weights(self, st: FusedState) -> tuple[np.ndarray, np.ndarray]:
        """Copies of ``theta`` and ``phi`` with every pending trace update applied (the trace state unchanged)."""
        return exact_tables(st.traces, st.phi_traces, st.theta, st.phi, self.shared_traces, self.own_phi_traces)

    def _check(self, st: FusedState, rows: int = 0) -> None:
        b, a, f = self.batch, self.n_actions, self.tiles.n_features
        expect("state", st.state, (b, STATE_DIM[self.env.env]), np.float64)
        for name in ("action", "t", "episodes", "cursor"):
            expect(name, getattr(st, name), (b,), np.int64)
        expect("ret", st.ret, (b,), np.float64)
        expect("psi", st.psi, (b,), np.float64)
        expect("initial_potential", st.initial_potential, (b,), np.float64)
        if st.theta.shape != (b, a, f) or st.theta.dtype not in (np.float32, np.float64) \
                or not st.theta.flags.c_contiguous:
            raise ValueError(f"theta must be C-contiguous float32/float64 {(b, a, f)}, got {st.theta.dtype} "
                             f"{st.theta.shape}")
        dynamic = self.shaping.mode == SHAPING_DYNAMIC
        q_layout, phi_layout = self._traces_layout()
        check_traces("traces", st.traces, *q_layout, rows * self.clock_steps_per_row)
        check_traces("phi_traces", st.phi_traces, *phi_layout, rows)
        if dynamic:
            if st.phi.shape != (b, a, f) or st.phi.dtype not in (np.float32, np.float64) \
                    or not st.phi.flags.c_contiguous:
                raise ValueError(f"phi must be C-contiguous float32/float64 {(b, a, f)}")
        if not dynamic and (st.phi.ndim != 3 or st.phi.shape[0] != b):
            raise ValueError("phi must be [B, 1, 1] (or larger) without dynamic PTS")
