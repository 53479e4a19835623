"""Source policies from anything: a TorchRL actor or any module writing action values, or a saved artifact."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from pts_torchrl.modules.artifact import load_source_policy
from pts_torchrl.modules.source_policy import GreedyPolicy


class ActorSourcePolicy(GreedyPolicy):
    """The greedy policy of any action-value module: pi_src(s, a) = 1 for every maximiser of its Q(s, .).

    ``actor`` is a TensorDict module that writes ``action_value_key`` from ``observation_key`` (a
    TorchRL ``QValueActor``, a ``TensorDictSequential``), or any callable from source observations
    ``[B, d]`` to values ``[B, A_src]`` (an ``nn.Module``, a function). It is run without gradients under
    ``ExplorationType.DETERMINISTIC``, for any batch ``B``.

    Example:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> net = torch.nn.Linear(2, 3)
        >>> actor = TensorDictModule(net, in_keys=["observation"], out_keys=["action_value"])
        >>> policy = ActorSourcePolicy(actor, n_actions=3)
        >>> obs = torch.randn(5, 2)
        >>> bool(torch.equal(policy.action_weights(obs).argmax(-1), net(obs).argmax(-1)))
        True
    """

    def __init__(self, actor: TensorDictModuleBase | Callable[[torch.Tensor], torch.Tensor], n_actions: int, *,
                 observation_key: NestedKey = "observation", action_value_key: NestedKey = "action_value") -> None:
        super().__init__()
        self.actor, self.n_actions = actor, n_actions
        self.observation_key, self.action_value_key = observation_key, action_value_key

    @torch.no_grad()
    def action_values(self, source_observation: torch.Tensor) -> torch.Tensor:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            if isinstance(self.actor, TensorDictModuleBase):
                td = TensorDict({self.observation_key: source_observation}, batch_size=source_observation.shape[:1])
                values = self.actor(td).get(self.action_value_key)
            else:
                values = self.actor(source_observation)
        if values.shape != (source_observation.shape[0], self.n_actions):
            raise ValueError(f"the source actor must give action values [B, {self.n_actions}] for observations "
                             f"[B, ...], got {list(values.shape)}")
        return values


class TrialQ(nn.Module):
    """Trial ``trial``'s Q of a :class:`GreedySourcePolicy` (weights ``[A, F]``), for any batch of observations."""

    def __init__(self, source: GreedyPolicy, trial: int) -> None:
        super().__init__()
        if not 0 <= trial < source.q.applied_weight.shape[0]:
            raise ValueError(f"the source policy holds trials 0..{source.q.applied_weight.shape[0] - 1}, got trial={trial}")
        self.coder = source.coder
        self.register_buffer("weight", source.q.weight[trial].clone())

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.weight[:, self.coder.indices(observation)].sum(-1).T


def artifact_source_policy(path: str | Path, trial: int = 0, *, expected_env: str | None = None) -> ActorSourcePolicy:
    """One trial's greedy source policy from a saved artifact (:func:`save_source_policy`), for any batch.

    Example:
        >>> import tempfile, torch
        >>> from pts_torchrl.modules import GreedySourcePolicy, LinearQ, TileCoder, save_source_policy
        >>> coder = TileCoder(2, 4, [(-1.0, 1.0)])
        >>> q = LinearQ(3, n_actions=2, n_features=coder.n_features, n_active=2)
        >>> _ = q.weight.normal_(generator=torch.Generator().manual_seed(0))
        >>> path = tempfile.mkdtemp() + "/source.pt"
        >>> _ = save_source_policy(path, GreedySourcePolicy(coder, q), source_env="toy", episodes=1, seed=0)
        >>> obs, policy = torch.linspace(-1, 1, 3)[:, None], artifact_source_policy(path, trial=2)
        >>> policy.action_values(torch.zeros(7, 1)).shape  # any batch
        torch.Size([7, 2])
        >>> bool(torch.equal(policy.action_values(obs)[2], q.values(coder.indices(obs))[2]))  # trial 2 at obs[2]
        True
    """
    source, _ = load_source_policy(path, expected_env=expected_env)
    return ActorSourcePolicy(TrialQ(source, trial), source.n_actions)
