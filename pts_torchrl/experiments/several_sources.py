"""Several sources in one run (``transfer.sources``, docs/several_sources.md): resolving them, building the agent.

:func:`source_inputs` resolves a target run's sources for the engines (:class:`SourceInputs`); with one ``task``
entry of ``transfer.mapping`` it gives the plain source weights instead, so that run is today's run bit for bit.
:func:`several_source_agent` builds the torch path's Q, learner, behaviour and shaping from them.
"""
from __future__ import annotations

from typing import Callable

import torch
from torch import nn

from pts_torchrl.config.schema import ExperimentConfig, SourceConfig
from pts_torchrl.envs.trial_generators import trial_seeds
from pts_torchrl.experiments.agent_spec import AgentSpec
from pts_torchrl.experiments.factories import make_encoder, make_mapping, make_source_policy
from pts_torchrl.experiments.run_setup import SourceInputs
from pts_torchrl.modules import EpsilonGreedy, PolicyReuse, artifact_source_policy, identity_mapping
from pts_torchrl.modules.demonstrations import DemonstrationPolicy
from pts_torchrl.modules.ensemble import EnsembleLearner, EnsembleQ, EnsembleShaping
from pts_torchrl.modules.policy_library import PolicyLibraryReuse
from pts_torchrl.modules.source_set import MeanSourcePolicy
from pts_torchrl.modules.voting import VotingBehaviour

LIBRARY_STREAM = 2
"""The per-trial stream of PPR's per-episode choice of a source (0 and 1: the learner's and the env's draws)."""

RANDOM_SOURCE_STREAM = 3
"""The per-trial stream of a ``random`` source's weights (drawn from the entry's seed)."""


def task_lengths(entries: tuple[SourceConfig, ...], transferred: int) -> set[int]:
    """The source-run lengths whose policies the ``task`` entries read (``episodes: null`` reads ``transferred``)."""
    return {entry.episodes or transferred for entry in entries if entry.kind == "task"}


def is_one_task_source(cfg: ExperimentConfig) -> bool:
    """Whether ``transfer.sources`` is a single ``task`` entry of ``transfer.mapping``: today's one-source run."""
    sources = cfg.transfer.sources
    return len(sources) == 1 and sources[0].kind == "task" and sources[0].mapping in (None, cfg.transfer.mapping)


def random_weights(cfg: ExperimentConfig, seed: int) -> torch.Tensor:
    """A ``random`` source's Q weights ``[B, A_src, F_src]``, standard normal, one stream per trial."""
    from pts_torchrl.envs.registry import ENVS

    n_actions, n_features = ENVS[cfg.source.env.name].N_ACTIONS, make_encoder(cfg.source.features).n_features
    return torch.stack([torch.randn(n_actions, n_features, dtype=torch.float64,
                                    generator=torch.Generator().manual_seed(s))
                        for s in trial_seeds(seed, 0, cfg.trials, RANDOM_SOURCE_STREAM)])


def artifact_weights(cfg: ExperimentConfig, entry: SourceConfig) -> torch.Tensor:
    """An ``artifact`` entry without ``trial``: its Q weights, trial ``b`` of the file for trial ``b`` of the run."""
    from pts_torchrl.modules import load_source_policy

    policy, _ = load_source_policy(entry.path, expected_env=cfg.source.env.name)
    coder, expected = policy.coder, make_encoder(cfg.source.features)
    if type(coder) is not type(expected) or coder.n_features != expected.n_features or not all(
            torch.equal(getattr(coder, name), getattr(expected, name)) for name in ("low", "high", "offsets")
            if hasattr(expected, name)):
        raise ValueError(f"{entry.path}: the policy's tile coder is not source.features' (its weights would be read "
                         "through another coder); give the entry a trial: N (the policy keeps its own coder) or "
                         "make source.features the artifact's")
    weights = policy.q.weight
    if weights.shape[0] < cfg.trials:
        raise ValueError(f"{entry.path} holds {weights.shape[0]} trials' policies, the run has {cfg.trials} trials; "
                         "give the entry a trial: N (one policy for every trial)")
    return weights[:cfg.trials]


