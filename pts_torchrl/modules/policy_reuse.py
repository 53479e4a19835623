"""Probabilistic policy reuse (PPR; Fernandez & Veloso 2006) as a batched exploration module."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from pts_torchrl.kernels import Backend
from pts_torchrl.facts.draw_slots import U_CHI, U_REUSE, U_RHO, U_TIE
from pts_torchrl.modules.egreedy import Exploration, epsilon_greedy, is_greedy
from pts_torchrl.modules.mappings import InterTaskMapping
from pts_torchrl.modules.source_policy import SourcePolicy


def reused_action(source_policy: SourcePolicy, mapping: InterTaskMapping, observation: torch.Tensor,
                  draws: torch.Tensor) -> torch.Tensor:
    """``rho_A(pi_src(chi_S(s)))`` ``[B]``: the mapped source action, chi_S, ties and rho_A sampled from ``draws``."""
    source_observation = mapping.sample_state(observation, draws[:, U_CHI])
    source_action = source_policy.sample(source_observation, draws[:, U_TIE])
    return mapping.reuse_action(source_action, draws[:, U_RHO])


class PolicyReuse(Exploration):
    """With probability psi take the mapped source action ``rho_A(pi_src(chi_S(s)))``, else epsilon-greedy.

    Probabilistic policy reuse (Fernandez & Veloso 2006), a drop-in for TorchRL's ``EGreedyModule``
    (:class:`~pts_torchrl.modules.egreedy.Exploration`: action spec, exploration type, any batch
    shape, draws on the input's device, epsilon annealed by :meth:`step`, float32 with a spec). psi is a buffer: ``[B]``
    (one per trial, the paper path) with ``batch_size``, else one scalar. It is multiplied by
    ``decay`` at the end of every episode: :meth:`end_episodes` (the paper path, per trial) or
    :meth:`anneal` on a collected batch (reads ``("next", "done")``). Ambiguous mappings are sampled.
    The ``"greedy"`` output is whether the action maximises Q, so Watkins' Q(lambda) cuts its traces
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
        batch_size: int | None = None,
        epsilon: float = 0.0,
        psi: float = 1.0,
        decay: float = 0.99,
        *,
        eps_end: float | None = None,
        annealing_num_steps: int = 1000,
        spec=None,
        action_value_key: NestedKey = "action_value",
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        greedy_key: NestedKey = "greedy",
        draws_key: NestedKey = "draws",
        done_key: NestedKey = ("next", "done"),
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        backend: Backend = "auto",
        dtype: torch.dtype | None = None,
    ) -> None:
        keys = dict(action_value_key=action_value_key, observation_key=observation_key, action_key=action_key,
                    greedy_key=greedy_key, draws_key=draws_key)
        super().__init__(epsilon, eps_end, annealing_num_steps, spec, keys, generator, device, persistent=False,
                         backend=backend, dtype=dtype)
        for name, value in (("psi", psi), ("decay", decay)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"PolicyReuse {name} must lie in [0, 1], got {value}")
        if source_policy.n_actions != mapping.n_source_actions:
            raise ValueError(
                f"the source policy has {source_policy.n_actions} actions but the mapping's rho_A maps "
                f"{mapping.n_source_actions}"
            )
        self.source_policy, self.mapping, self.decay, self.done_key = source_policy, mapping, decay, done_key
        self.in_keys = [action_value_key, observation_key]
        shape = () if batch_size is None else (batch_size,)
        self.register_buffer("psi", torch.full(shape, float(psi), dtype=torch.float64, device=device))

    def reused_action(self, observation: torch.Tensor, draws: torch.Tensor) -> torch.Tensor:
        """``rho_A(pi_src(chi_S(s)))`` ``[B]`` with the mappings sampled from ``draws``."""
        return reused_action(self.source_policy, self.mapping, observation, draws)

    def select(self, action_value: torch.Tensor, observation: torch.Tensor, draws: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action ``[B]`` and greedy flag ``[B]`` from Q ``[B, A]``, observations and draws ``[B, 6]``."""
        if self.psi.ndim and self.psi.shape[0] != action_value.shape[0]:
            raise ValueError(f"PolicyReuse holds psi for {self.psi.shape[0]} trials, got a batch of "
                             f"{action_value.shape[0]}; leave batch_size=None for one psi shared by any batch")
        action, _ = epsilon_greedy(action_value, draws, self.epsilon, self.backend)
        reuse = draws[:, U_REUSE] < self.psi
        action = torch.where(reuse, self.reused_action(observation, draws), action)
        return action, is_greedy(action_value, action)

    def end_episodes(self, mask: torch.Tensor) -> None:
        """``psi <- psi * decay`` once per ended episode (``mask`` ``[B]``): per trial, or all for a scalar psi."""
        if self.psi.ndim:
            self.psi.copy_(torch.where(mask, self.psi * self.decay, self.psi))
        else:
            self.psi.mul_(self.decay ** mask.sum().to(torch.float64))  # as anneal: no host sync

    def anneal(self, batch: TensorDictBase) -> None:
        """:meth:`end_episodes` for every episode that ended in a collected ``batch`` ``[*B, T]`` (``done_key``)."""
        done = batch.get(self.done_key).reshape(batch.batch_size).to(torch.float64)
        ended = done.reshape(self.psi.shape[0], -1).sum(-1) if self.psi.ndim else done.sum()
        self.psi.mul_(self.decay ** ended)
