"""One-step semi-gradient Q-learning and SARSA for differentiable Q heads (the neural path)."""
from __future__ import annotations

from typing import Callable, Iterable, Literal

import torch
from torch import nn

from pts_torchrl.learners.td_errors import q_learning_td_error, sarsa_td_error

Algorithm = Literal["q_learning", "sarsa"]


class SemiGradientTD(nn.Module):
    """``theta <- theta + alpha delta grad_theta Q(s, a)`` per trial (Sutton & Barto 2018, section 10.1).

    ``delta = r + gamma max_a' Q(s', a') - Q(s, a)`` (Q-learning, Watkins 1989) or
    ``r + gamma Q(s', a') - Q(s, a)`` (SARSA), with ``Q(s', .)`` the value before this update and 0
    at a terminal ``s'``. The step is an optimiser's on ``L = 1/2 sum_b active_b delta_b^2`` with the
    target held fixed: with SGD at rate ``alpha`` that is exactly the rule above. Each trial's
    parameters meet only its own term of ``L``, and SGD and Adam act elementwise, so B trials in one
    batch learn as B separate runs. It has :class:`~pts_torchrl.learners.TDLambda`'s ``update``
    signature, so :class:`~pts_torchrl.trainers.OnlineTrainer` drives it beside PTS and PPR.

    Args:
        q: a head with ``value(observation, action) -> [B]`` whose parameters autograd reaches
            (e.g. :class:`~pts_torchrl.modules.BatchedMLPQ`).
        algorithm: ``"q_learning"`` or ``"sarsa"``. gamma: the discount.
        optimizer: ``optimizer(parameters) -> torch.optim.Optimizer``; default Adam, ``lr=1e-3``.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import BatchedMLPQ
        >>> q = BatchedMLPQ(2, n_inputs=1, n_actions=2, hidden=(8,), generator=torch.Generator().manual_seed(0))
        >>> learner = SemiGradientTD(q, "q_learning", gamma=0.9, optimizer=lambda p: torch.optim.SGD(p, lr=0.1))
        >>> s, a, no = torch.zeros(2, 1), torch.tensor([0, 1]), torch.tensor([False, False])
        >>> before = q.value(s, a).detach()
        >>> delta = learner.update(s, a, torch.ones(2), torch.zeros(2, 2), a, no, ~no, ~no)
        >>> bool((q.value(s, a) > before).all())  # r = 1 at a terminal s': Q(s, a) moves up
        True
    """

    def __init__(self, q: nn.Module, algorithm: Algorithm, gamma: float,
                 optimizer: Callable[[Iterable[nn.Parameter]], torch.optim.Optimizer] | None = None) -> None:
        super().__init__()
        if algorithm not in ("q_learning", "sarsa"):
            raise ValueError(f"unknown algorithm {algorithm!r}; use 'q_learning' or 'sarsa'")
        if not 0 < gamma <= 1:
            raise ValueError(f"need 0 < gamma <= 1, got {gamma}")
        parameters = list(q.parameters())
        if not parameters:
            raise ValueError("the Q head has no parameters for autograd; a LinearQ is learned by TDLambda")
        self.q, self.algorithm, self.gamma = q, algorithm, gamma
        self.optimizer = (optimizer or (lambda p: torch.optim.Adam(p, lr=1e-3)))(parameters)

    def update(self, observation: torch.Tensor, action: torch.Tensor, reward: torch.Tensor,
               next_action_value: torch.Tensor, next_action: torch.Tensor, next_greedy: torch.Tensor,
               terminated: torch.Tensor, done: torch.Tensor, active: torch.Tensor | None = None) -> torch.Tensor:
        """One step for every ``active`` trial; returns ``delta`` ``[B]`` (0 where inactive).

        ``next_greedy`` and ``done`` are unused (one-step learning has no traces to cut); they keep the
        signature of :meth:`TDLambda.update`.
        """
        with torch.enable_grad():
            q_sa = self.q.value(observation, action)
            discount = self.gamma * (~terminated).to(q_sa.dtype)
            reward, next_action_value = reward.to(q_sa.dtype), next_action_value.detach().to(q_sa.dtype)
            if self.algorithm == "q_learning":
                delta = q_learning_td_error(q_sa, reward, discount, next_action_value)
            else:
                delta = sarsa_td_error(q_sa, reward, discount, next_action_value, next_action)
            if active is not None:
                delta = torch.where(active, delta, torch.zeros_like(delta))
            self.optimizer.zero_grad(set_to_none=True)
            (-(delta.detach() * q_sa).sum()).backward()  # grad L = -delta grad Q(s, a), the target held fixed
            self.optimizer.step()
        return delta.detach()

    def get_extra_state(self) -> dict:
        return {"optimizer": self.optimizer.state_dict()}

    def set_extra_state(self, state: dict) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