def source_inputs(cfg: ExperimentConfig, transferred: int,
                  task_weights: Callable[[int], torch.Tensor]) -> torch.Tensor | SourceInputs:
    """A target run's sources: ``task_weights(K)`` (the policy after ``K`` source episodes) for ``task`` entries."""
    entries = cfg.transfer.sources
    if is_one_task_source(cfg):
        return task_weights(entries[0].episodes or transferred)
    weights = []
    for entry in entries:
        if entry.kind == "task":
            weights.append(task_weights(entry.episodes or transferred))
        elif entry.kind == "random":
            weights.append(random_weights(cfg, entry.seed))
        else:
            weights.append(artifact_weights(cfg, entry) if entry.kind == "artifact" and entry.trial is None else None)
    return SourceInputs(entries, tuple(weights), cfg.source.env.name)


def library_draws(agent: AgentSpec) -> torch.Tensor:
    """PPR's uniforms of the library's per-episode choice ``[B, E + 1]``, one stream per trial."""
    return torch.stack([torch.rand(agent.episodes + 1, dtype=torch.float64, generator=torch.Generator().manual_seed(s))
                        for s in trial_seeds(agent.seed, agent.first_trial, agent.trials, LIBRARY_STREAM)])


def demonstration_policy(agent: AgentSpec, path: str, device: torch.device | str = "cpu") -> DemonstrationPolicy:
    """A ``demonstrations`` entry's policy over the source task's features."""
    return DemonstrationPolicy.from_file(make_encoder(agent.source_features, device), path,
                                         expected_env=agent.sources.source_env)


def _source_policy(agent: AgentSpec, entry: SourceConfig, weights: torch.Tensor | None, device: torch.device):
    if weights is not None:
        return make_source_policy(agent.source_features, weights.to(device))
    if entry.kind == "artifact":
        return artifact_source_policy(entry.path, entry.trial or 0, expected_env=agent.sources.source_env).to(device)
    return demonstration_policy(agent, entry.path, device)


def several_source_agent(agent: AgentSpec, n_actions: int, q: nn.Module, learner: nn.Module,
                         shaping: nn.Module | None, new_learner: Callable[[], tuple[nn.Module, nn.Module]],
                         new_pts: Callable[[object, object], nn.Module], device: torch.device):
    """Q, learner, behaviour and shaping of a run with several sources (``agent.combine`` says how).

    PPR reuses one source per episode (:class:`PolicyLibraryReuse`); PTS learns one Phi on the mean ``R_pi``
    (``mean``: :class:`MeanSourcePolicy`) or one Phi and one Q per source, actions by a vote (``ensemble``).
    ``new_learner()`` gives another (Q, learner) pair of the run's settings, ``new_pts(source, mapping)`` its PTS.
    """
    pairs = [(_source_policy(agent, entry, weights, device), make_mapping(entry.mapping or agent.mapping, n_actions,
                                                                          device))
             for entry, weights in zip(agent.sources.entries, agent.sources.weights)]
    combine, epsilon = agent.combine, agent.learner.epsilon
    behaviour = EpsilonGreedy(epsilon, device=device)
    if agent.ppr is not None:
        if len(pairs) == 1:
            behaviour = PolicyReuse(*pairs[0], agent.trials, epsilon, agent.ppr.psi, agent.ppr.decay, device=device)
        else:
            behaviour = PolicyLibraryReuse(pairs, agent.trials, epsilon, agent.ppr.psi, agent.ppr.decay,
                                           selection_draws=library_draws(agent), library=combine.library,
                                           tau_step=combine.tau_step, device=device)
    if agent.shaping not in ("dynamic", "static"):
        return q, learner, behaviour, shaping
    if len(pairs) == 1:
        return q, learner, behaviour, new_pts(*pairs[0])
    if combine.rule == "mean":
        return q, learner, behaviour, new_pts(MeanSourcePolicy(pairs), identity_mapping(n_actions, device))
    heads, learners = [q], [learner]
    for _ in pairs[1:]:
        head, head_learner = new_learner()
        heads.append(head)
        learners.append(head_learner)
    return (EnsembleQ(heads), EnsembleLearner(learners), VotingBehaviour(behaviour, combine.vote),
            EnsembleShaping([new_pts(*pair) for pair in pairs]))
