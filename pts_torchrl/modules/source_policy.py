"""Transferred source policies: the greedy policy of a learned linear Q, or any callable."""
from __future__ import annotations

from typing import Callable

import torch
from torch import nn

from pts_torchrl.modules.egreedy import greedy_action
from pts_torchrl.modules.linear_q import LinearQ
from pts_torchrl.modules.tile_coder import TileCoder


class GreedyPolicy(nn.Module):
    """pi_src(s, a) = 1 if ``a`` maximises the source Q at ``s`` (every tied action counts), else 0.

    Subclasses give ``n_actions`` and ``action_values(source_observation) -> [B, A_src]``.
    """

    def action_weights(self, source_observation: torch.Tensor) -> torch.Tensor:
        """``pi_src(s, .)`` ``[B, A_src]``: 1 for every greedy action, else 0."""
        values = self.action_values(source_observation)
        return (values == values.max(-1, keepdim=True).values).to(torch.float64)

    def sample(self, source_observation: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The greedy source action ``[B]``, ties broken uniformly by the uniforms ``u``."""
        return greedy_action(self.action_values(source_observation), u)


class GreedySourcePolicy(GreedyPolicy):
    """The greedy policy of a tile-coded (or tabular) :class:`LinearQ`.

    One source Q per trial (the source task is relearned in every trial, Brys et al. 2015 section 4).

    Example:
        >>> import torch
        >>> coder = TileCoder(1, 2, [(0.0, 1.0)])
        >>> q = LinearQ(1, n_actions=3, n_features=coder.n_features, n_active=1)
        >>> q.weight[0, 2] = 1.0
        >>> GreedySourcePolicy(coder, q).action_weights(torch.tensor([[0.3]]))
        tensor([[0., 0., 1.]], dtype=torch.float64)
    """

    def __init__(self, coder: TileCoder, q: LinearQ) -> None:
        super().__init__()
        self.coder, self.q = coder, q

    @property
    def n_actions(self) -> int:
        return self.q.n_actions

    def action_values(self, source_observation: torch.Tensor) -> torch.Tensor:
        return self.q.values(self.coder.indices(source_observation))


class CallableSourcePolicy(nn.Module):
    """A source policy given as any callable from source observations ``[B, d]`` to action probabilities.

    ``R_pi(s, a)`` is then the probability of ``a`` (e.g. a softmax policy, or a demonstrator's).

    Example:
        >>> import torch
        >>> policy = CallableSourcePolicy(lambda obs: torch.tensor([[0.25, 0.75]]).expand(obs.shape[0], 2), 2)
        >>> policy.sample(torch.zeros(2, 1), torch.tensor([0.1, 0.5]))
        tensor([0, 1])
    """

    def __init__(self, probabilities: Callable[[torch.Tensor], torch.Tensor], n_actions: int) -> None:
        super().__init__()
        self.probabilities, self.n_actions = probabilities, n_actions

    def action_weights(self, source_observation: torch.Tensor) -> torch.Tensor:
        weights = torch.as_tensor(self.probabilities(source_observation), dtype=torch.float64)
        if weights.shape != (source_observation.shape[0], self.n_actions):
            raise ValueError(
                f"the source policy must return probabilities of shape [B, {self.n_actions}], got {list(weights.shape)}"
            )
        return weights

    def sample(self, source_observation: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """An action drawn from the policy by inverse CDF with the uniforms ``u`` ``[B]``."""
        weights = self.action_weights(source_observation)
        cumulative = weights.cumsum(-1) / weights.sum(-1, keepdim=True)
        return (u[:, None] >= cumulative).sum(-1).clamp_(max=self.n_actions - 1)


SourcePolicy = GreedyPolicy | CallableSourcePolicy
