"""One resolved, typed description of the agent of a run: what both engines build, decided once.

:func:`describe` turns a :class:`~pts_torchrl.experiments.run_setup.RunSetup` (the config, the phase, the
method) into an :class:`AgentSpec`, once per run (:func:`~pts_torchrl.experiments.engines.make_run`), and hands
it to the engine's run class: :class:`~pts_torchrl.experiments.runs.TorchRun` translates it into
TensorDict modules and :class:`~pts_torchrl.experiments.fused_run.FusedRun` /
:class:`~pts_torchrl.experiments.mario_fused_run.MarioFusedRun` into kernel arguments. Neither
re-decides anything: which shaping, whether selection is corrected, PPR's parameters, the learner's
initial value and the trials' env seeds are read from here.

Example:
    >>> import torch
    >>> from pts_torchrl.config import load_config
    >>> from pts_torchrl.experiments.run_setup import RunSetup, SourceInputs, RunSpec
    >>> cfg = load_config("configs/cart_pole.yaml", "quick", ["transfer.pts.static=true"])
    >>> spec, source = RunSpec("target", 25, "pts+ppr", 7, 3), torch.zeros(20, 2, 468512)
    >>> agent = describe(RunSetup(cfg.target, cfg.target_learner("pts+ppr"), spec, cfg, source))
    >>> agent.shaping, agent.learner.initial_value, agent.ppr.decay, len(agent.env_seeds)
    ('static', -1.0, 0.99, 20)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from pts_torchrl.config.schema import CombineConfig, EnvConfig, FeaturesConfig, LearnerConfig, MappingName, PPRConfig
from pts_torchrl.experiments.run_setup import RunSetup, SourceInputs
from pts_torchrl.facts.agent_options import EpisodeEnd as EpisodeEndSemantics
from pts_torchrl.facts.agent_options import Shaping


@dataclass(frozen=True)
class AgentSpec:
    """The agent of one run of ``trials`` trials, every choice resolved (docs/architecture.md).

    Attributes:
        env, features: the task's environment and state features.
        learner: Q(lambda) / SARSA(lambda), with the method's initial-value override applied.
        episode_end: the learner's ``episode_end`` resolved for the env: ``authors_code`` is the authors' RL
            framework on Cart Pole and Mountain Car and their Mario code on Mario (docs/authors_code.md).
        shaping: ``state``, the static potential ``scale (pi - |theta|)`` (Cart Pole source), with
            ``potential_scale``; ``dynamic`` PTS learns Phi on ``-R_pi`` with step size ``beta`` (per active
            feature); ``static`` PTS uses ``Phi = R_pi`` (Brys et al. 2015, Eq. 2).
        corrected_selection: act greedily on ``Q + Phi`` (``Q + R_pi`` with static PTS); PTS only.
        ppr: PPR's reuse probability and decay, ``None`` without PPR.
        mapping, source_features, source_weights ``[B, A_src, F_src]``: the source policy and the
            inter-task mapping (PTS and PPR; ``None`` otherwise).
        trials, first_trial, episodes, seed (of the learner's draws), env_seeds (one per trial), backend, dtype,
            device, chunk_steps: the run (trials ``first_trial ..`` of a run split into blocks) and its engine.
        sources, combine: several sources (``transfer.sources``; then ``source_weights`` is ``None``) and how they
            are combined; ``None`` for one source.
    """

    env: EnvConfig
    features: FeaturesConfig
    learner: LearnerConfig
    episode_end: EpisodeEndSemantics
    shaping: Shaping
    potential_scale: float
    beta: float
    corrected_selection: bool
    ppr: PPRConfig | None
    mapping: MappingName | None
    source_features: FeaturesConfig | None
    source_weights: torch.Tensor | None
    trials: int
    first_trial: int
    episodes: int
    seed: int
    env_seeds: tuple[int, ...]
    backend: Literal["fused", "torch"]
    dtype: Literal["float32", "float64"]
    device: str
    chunk_steps: int
    sources: SourceInputs | None = None
    combine: CombineConfig | None = None

    @property
    def uses_source(self) -> bool:
        """Whether the agent reads the source policy (PTS or PPR)."""
        return self.shaping in ("dynamic", "static") or self.ppr is not None


def episode_end_semantics(learner: LearnerConfig, env: EnvConfig) -> EpisodeEndSemantics:
    """``standard``, or the authors' code of the env's domain: ``mario_code`` on Mario, else ``framework``."""
    if learner.episode_end == "standard":
        return "standard"
    return "mario_code" if env.name == "mario" else "framework"


def describe(setup: RunSetup) -> AgentSpec:
    """The agent of ``setup``: its phase's task and learner, the method's transfer options, the engine's settings."""
    cfg, task, method = setup.cfg, setup.task, setup.spec.method
    pts, ppr = method in ("pts", "pts+ppr"), method in ("ppr", "pts+ppr")
    shaping: Shaping = "none"
    if task.shaping.kind == "cart_pole_angle":
        shaping = "state"
    if pts:
        shaping = "static" if cfg.transfer.pts.static else "dynamic"
    transfer = pts or ppr
    if transfer and setup.source_weights is None:
        raise ValueError(f"method {method!r} needs the source policy's weights (RunSetup.source_weights)")
    several = isinstance(setup.source_weights, SourceInputs)
    return AgentSpec(
        env=task.env, features=task.features, learner=setup.learner,
        episode_end=episode_end_semantics(setup.learner, task.env), shaping=shaping,
        potential_scale=task.shaping.scale, beta=cfg.transfer.pts.beta,
        corrected_selection=pts and cfg.transfer.pts.corrected_selection, ppr=cfg.transfer.ppr if ppr else None,
        mapping=cfg.transfer.mapping if transfer else None, source_features=cfg.source.features if transfer else None,
        source_weights=setup.source_weights if transfer and not several else None, trials=cfg.trials,
        first_trial=setup.first_trial, episodes=setup.spec.episodes, seed=setup.spec.seed,
        env_seeds=tuple(setup.env_seeds), backend=cfg.engine.backend, dtype=cfg.engine.dtype,
        device=cfg.engine.device, chunk_steps=cfg.engine.chunk_steps,
        sources=setup.source_weights if transfer and several else None,
        combine=cfg.transfer.combine if transfer and several else None)
