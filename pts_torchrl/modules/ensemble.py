"""An ensemble of shaped learners: one Q and one PTS shaping per source, learned in parallel (Brys et al. 2017).

Brys, Harutyunyan, Vrancx, Nowe & Taylor, "Multi-objectivization and ensembles of shapings in reinforcement
learning", Neurocomputing 2017: learner ``k`` learns ``Q_k`` on ``r + F_k`` from one shared stream of experience,
with ``F_k`` PTS's shaping from source ``k`` (its own Phi_k learned on ``-R_pi^k``); the behaviour is a vote over the
``Q_k`` (:class:`~pts_torchrl.modules.voting.VotingBehaviour`). Each learner learns off-policy from the others'
actions, as Harutyunyan et al. (2015, "Off-policy reward shaping with ensembles") learn several shaped value
functions in parallel. Layout: learner ``k`` of trial ``b`` is row ``[k, b]``, so the trainer's ``r [B] + F [K, B]``
broadcasts to the ensemble's rewards ``[K, B]``.
"""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from pts_torchrl.modules.transition import Transition


class EnsembleQ(nn.Module):
    """Q heads ``Q_1..Q_K`` over the same features: ``values(x) -> [K, B, A]``.

    Example:
        >>> from pts_torchrl.modules import LinearQ
        >>> heads = EnsembleQ([LinearQ(2, 3, 4, 1, -1.0), LinearQ(2, 3, 4, 1, 0.0)])
        >>> heads.values(torch.tensor([[0], [1]])).shape
        torch.Size([2, 2, 3])
    """

    def __init__(self, heads: Sequence[nn.Module]) -> None:
        super().__init__()
        self.heads = nn.ModuleList(heads)

    def values(self, features: torch.Tensor) -> torch.Tensor:
        return torch.stack([head.values(features) for head in self.heads])

    def exact_weight(self) -> torch.Tensor:
        """Every head's weights, trial first: ``[B, K, A, F]``."""
        return torch.stack([head.exact_weight() for head in self.heads], 1)


class EnsembleLearner(nn.Module):
    """One learner per head of an :class:`EnsembleQ` (e.g. :class:`~pts_torchrl.learners.TDLambda`), each updated on
    its own row of rewards ``[K, B]``, next values ``[K, B, A]`` and greedy flags ``[K, B]``; the transition's
    features, actions and ends are shared."""

    def __init__(self, learners: Sequence[nn.Module]) -> None:
        super().__init__()
        self.learners = nn.ModuleList(learners)
        self.episode_end = "standard"

    def update(self, features: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, next_values: torch.Tensor,
               next_action: torch.Tensor, next_greedy: torch.Tensor, terminated: torch.Tensor, done: torch.Tensor,
               active: torch.Tensor | None = None) -> torch.Tensor:
        """Each learner's TD error, ``[K, B]``."""
        return torch.stack([learner.update(features, action, reward[k], next_values[k], next_action, next_greedy[k],
                                           terminated, done, active) for k, learner in enumerate(self.learners)])


class EnsembleShaping(nn.Module):
    """PTS shapings ``F_1..F_K``, one per source, over the same transition: ``shaping_reward -> [K, B]``."""

    def __init__(self, shapings: Sequence[nn.Module]) -> None:
        super().__init__()
        self.shapings = nn.ModuleList(shapings)

    def shaping_reward(self, transition: Transition) -> torch.Tensor:
        return torch.stack([shaping.shaping_reward(transition) for shaping in self.shapings])
