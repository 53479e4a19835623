"""Typed, frozen dataclasses for one experiment family (SPEC sections 3 and 4).

The YAML files in ``configs/`` mirror these classes key for key; ``pts_torchrl.config.loader``
builds them and checks every value. Field metadata carries the allowed range of a number
(``_range``), which the loader enforces with the dotted key in its message.

Units: step sizes (``alpha``, ``beta``) are per active feature, i.e. already divided by the
number of tilings (``0.1/14``), at most 1; ``initial_value`` is a Q value, a consumer sets each weight to
``initial_value / features.n_active``. Step sizes, values and scales are bounded (:data:`MAX_MAGNITUDE`) so that
finite values cannot overflow to NaN weights.

Example:
    >>> from pts_torchrl.config import load_config
    >>> cfg = load_config("configs/mountain_car.yaml")
    >>> cfg.source.learner.kind, cfg.target_learner("ppr").initial_value
    ('q_lambda', -250.0)
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from pts_torchrl.facts.agent_options import Traces

Engine = Literal["fused", "torch"]
Dtype = Literal["float32", "float64"]
# EnvName and MappingName: the names of envs/registry.py's paper envs and MAPPING_ENVS
# (tests/envs/test_env_registry.py); an env config takes any registered name (register_env)
EnvName = Literal["mountain_car_2d", "mountain_car_3d", "cart_pole", "mario"]
StartKind = Literal["fixed", "uniform"]
FeatureKind = Literal["tile_coding", "tabular"]
OffsetKind = Literal["uniform", "asymmetric"]
LearnerKind = Literal["q_lambda", "sarsa_lambda"]
EpisodeEnd = Literal["standard", "authors_code"]
ShapingKind = Literal["none", "cart_pole_angle"]
Method = Literal["base", "ppr", "pts", "pts+ppr"]
MappingName = Literal["mountain_car_3d_to_2d", "mountain_car_3d_to_2d_x", "mountain_car_3d_to_2d_y", "identity",
                      "mario_drop_enemies"]
SourceKind = Literal["task", "artifact", "demonstrations", "random"]
CombineRule = Literal["mean", "ensemble"]
VoteRule = Literal["majority", "rank", "sum"]
LibraryRule = Literal["prq", "uniform"]

MAX_MAGNITUDE = 1e9
"""The largest initial Q value and shaping scale allowed (larger ones overflow the updates to NaN weights)."""

METHODS: tuple[Method, ...] = ("base", "ppr", "pts", "pts+ppr")
"""Every transfer method, in the paper's (and the figures') order."""


def _range(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False) -> dict[str, Any]:
    """Field metadata: the value must lie in the interval (open ends where asked)."""
    return {"range": (lo, hi, lo_open, hi_open)}


def _field(default: Any = dataclasses.MISSING, **range_kwargs: Any) -> Any:
    return field(default=default, metadata=_range(**range_kwargs))


@dataclass(frozen=True, kw_only=True)
class EngineConfig:
    """How the trials are run (architecture.md, "Seeds" and the fused path).

    Attributes:
        backend: ``fused`` (numba kernels) or ``torch`` (TensorDict modules); both give equal results.
        chunk_steps: ``T``, steps of uniform draws generated per chunk ``torch.rand((T, B, 2, K))``.
        dtype: floating type of weights and traces.
        device: ``cpu``, ``cuda`` or ``cuda:N`` (the fused backend runs on the CPU).
    """

    backend: Engine = "fused"
    chunk_steps: int = _field(1024, lo=1)
    dtype: Dtype = "float64"
    device: str = "cpu"


@dataclass(frozen=True, kw_only=True)
class MarioLevelConfig:
    """Mario level generation (SPEC 2, Mario): seed, difficulty, length in tiles, enemies, gaps."""

    seed: int = _field(lo=0)
    difficulty: int = _field(lo=0)
    length: int = _field(lo=40)
    enemies: bool
    gaps: bool = False


@dataclass(frozen=True, kw_only=True)
class EnvConfig:
    """One task's environment (SPEC 2).

    Attributes:
        name: which environment: one of :data:`EnvName`, or a name given by
            :func:`~pts_torchrl.envs.registry.register_env`.
        max_episode_steps: the episode cap, a truncation (Mario: 3000 ticks, a time-out).
        start: ``fixed`` (SPEC default start) or ``uniform`` (the SPEC's random-start option;
            Mountain Car only).
        pole_mass: Cart Pole only: 0.1 standard, 1.0 Heavy Cart Pole.
        level: Mario only: the level options.
    """

    name: str
    max_episode_steps: int = _field(lo=1)
    start: StartKind = "fixed"
    pole_mass: float | None = _field(None, lo=0.0, lo_open=True)
    level: MarioLevelConfig | None = None


@dataclass(frozen=True, kw_only=True)
class FeaturesConfig:
    """State features (SPEC 3 and architecture.md, "Tile coding").

    Attributes:
        kind: ``tile_coding`` (Mountain Car, Cart Pole) or ``tabular`` (Mario).
        n_tilings: tilings (tile coding; 1 for tabular).
        tiles_per_dim: intervals per dimension of one tiling's range (each grid has one more).
        ranges: ``[lo, hi]`` per observation dimension, in the env's units and order
            (Cart Pole angle in radians); inputs outside are clipped.
        offsets: ``uniform`` (tiling k offset by k/n_tilings of a tile) or ``asymmetric``.
        n_states: tabular only: number of states (Mario 7072).
    """

    kind: FeatureKind
    n_tilings: int = _field(1, lo=1)
    tiles_per_dim: int = _field(10, lo=1)
    ranges: tuple[tuple[float, float], ...] = ()
    offsets: OffsetKind = "uniform"
    n_states: int | None = _field(None, lo=1)

    @property
    def n_active(self) -> int:
        """Active features per state: ``n_tilings`` for tile coding, 1 for tabular."""
        return self.n_tilings if self.kind == "tile_coding" else 1


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """Q(lambda) / SARSA(lambda) with eligibility traces and epsilon-greedy (SPEC 1 and 3).

    Attributes:
        kind: ``q_lambda`` (Watkins) or ``sarsa_lambda``.
        alpha: step size per active feature (``0.1/14`` = alpha 0.1 over 14 tilings).
        gamma: discount, in (0, 1].
        epsilon: exploration probability, in [0, 1].
        lmbda: trace decay lambda, in [0, 1] (TorchRL's spelling; ``lambda`` is a Python keyword).
        initial_value: initial Q value (weights start at ``initial_value / n_active``).
        trace_threshold: traces below this are dropped.
        traces: ``replacing`` (the paper's: a visit sets ``e(s, a) = 1`` and the other actions' traces at the same
            features to 0; Singh & Sutton 1996) or ``accumulating`` (``e(s, a) <- e(s, a) + 1``, the other actions'
            untouched; Sutton & Barto 2018 eq. 12.5); both decay by ``gamma lambda`` and are cut to 0 at an
            episode end and after Watkins' non-greedy action. PTS's Phi (SARSA(lambda)) takes the same rule. The
            torch engine runs both, the fused engine ``replacing`` only (a config error).
        episode_end: ``standard`` (SPEC: a terminal's value is 0, the step cap truncates and bootstraps) or
            ``authors_code``, the authors' Java code (docs/authors_code.md): every step bootstraps on
            ``s'``, the cap ends an episode as a failure does, and one more update ``delta = F_end -
            Q(s_T, a_T)`` runs along the traces left (Cart Pole and Mountain Car as their RL framework,
            Mario as their Mario code, which also gives ``(s_T, a_T)`` a trace of 1); PTS's Phi is not
            updated at an end and keeps its traces.
    """

    kind: LearnerKind
    alpha: float = _field(lo=0.0, hi=1.0, lo_open=True)
    gamma: float = _field(lo=0.0, hi=1.0, lo_open=True)
    epsilon: float = _field(lo=0.0, hi=1.0)
    lmbda: float = _field(lo=0.0, hi=1.0)
    initial_value: float = _field(lo=-MAX_MAGNITUDE, hi=MAX_MAGNITUDE)
    trace_threshold: float = _field(1e-3, lo=0.0, hi=1.0)
    episode_end: EpisodeEnd = "standard"
    traces: Traces = "replacing"


@dataclass(frozen=True, kw_only=True)
class ShapingConfig:
    """Static state-potential shaping F = gamma Phi(s') - Phi(s) (SPEC 2, Cart Pole source).

    Attributes:
        kind: ``none`` or ``cart_pole_angle`` (Phi(s) = scale * (pi - |theta|), theta in radians).
        scale: the potential's factor (100 in the SPEC).
    """

    kind: ShapingKind = "none"
    scale: float = _field(1.0, lo=-MAX_MAGNITUDE, hi=MAX_MAGNITUDE)


@dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """One phase (source or target): environment, features, learner, shaping, episode count."""

    env: EnvConfig
    features: FeaturesConfig
    learner: LearnerConfig
    shaping: ShapingConfig = ShapingConfig()
    episodes: int = _field(lo=1)


@dataclass(frozen=True, kw_only=True)
class PTSConfig:
    """Policy Transfer using reward Shaping (SPEC 1).

    Attributes:
        beta: step size of the secondary value function Phi, per active feature.
        static: use the fixed Phi = R_pi of the paper's Eq. 2 instead of learning Phi.
        corrected_selection: choose actions on Q + Phi instead of Q alone.
    """

    beta: float = _field(lo=0.0, hi=1.0, lo_open=True)
    static: bool = False
    corrected_selection: bool = False


@dataclass(frozen=True, kw_only=True)
class PPRConfig:
    """Probabilistic policy reuse (SPEC 1): reuse probability psi, multiplied by decay per episode."""

    psi: float = _field(1.0, lo=0.0, hi=1.0)
    decay: float = _field(lo=0.0, hi=1.0)


@dataclass(frozen=True, kw_only=True)
class SourceConfig:
    """One entry of ``transfer.sources`` (docs/several_sources.md).

    Attributes:
        kind: ``task`` (the source task's greedy policy after ``episodes`` episodes, learned in the run),
            ``artifact`` (a saved policy file: trial ``b`` of it for trial ``b``, or its trial ``trial`` for all), ``demonstrations`` (an npz of (state, action)
            pairs) or ``random`` (a greedy policy of random Q weights drawn from ``seed``: a deliberately bad source).
        episodes: ``task`` only; ``null`` takes the transferred length of ``transfer.source_episodes``.
        path: ``artifact`` and ``demonstrations`` only. trial: ``artifact`` only. seed: ``random`` only.
        mapping: its inter-task mapping; ``null`` takes ``transfer.mapping``.
    """

    kind: SourceKind = "task"
    episodes: int | None = _field(None, lo=1)
    path: str | None = None
    trial: int | None = _field(None, lo=0)
    seed: int | None = _field(None, lo=0)
    mapping: MappingName | None = None


@dataclass(frozen=True, kw_only=True)
class CombineConfig:
    """How several sources are combined (docs/several_sources.md).

    Attributes:
        rule: PTS's ``mean`` (one Phi on the mean of the sources' R_pi) or ``ensemble`` (one Phi and one Q per source,
            actions by ``vote``; Brys et al. 2017).
        vote: ``majority``, ``rank`` or ``sum`` (of min-max normalised Q values).
        library: PPR's choice of the source to reuse each episode: ``prq`` (Fernandez & Veloso 2006's softmax over the
            mean return of each source's episodes, temperature ``tau_step`` x episodes) or ``uniform``.
    """

    rule: CombineRule = "mean"
    vote: VoteRule = "majority"
    library: LibraryRule = "prq"
    tau_step: float = _field(0.05, lo=0.0, hi=MAX_MAGNITUDE)


@dataclass(frozen=True, kw_only=True)
class TransferConfig:
    """What is transferred, when, and how (SPEC 1 and 4).

    Attributes:
        source_episodes: transfer the source policy after each of these episode counts.
        methods: the methods run on the target task.
        mapping: the inter-task mapping chi_S / chi_A / rho_A.
        pts: PTS options.
        ppr: PPR options.
        initial_value_overrides: per-method target initial Q value (Heavy CP: ppr and pts+ppr -1).
        sources: several sources used together (empty: the one source task, today's protocol); each
            ``source_episodes`` value then labels a target run and is the length of ``task`` entries without one.
        combine: how several sources are combined.
    """

    source_episodes: tuple[int, ...]
    methods: tuple[Method, ...] = METHODS
    mapping: MappingName
    pts: PTSConfig
    ppr: PPRConfig
    initial_value_overrides: dict[Method, float] = field(default_factory=dict)
    sources: tuple[SourceConfig, ...] = ()
    combine: CombineConfig = CombineConfig()


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """One experiment family: a source task, a target task and the transfer between them.

    Attributes:
        experiment: family name, written in the results' ``experiment`` column.
        profile: the profile applied when the file was resolved (a record; ``None`` for none).
        seed: base seed; each run uses ``s = derived_seed(seed, label)`` (learner draws from ``s``,
            environment from ``s + 1``; ``experiments/experiment.py``).
        trials: independent trials B per curve.
        checkpoint_every_s: wall-clock seconds between checkpoints; 0 disables checkpoints.
        engine: how trials are run.
        source: the source task (its learning curve is Fig. 1 / 4 / 7).
        target: the target task.
        transfer: the transfer protocol.
    """

    experiment: str
    profile: str | None = None
    seed: int = _field(lo=0)
    trials: int = _field(lo=1)
    checkpoint_every_s: float = _field(600.0, lo=0.0)
    engine: EngineConfig = EngineConfig()
    source: TaskConfig
    target: TaskConfig
    transfer: TransferConfig

    def target_learner(self, method: Method) -> LearnerConfig:
        """The target learner of ``method``, with its initial-value override applied."""
        override = self.transfer.initial_value_overrides.get(method)
        if override is None:
            return self.target.learner
        return dataclasses.replace(self.target.learner, initial_value=override)
