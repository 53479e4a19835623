"""The options of a fused agent, one typed record: what the fused engines take of a run's agent description.

``experiments/fused_run.py`` builds it once from the :class:`~pts_torchrl.experiments.agent_spec.AgentSpec`
(``agent_options``); :meth:`~pts_torchrl.kernels.FusedAgent.create` and
:meth:`~pts_torchrl.kernels.FusedAgent.mario` read it field by field, so a config value can be followed
into the kernels by its name.

>>> AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95, epsilon=0.1).shaping
'none'
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

Algorithm = Literal["q_lambda", "sarsa_lambda"]
Shaping = Literal["none", "dynamic", "static", "state"]
EpisodeEnd = Literal["standard", "framework", "mario_code"]
Traces = Literal["replacing", "accumulating"]
"""The vocabulary both engines and the agent description share (``learners/td_lambda.py``,
``experiments/agent_spec.py``, ``config/schema.py``'s ``Traces`` take these names from here)."""


@dataclass(frozen=True)
class AgentOptions:
    """A fused agent's learner, shaping, selection, reuse and episode-end choices (docs/architecture.md).

    Attributes:
        algorithm: Watkins ``q_lambda`` or ``sarsa_lambda``; ``alpha`` (per active feature), ``gamma``,
            ``lmbda``, ``epsilon``, ``trace_threshold``: the learner (``learner.*`` of the config).
        traces: ``replacing`` (Singh & Sutton 1996: lazily applied) or ``accumulating`` (``e <- gamma lambda e + 1``,
            applied eagerly); :class:`~pts_torchrl.kernels.FusedAgent` allocates that structure.
        shaping: ``none``, ``dynamic`` PTS (Phi learned with step size ``beta``), ``static`` PTS
            (``Phi = R_pi``) or ``state`` (``potential_scale (pi - |s[potential_dim]|)``, Cart Pole's source).
        corrected_selection: act greedily on ``Q + Phi`` (``transfer.pts.corrected_selection``).
        ppr_decay: PPR's psi decay per episode; ``None`` without PPR.
        episode_end: ``standard`` or the authors' ``framework`` / ``mario_code`` (docs/authors_code.md).
        cap: the episode cap, a truncation (``env.max_episode_steps``); ``None``: the env's own
            (classic control: its ``EPISODE_CAP``; Mario: the game's time limit).
    """

    algorithm: Algorithm
    alpha: float
    gamma: float
    lmbda: float
    epsilon: float
    trace_threshold: float = 1e-3
    traces: Traces = "replacing"
    shaping: Shaping = "none"
    beta: float = 0.0
    potential_scale: float = 100.0
    potential_dim: int = 2
    corrected_selection: bool = False
    ppr_decay: float | None = None
    episode_end: EpisodeEnd = "standard"
    cap: int | None = None

    def __post_init__(self) -> None:
        if self.algorithm not in get_args(Algorithm):
            raise ValueError(f"unknown algorithm {self.algorithm!r}; use 'q_lambda' or 'sarsa_lambda'")
        if self.traces not in get_args(Traces):
            raise ValueError(f"traces must be one of {sorted(get_args(Traces))}, got {self.traces!r}")
        if self.shaping not in get_args(Shaping):
            raise ValueError(f"shaping must be one of {sorted(get_args(Shaping))}, got {self.shaping!r}")

    @property
    def uses_source(self) -> bool:
        """Whether the agent reads a source policy (PTS or PPR)."""
        return self.shaping in ("dynamic", "static") or self.ppr_decay is not None
