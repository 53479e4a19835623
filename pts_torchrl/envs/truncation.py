"""The episode cap, decided in one place for the torch path: the envs' TorchRL step and the online trainer."""
from __future__ import annotations

import torch


def cap_truncation(step_count: torch.Tensor, cap: int | None,
                   terminated: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(truncated, done)``: ``truncated = step_count >= cap and not terminated`` (an episode that terminates on
    its capped step is terminated, not truncated; ``cap`` ``None``: never), ``done = terminated or truncated``."""
    if cap is None:
        return torch.zeros_like(terminated), terminated
    truncated = (step_count >= cap) & ~terminated
    return truncated, terminated | truncated
