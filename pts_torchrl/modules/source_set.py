"""Several sources as one: the soft vote of their secondary rewards (Brys et al. 2017, ensembles of shapings)."""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from pts_torchrl.modules.egreedy import greedy_action
from pts_torchrl.modules.mappings import InterTaskMapping
from pts_torchrl.modules.source_policy import SourcePolicy


def secondary_rewards(source_policy: SourcePolicy, mapping: InterTaskMapping, observation: torch.Tensor) -> torch.Tensor:
    """PTS's ``R_pi(s, .) = mean_i pi_src(chi_S,i(s), chi_A(.))`` ``[B, A]`` for target observations ``[B, d]``
    (Brys et al. 2015, the mean over every state-mapping alternative)."""
    total = torch.zeros(observation.shape[0], mapping.n_target_actions, dtype=torch.float64, device=observation.device)
    for state_map in mapping.state_maps:
        total = total + source_policy.action_weights(state_map(observation))[:, mapping.action_map]
    return total / len(mapping.state_maps)


class MeanSourcePolicy(nn.Module):
    """Sources ``k = 1..K`` with their own mappings as one policy over the *target* task:
    ``pi(s, a) = 1/K sum_k R_pi^k(s, a)`` (a soft vote of the sources' advice).

    Used with :func:`~pts_torchrl.modules.identity_mapping` of the target's actions, PTS then learns one Phi on the
    combined secondary reward ``-1/K sum_k R_pi^k`` (the "linear" combination of shapings, Brys et al., "Multi-
    objectivization and ensembles of shapings in reinforcement learning", Neurocomputing 2017). :meth:`sample` is the
    greedy action of the combined advice, ties broken by ``u``.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import CallableSourcePolicy, identity_mapping
        >>> left = CallableSourcePolicy(lambda obs: torch.tensor([[1.0, 0.0]]).expand(obs.shape[0], 2), 2)
        >>> both = CallableSourcePolicy(lambda obs: torch.tensor([[1.0, 1.0]]).expand(obs.shape[0], 2), 2)
        >>> MeanSourcePolicy([(left, identity_mapping(2)), (both, identity_mapping(2))]).action_weights(torch.zeros(1, 1))
        tensor([[1.0000, 0.5000]], dtype=torch.float64)
    """

    def __init__(self, sources: Sequence[tuple[SourcePolicy, InterTaskMapping]]) -> None:
        super().__init__()
        if not sources:
            raise ValueError("MeanSourcePolicy needs at least one (source policy, mapping) pair")
        actions = {mapping.n_target_actions for _, mapping in sources}
        if len(actions) != 1:
            raise ValueError(f"the mappings give different numbers of target actions: {sorted(actions)}")
        self.policies = nn.ModuleList(policy for policy, _ in sources)
        self.mappings = nn.ModuleList(mapping for _, mapping in sources)
        self.n_actions = actions.pop()

    def action_weights(self, observation: torch.Tensor) -> torch.Tensor:
        """``1/K sum_k R_pi^k(s, .)`` ``[B, A]`` for target observations ``[B, d]``."""
        total = sum(secondary_rewards(p, m, observation) for p, m in zip(self.policies, self.mappings))
        return total / len(self.policies)

    def sample(self, observation: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The greedy action ``[B]`` of the combined advice, ties broken uniformly by ``u``."""
        return greedy_action(self.action_weights(observation), u)
