"""Python API of the fused fast path: numpy arrays in, results written in place.

``FusedAgent`` holds the fixed configuration (the env kernel's fixed half, learner, shaping, source policy,
PPR); ``FusedState`` holds every array the loop mutates, which may be ``.numpy()`` views of torch tensors.
One class serves every env: :meth:`FusedAgent.create` builds a classic-control agent (tile coding),
:meth:`FusedAgent.mario` the tabular Mario agent; the loop is :mod:`pts_torchrl.kernels.agent`'s, run on
threads over ranges of trials.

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

import numpy as np

from pts_torchrl.facts.agent_options import AgentOptions, Traces
from pts_torchrl.facts.draw_slots import N_DRAWS
from pts_torchrl.facts.mappings import Mapping
from pts_torchrl.kernels.accumulating_traces import (
    AccumulatingTraces, allocate_accumulating_traces, check_accumulating_traces,
)
from pts_torchrl.kernels.agent import Counters, LearnerParams, ShapingParams, Tables, initial_action_kernel, run_trials
from pts_torchrl.kernels.buffers import allocate_traces, as_draws, check_outputs, check_traces, exact_tables, expect
from pts_torchrl.kernels.classic_env import ClassicControl, EnvName, tiled_source
from pts_torchrl.kernels.mario_env import MarioGame, mario_source
from pts_torchrl.kernels.mario_game import MarioArrays
from pts_torchrl.kernels.source_set import LibraryState, SourceSet, library_state
from pts_torchrl.kernels.sources import TabularSource, TiledSource
from pts_torchrl.kernels.step import (
    EPISODE_END_STANDARD, SHAPING_DYNAMIC, SHAPING_NONE, SHAPING_STATE, SHAPING_STATIC, episode_end_id,
    shares_phi_traces,
)
from pts_torchrl.kernels.tiles import TileParams
from pts_torchrl.kernels.traces import LazyTraces
from pts_torchrl.kernels.trial_threads import over_trials
from pts_torchrl.kernels.value_checks import check_state_values

_SHAPING_IDS = {"none": SHAPING_NONE, "dynamic": SHAPING_DYNAMIC, "static": SHAPING_STATIC,
                "state": SHAPING_STATE}


@dataclass
class FusedState:
    """Every array the loop mutates (B trials, A actions, F features); ``theta`` and ``phi`` are the raw tables,
    exact with the traces' pending updates added (:meth:`FusedAgent.exact_weights`)."""

    state: np.ndarray | MarioArrays  # the env's copies: [B, d] float64, or Mario's game arrays
    action: np.ndarray  # [B] int64, the action chosen for ``state``
    t: np.ndarray  # [B] int64, step within the episode
    ret: np.ndarray  # [B] float64, environment return of the episode so far
    episodes: np.ndarray  # [B] int64, finished episodes
    cursor: np.ndarray  # [B] int64, next row of the draws chunk
    theta: np.ndarray  # [B, A, F] float32 | float64
    traces: LazyTraces | AccumulatingTraces  # Q's (and with SARSA(lambda) + dynamic PTS also Phi's, table 1)
    phi: np.ndarray  # [B, A, F] (dynamic PTS) or [B, 1, 1]
    phi_traces: LazyTraces | AccumulatingTraces  # Phi's own (dynamic PTS with Q(lambda)) or a [B, 1]-feature stand-in
    psi: np.ndarray  # [B] float64, PPR reuse probability
    initial_potential: np.ndarray  # [B] float64, the potential of the episode's first step (authors' ending)
    library: LibraryState  # PPR's library over several sources ([B, K]; [B, 1] for one source)

    def counters(self) -> Counters:
        return Counters(self.action, self.t, self.ret, self.episodes, self.cursor)

    def tables(self) -> Tables:
        return Tables(self.theta, self.traces, self.phi, self.phi_traces, self.psi, self.initial_potential,
                      self.library)


