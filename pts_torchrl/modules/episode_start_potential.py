"""The shaping term of the authors' episode end: back to the episode's first potential (Brys's RL framework)."""
from __future__ import annotations

from typing import Literal

import torch
from torch import nn


class EpisodeStartPotential(nn.Module):
    """Per trial, the potential of an episode's first step and the end-of-episode shaping ``F_end``.

    The authors' ``PotentialBasedShaping`` (docs/authors_code.md) memoises the potential of an
    episode's first step, ``P_0 = P(s_0, a_0)``, and ends the episode in a dummy state of that
    potential: ``F_end = gamma P_0 - P(s_T, a_T)`` (``dummyShape``; ``framework``). The Mario code ends
    in a state of potential 0: ``F_end = -P(s_T, a_T)`` (``mario_code``).

    Example:
        >>> import torch
        >>> start = EpisodeStartPotential(2, gamma=1.0, episode_end="framework")
        >>> start.record(torch.tensor([3.0, 5.0]), torch.tensor([True, True]))
        >>> start.record(torch.tensor([7.0, 7.0]), torch.tensor([True, True]))  # not a first step: ignored
        >>> start.end_shaping(torch.tensor([1.0, 2.0]), torch.tensor([True, False]))
        tensor([2., 0.], dtype=torch.float64)
        >>> start.unset.tolist()
        [True, False]
    """

    def __init__(self, batch_size: int, gamma: float, episode_end: Literal["framework", "mario_code"], *,
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        if episode_end not in ("framework", "mario_code"):
            raise ValueError(f"episode_end must be 'framework' or 'mario_code', got {episode_end!r}")
        self.gamma, self.episode_end = gamma, episode_end
        self.register_buffer("value", torch.zeros(batch_size, dtype=torch.float64, device=device))
        self.register_buffer("unset", torch.ones(batch_size, dtype=torch.bool, device=device))

    def record(self, potential: torch.Tensor, active: torch.Tensor) -> None:
        """Keep ``potential`` ``[B]`` as ``P_0`` of the ``active`` trials on their episode's first step."""
        first = self.unset & active
        self.value = torch.where(first, potential.to(torch.float64), self.value)
        self.unset = self.unset & ~active

    def end_shaping(self, potential: torch.Tensor, ended: torch.Tensor) -> torch.Tensor:
        """``F_end`` ``[B]`` (0 where not ``ended``) from ``P(s_T, a_T)`` ``[B]``; the ended trials start afresh."""
        potential = potential.to(torch.float64)
        f_end = self.gamma * self.value - potential if self.episode_end == "framework" else -potential
        self.unset = self.unset | ended
        return torch.where(ended, f_end, torch.zeros_like(f_end))
