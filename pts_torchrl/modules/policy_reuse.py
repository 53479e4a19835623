"""Probabilistic policy reuse (PPR; Fernandez & Veloso 2006) as a batched exploration module."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from pts_torchrl.modules.draw_slots import N_DRAWS, U_CHI, U_REUSE, U_RHO, U_TIE
from pts_torchrl.modules.egreedy import epsilon_greedy, is_greedy
from pts_torchrl.modules.mappings import InterTaskMapping
from pts_torchrl.modules.source_policy import SourcePolicy


class PolicyReuse(TensorDictModuleBase):
    """With probability psi take the mapped source action ``rho_A(pi_src(chi_S(s)))``, else epsilon-greedy.

    psi (a buffer ``[B]``, one per trial) starts at ``psi`` and is multiplied by ``decay`` at the end
    of every episode of that trial (:meth:`end_episodes`). Ambiguous mappings are sampled. The
    ``"greedy"`` output is whether the action maximises Q, so Watkins' Q(lambda) cuts its traces
    after a reused action that is not greedy.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import CallableSourcePolicy, identity_mapping
        >>> source = CallableSourcePolicy(lambda obs: torch.tensor([[0.0, 1.0]]).expand(obs.shape[0], 2), 2)
        >>> ppr = PolicyReuse(source, identity_mapping(2), batch_size=3, epsilon=0.0, psi=1.0, decay=0.5)
        >>> action, greedy = ppr.select(torch.tensor([[1.0, 0.0]] * 3), torch.zeros(3, 1), torch.zeros(3, 6))
        >>> action.tolist(), greedy.tolist()
        ([1, 1, 1], [False, False, False])
        >>> ppr.end_episodes(torch.tensor([True, False, True])); ppr.psi.tolist()
        [0.5, 1.0, 0.5]
    """

    def __init__(
        self,
        source_policy: SourcePolicy,
        mapping: InterTaskMapping,
        batch_size: int,
        epsilon: float,
        psi: float = 1.0,
        decay: float = 0.99,
        *,
        action_value_key: NestedKey = "action_value",
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        greedy_key: NestedKey = "greedy",
        draws_key: NestedKey = "draws",
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        super().__init__()
        for name, value in (("epsilon", epsilon), ("psi", psi), ("decay", decay)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"PolicyReuse {name} must lie in [0, 1], got {value}")
        if source_policy.n_actions != mapping.n_source_actions:
            raise ValueError(
                f"the source policy has {source_policy.n_actions} actions but the mapping's rho_A maps "
                f"{mapping.n_source_actions}"
            )
        self.source_policy, self.mapping, self.epsilon, self.decay = source_policy, mapping, epsilon, decay
        self.keys = (action_value_key, observation_key, action_key, greedy_key, draws_key)
        self.in_keys = [action_value_key, observation_key]
        self.out_keys = [action_key, greedy_key]
        self.generator = generator
        self.register_buffer("psi", torch.full((batch_size,), float(psi), dtype=torch.float64, device=device))

    def reused_action(self, observation: torch.Tensor, draws: torch.Tensor) -> torch.Tensor:
        """``rho_A(pi_src(chi_S(s)))`` ``[B]`` with the mappings sampled from ``draws``."""
        source_observation = self.mapping.sample_state(observation, draws[:, U_CHI])
        source_action = self.source_policy.sample(source_observation, draws[:, U_TIE])
        return self.mapping.reuse_action(source_action, draws[:, U_RHO])

    def select(self, action_value: torch.Tensor, observation: torch.Tensor, draws: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action ``[B]`` and greedy flag ``[B]`` from Q ``[B, A]``, observations and draws ``[B, 6]``."""
        action, _ = epsilon_greedy(action_value, draws, self.epsilon)
        reuse = draws[:, U_REUSE] < self.psi
        action = torch.where(reuse, self.reused_action(observation, draws), action)
        return action, is_greedy(action_value, action)

    def end_episodes(self, mask: torch.Tensor) -> None:
        """``psi <- psi * decay`` for the trials whose episode ended (``mask`` ``[B]``)."""
        self.psi.copy_(torch.where(mask, self.psi * self.decay, self.psi))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action_value_key, observation_key, action_key, greedy_key, draws_key = self.keys
        action_value = tensordict.get(action_value_key)
        draws = tensordict.get(draws_key, None)
        if draws is None:
            draws = torch.rand((action_value.shape[0], N_DRAWS), generator=self.generator, dtype=torch.float64)
        action, greedy = self.select(action_value, tensordict.get(observation_key), draws)
        tensordict.set(action_key, action)
        tensordict.set(greedy_key, greedy)
        return tensordict
