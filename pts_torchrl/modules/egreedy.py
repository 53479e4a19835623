"""Epsilon-greedy exploration over batched action values, recording whether the action was greedy."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from pts_torchrl.modules.draw_slots import N_DRAWS, U_ACTION, U_EXPLORE, U_TIE


def pick(u: torch.Tensor, n: int) -> torch.Tensor:
    """``floor(u * n)`` as int64 in ``[0, n)`` for uniforms ``u`` in ``[0, 1)``."""
    return torch.floor(u * n).to(torch.int64).clamp_(max=n - 1)


def greedy_action(action_value: torch.Tensor, u_tie: torch.Tensor) -> torch.Tensor:
    """The greedy action ``[B]``, ties broken uniformly: the ``floor(u_tie n_ties)``-th maximiser."""
    is_max = action_value == action_value.max(-1, keepdim=True).values
    n_ties = is_max.sum(-1)
    rank = torch.minimum(torch.floor(u_tie * n_ties).to(torch.int64), n_ties - 1)
    chosen = is_max & (is_max.cumsum(-1) == (rank + 1)[:, None])
    return chosen.to(torch.int8).argmax(-1)


def is_greedy(action_value: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """``Q(s, a) == max_b Q(s, b)`` per trial ``[B]`` (Watkins' cut condition is its negation)."""
    taken = action_value.gather(-1, action[:, None]).squeeze(-1)
    return taken == action_value.max(-1).values


def epsilon_greedy(action_value: torch.Tensor, draws: torch.Tensor, epsilon: float | torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Epsilon-greedy action and greedy flag from action values ``[B, A]`` and draws ``[B, N_DRAWS]``.

    With probability epsilon (``u_explore < epsilon``) the action is uniform, ``floor(u_action A)``;
    otherwise greedy with uniform tie-breaking (Sutton & Barto 2018, section 2.2).
    """
    n_actions = action_value.shape[-1]
    explore = draws[:, U_EXPLORE] < epsilon
    action = torch.where(explore, pick(draws[:, U_ACTION], n_actions), greedy_action(action_value, draws[:, U_TIE]))
    return action, is_greedy(action_value, action)


class EpsilonGreedy(TensorDictModuleBase):
    """Epsilon-greedy exploration following TorchRL's ``EGreedyModule`` conventions, batched over trials.

    Reads ``"action_value"`` ``[B, A]`` and writes ``"action"`` ``[B]`` and ``"greedy"`` ``[B]`` (whether
    the action maximises Q; Watkins' Q(lambda) cuts its traces when it does not). Uniform draws are read
    from ``draws_key`` when present (so two implementations can share random numbers), else drawn from
    ``generator``.

    Args:
        epsilon: exploration probability, a registered buffer.

    Keyword Args:
        action_value_key, action_key, greedy_key, draws_key: tensordict keys.
        generator: the torch.Generator used when no draws are given.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = EpsilonGreedy(0.0)
        >>> td = policy(TensorDict({"action_value": torch.tensor([[0.0, 2.0, 1.0]])}, batch_size=[1]))
        >>> td["action"], td["greedy"]
        (tensor([1]), tensor([True]))
    """

    def __init__(
        self,
        epsilon: float,
        *,
        action_value_key: NestedKey = "action_value",
        action_key: NestedKey = "action",
        greedy_key: NestedKey = "greedy",
        draws_key: NestedKey = "draws",
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
    ) -> None:
        super().__init__()
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
        self.action_value_key, self.action_key, self.greedy_key, self.draws_key = (
            action_value_key, action_key, greedy_key, draws_key,
        )
        self.in_keys = [action_value_key]
        self.out_keys = [action_key, greedy_key]
        self.generator = generator
        self.register_buffer("epsilon", torch.tensor(float(epsilon), dtype=torch.float64, device=device))

    def select(self, action_value: torch.Tensor, observation: torch.Tensor, draws: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action and greedy flag ``[B]`` (the behaviour interface shared with :class:`PolicyReuse`)."""
        return epsilon_greedy(action_value, draws, self.epsilon)

    def end_episodes(self, mask: torch.Tensor) -> None:
        """Nothing to anneal at an episode's end (epsilon is constant in the paper)."""

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action_value = tensordict.get(self.action_value_key)
        draws = tensordict.get(self.draws_key, None)
        if draws is None:
            draws = torch.rand((action_value.shape[0], N_DRAWS), generator=self.generator, dtype=torch.float64)
        action, greedy = epsilon_greedy(action_value, draws, self.epsilon)
        tensordict.set(self.action_key, action)
        tensordict.set(self.greedy_key, greedy)
        return tensordict
