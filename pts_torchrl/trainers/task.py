"""What the online loop needs of a task: batched pure dynamics, start states and features."""
from __future__ import annotations

from typing import Protocol

import torch

from pts_torchrl.envs import BatchedClassicControlEnv


class Task(Protocol):
    """A batched episodic task for :class:`~pts_torchrl.trainers.OnlineTrainer`.

    ``state`` is whatever the task keeps per copy (a tensor ``[B, d]`` for classic control).
    """

    n_actions: int
    max_episode_steps: int | None

    def initial(self) -> torch.Tensor:
        """Start states of every copy."""

    def reset(self, state: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """``state`` with the copies in ``mask`` ``[B]`` restarted."""

    def step(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(next_state, reward [B], terminated [B])``."""

    def features(self, state: torch.Tensor) -> torch.Tensor:
        """Active features ``[B, n_active]`` of the learner."""

    def observation(self, state: torch.Tensor) -> torch.Tensor:
        """What the transfer modules read (chi_S is applied to it)."""


class ClassicControlTask:
    """A classic-control env's pure dynamics and an encoder, called without TensorDict overhead.

    Without an encoder the features are the observation itself (for a neural Q head).

    Example:
        >>> import torch
        >>> from pts_torchrl.envs import MountainCarEnv
        >>> from pts_torchrl.modules import TileCoder
        >>> task = ClassicControlTask(MountainCarEnv(batch_size=2), TileCoder(14, 10, [(-1.2, 0.6), (-0.07, 0.07)]))
        >>> state = task.initial()
        >>> next_state, reward, terminated = task.step(state, torch.tensor([0, 2]))
        >>> task.features(next_state).shape, reward.tolist()
        (torch.Size([2, 14]), [-1.0, -1.0])
    """

    def __init__(self, env: BatchedClassicControlEnv, encoder=None) -> None:
        if len(env.batch_size) != 1:
            raise ValueError(f"the online loop needs a 1-d batch of copies, got batch_size {tuple(env.batch_size)}")
        self.env, self.encoder = env, encoder
        self.n_actions, self.max_episode_steps = env.n_actions, env.max_episode_steps

    def initial(self) -> torch.Tensor:
        return self.env.start_states()

    def reset(self, state: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return torch.where(mask[:, None], self.env.start_states(mask), state)

    def step(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.env.physics(state, action)

    def features(self, state: torch.Tensor) -> torch.Tensor:
        return state if self.encoder is None else self.encoder.indices(state)

    def observation(self, state: torch.Tensor) -> torch.Tensor:
        return state