@dataclass(frozen=True)
class FusedAgent:
    """Fixed configuration of the fused loop; build it with :meth:`create` (classic control) or :meth:`mario`."""

    env: ClassicControl | MarioGame
    learner: LearnerParams
    shaping: ShapingParams
    source: TiledSource | TabularSource | SourceSet
    ppr_decay: float | None
    traces: Traces = "replacing"  # the structure: lazily applied replacing traces, or accumulating ones (eager)

    @property
    def batch(self) -> int:
        return self.env.batch

    @property
    def n_actions(self) -> int:
        return self.env.n_actions

    @property
    def n_sources(self) -> int:
        return self.source.weights.shape[1] if isinstance(self.source, SourceSet) else 1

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
        lp, b, f, n = self.learner, self.batch, self.env.n_features, self.env.n_active
        gl = lp.gamma * lp.lmbda
        q = (b, f, n, gl, lp.trace_threshold, 2 if self.shared_traces else 1)
        p = (b, f, n, gl, lp.trace_threshold, 1) if self.own_phi_traces else (b, 1, 1, gl, lp.trace_threshold, 1)
        return q, p

    @classmethod
    def _of(cls, env, options: AgentOptions, source) -> FusedAgent:
        o = options
        if o.shaping not in _SHAPING_IDS:
            raise ValueError(f"shaping must be one of {sorted(_SHAPING_IDS)}, got {o.shaping!r}")
        learner = LearnerParams(o.algorithm == "sarsa_lambda", float(o.alpha), float(o.gamma), float(o.lmbda),
                                float(o.epsilon), float(o.trace_threshold), bool(o.corrected_selection),
                                episode_end_id(o.episode_end))
        shaping = ShapingParams(_SHAPING_IDS[o.shaping], float(o.beta), float(o.potential_scale),
                                int(o.potential_dim))
        return cls(env, learner, shaping, source, None if o.ppr_decay is None else float(o.ppr_decay), o.traces)

    @classmethod
    def create(cls, env: EnvName, tiles: TileParams, options: AgentOptions, *, batch: int, params=None,
               start: np.ndarray | None = None, source_weights: np.ndarray | None = None,
               source_tiles: TileParams | None = None, mapping: Mapping | None = None,
               sources: SourceSet | None = None) -> FusedAgent:
        """The agent of ``options`` (:class:`~pts_torchrl.facts.agent_options.AgentOptions`: learner, shaping,
        selection, PPR, episode end, cap) on classic-control ``env`` with ``tiles``, for ``batch`` trials. PTS and
        PPR need ``source_weights`` ``[B, A_src, F_src]``, ``source_tiles`` and ``mapping``. ``params``: the env's
        ``*Params`` (default: its defaults; Heavy Cart Pole ``CartPoleParams(pole_mass=1.0)``); ``start`` defaults
        to ``start_states(env, batch)``, ``options.cap`` to the env's ``EPISODE_CAP``. Several sources come as one
        ``sources`` record (:func:`~pts_torchrl.kernels.source_set.make_source_set`) instead of the three."""
        game = ClassicControl.create(env, tiles, batch, options.cap, params, start)
        if sources is not None:
            if source_weights is not None or sources.weights.shape[0] != batch \
                    or sources.chi_a.shape[1] != game.n_actions:
                raise ValueError(f"sources must be one SourceSet of [B={batch}] trials and {game.n_actions} target "
                                 "actions, given without source_weights")
            return cls._of(game, options, sources)
        source = tiled_source(options.uses_source, game.n_actions, batch, source_weights, source_tiles, mapping)
        return cls._of(game, options, source)

    @classmethod
    def mario(cls, level, params, initial_state, options: AgentOptions, *, batch: int,
              source_weights: np.ndarray | None = None, chi_a: np.ndarray | None = None,
              rho_a: np.ndarray | None = None, rho_prob: np.ndarray | None = None) -> FusedAgent:
        """The tabular Mario agent of ``options`` (``shaping`` "none", "dynamic" or "static", ``episode_end``
        ``standard`` or ``mario_code``) on ``level`` (``level_tensors``) with ``params`` (``MarioParams``), from
        ``initial_state`` (one copy's ``MarioState``), for ``batch`` trials. PTS and PPR need ``source_weights``
        ``[B, A_src, 7072]``; ``chi_a``, ``rho_a``, ``rho_prob`` default to identity. ``options.cap`` is an extra
        trainer cap (truncation); ``None``: the game's time limit ends episodes.

        Example:
            >>> import numpy as np
            >>> from pts_torchrl.envs.mario import MarioParams, generate_level
            >>> from pts_torchrl.envs.mario.level import level_tensors
            >>> from pts_torchrl.envs.mario.physics import mario_initial_state
            >>> p = MarioParams(time_limit=50)
            >>> level = level_tensors(generate_level(0, length=40, enemies=False), p)
            >>> options = AgentOptions("q_lambda", alpha=0.01, gamma=0.9, lmbda=0.5, epsilon=0.05)
            >>> agent = FusedAgent.mario(level, p, mario_initial_state(level, p, 1), options, batch=2)
            >>> st = agent.allocate()
            >>> rng = np.random.default_rng(0)
            >>> agent.initial_action(st, rng.random((2, 6)))
            >>> steps, returns = np.zeros((2, 2), np.int32), np.zeros((2, 2))
            >>> while not agent.run_chunk(st, rng.random((64, 2, 2, 6)), 2, steps, returns):
            ...     st.cursor[:] = 0
            >>> steps.tolist()
            [[50, 50], [50, 50]]
        """
        if options.shaping == "state":
            raise ValueError("shaping must be one of ['dynamic', 'none', 'static'] on Mario, got 'state'")
        game = MarioGame.create(level, params, initial_state, batch, options.cap)
        source = mario_source(options.uses_source, batch, source_weights, chi_a, rho_a, rho_prob)
        return cls._of(game, options, source)

    def allocate(self, dtype=np.float64, initial_value: float = 0.0, psi0: float = 1.0) -> FusedState:
        """Fresh state: copies at their start, weights ``initial_value / n_active`` (the tile coder's tilings; 1
        for a tabular index), Phi 0, empty traces, ``psi = psi0``."""
        b, a, f = self.batch, self.n_actions, self.env.n_features
        dynamic = self.shaping.mode == SHAPING_DYNAMIC
        q_layout, phi_layout = self._traces_layout()
        return FusedState(
            state=self.env.initial_state(),
            action=np.zeros(b, np.int64),
            t=np.zeros(b, np.int64),
            ret=np.zeros(b),
            episodes=np.zeros(b, np.int64),
            cursor=np.zeros(b, np.int64),
            theta=np.full((b, a, f), initial_value / self.env.n_active, dtype=dtype),
            traces=self._allocate_traces(*q_layout),
            phi=np.zeros((b, a, f) if dynamic else (b, 1, 1), dtype=dtype),
            phi_traces=self._allocate_traces(*phi_layout),
            psi=np.full(b, psi0),
            initial_potential=np.zeros(b),
            library=library_state(b, self.n_sources),
        )

    def initial_action(self, st: FusedState, initial_draws: np.ndarray) -> None:
        """Write ``st.action`` = behaviour at ``st.state`` from ``initial_draws`` ``[B, 6]`` float64."""
        self._check(st)
        draws = as_draws(initial_draws, (self.batch, N_DRAWS))
        initial_action_kernel(self.env.kernel(st.state), self.learner, self.shaping, self.source,
                              self.ppr_decay is not None, st.counters(), st.tables(), draws)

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
        over_trials(run_trials, self.batch, self.env.kernel(st.state), self.learner, self.shaping, self.source,
                    self.ppr_decay is not None, 0.0 if self.ppr_decay is None else self.ppr_decay, st.counters(),
                    st.tables(), draws, int(max_episodes), steps_out, returns_out, active=st.episodes < max_episodes)
        return bool((st.episodes >= max_episodes).all())

    def exact_weights(self, st: FusedState) -> tuple[np.ndarray, np.ndarray]:
        """Copies of ``theta`` and ``phi`` with every pending trace update applied (the trace state unchanged;
        accumulating traces apply their updates as they go, so the tables are exact)."""
        if self.traces == "accumulating":
            return st.theta.copy(), st.phi.copy()
        return exact_tables(st.traces, st.phi_traces, st.theta, st.phi, self.shared_traces, self.own_phi_traces)

    def _allocate_traces(self, *layout):
        allocate = allocate_accumulating_traces if self.traces == "accumulating" else allocate_traces
        return allocate(*layout)

    def _check_traces(self, name: str, tr, layout: tuple, rows: int) -> None:
        if self.traces == "accumulating":
            check_accumulating_traces(name, tr, *layout)
        else:
            check_traces(name, tr, *layout, rows)

    def _check(self, st: FusedState, rows: int = 0) -> None:
        b, a, f = self.batch, self.n_actions, self.env.n_features
        self.env.check_state(st.state)
        for name in ("action", "t", "episodes", "cursor"):
            expect(name, getattr(st, name), (b,), np.int64)
        for name in ("ret", "psi", "initial_potential"):
            expect(name, getattr(st, name), (b,), np.float64)
        for name in ("gain", "uses"):
            expect(f"library.{name}", getattr(st.library, name), (b, self.n_sources), np.float64)
        expect("library.choice", st.library.choice, (b,), np.int64)
        if st.theta.shape != (b, a, f) or st.theta.dtype not in (np.float32, np.float64) \
                or not st.theta.flags.c_contiguous:
            raise ValueError(f"theta must be C-contiguous float32/float64 {(b, a, f)}, got {st.theta.dtype} "
                             f"{st.theta.shape}")
        dynamic = self.shaping.mode == SHAPING_DYNAMIC
        q_layout, phi_layout = self._traces_layout()
        self._check_traces("traces", st.traces, q_layout, rows * self.clock_steps_per_row)
        self._check_traces("phi_traces", st.phi_traces, phi_layout, rows)
        if dynamic:
            if st.phi.shape != (b, a, f) or st.phi.dtype not in (np.float32, np.float64) \
                    or not st.phi.flags.c_contiguous:
                raise ValueError(f"phi must be C-contiguous float32/float64 {(b, a, f)}")
        if not dynamic and (st.phi.ndim != 3 or st.phi.shape[0] != b):
            raise ValueError("phi must be [B, 1, 1] (or larger) without dynamic PTS")
