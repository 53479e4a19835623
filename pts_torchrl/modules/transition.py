"""A batched transition as the shaping modules read it."""
from __future__ import annotations

from typing import NamedTuple

import torch


class Transition(NamedTuple):
    """One batched transition ``(s, a, s', a')`` as the shaping modules read it."""

    features: torch.Tensor
    action: torch.Tensor
    observation: torch.Tensor
    next_features: torch.Tensor
    next_action: torch.Tensor
    next_observation: torch.Tensor
    terminated: torch.Tensor
    done: torch.Tensor
    active: torch.Tensor
