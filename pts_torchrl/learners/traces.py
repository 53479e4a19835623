"""Sparse replacing eligibility traces (Singh & Sutton 1996) whose per-step cost ignores the table size."""
from __future__ import annotations

import math

import torch
from torch import nn


def trace_length(gamma_lambda: float, threshold: float, max_length: int = 10_000) -> int:
    """Steps a trace lives: ``1 + max{k : (gamma lambda)^k >= threshold}``, the decays it survives."""
    if not 0.0 <= gamma_lambda <= 1.0 or not 0.0 < threshold <= 1.0:
        raise ValueError(f"need 0 <= gamma*lambda <= 1 and 0 < threshold <= 1, got {gamma_lambda}, {threshold}")
    length, value = 1, gamma_lambda
    while value >= threshold and length < max_length:
        length, value = length + 1, value * gamma_lambda
    if value >= threshold:
        raise ValueError(
            f"traces with gamma*lambda={gamma_lambda} stay above threshold={threshold} for more than {max_length} "
            "steps; raise trace_threshold or lower lambda"
        )
    return length


class ReplacingTraces(nn.Module):
    """Replacing traces of a batched linear Q as a ring buffer of the last ``L`` steps.

    Entry ``i`` holds the active features of one visited ``(s, a)`` and its weight positions; its trace
    is ``(gamma lambda)^age`` (replacing: a visit sets the trace to 1, Singh & Sutton 1996). A visit
    invalidates older entries of the same features under any action (the trace of the other actions of
    the active features becomes 0), a cut invalidates everything, and an entry older than ``L - 1``
    steps has decayed under ``threshold`` and is overwritten. Per step the work is ``O(B L n_active)``,
    independent of the number of features; the result equals dense traces ``e <- gamma lambda e`` with
    entries under ``threshold`` dropped.

    Example:
        >>> import torch
        >>> traces = ReplacingTraces(1, n_active=2, gamma_lambda=0.5, threshold=0.1)
        >>> traces.length
        4
        >>> weight = torch.zeros(1, 2, 4)
        >>> flat = torch.tensor([[0, 1]])
        >>> traces.visit(torch.tensor([[0, 1]]), flat, torch.tensor([True]))
        >>> traces.visit(torch.tensor([[0, 3]]), torch.tensor([[4, 7]]), torch.tensor([True]))
        >>> traces.add_to(weight, torch.tensor([1.0]))
        >>> weight
        tensor([[[0.0000, 0.5000, 0.0000, 0.0000],
                 [1.0000, 0.0000, 0.0000, 1.0000]]])
    """

    def __init__(self, batch_size: int, n_active: int, gamma_lambda: float, threshold: float = 1e-3,
                 *, device: torch.device | str | None = None) -> None:
        super().__init__()
        self.length = trace_length(gamma_lambda, threshold)
        shape = (batch_size, self.length, n_active)
        coefficient = [1.0]
        for _ in range(1, self.length):
            coefficient.append(coefficient[-1] * gamma_lambda)
        self.register_buffer("coefficient", torch.tensor(coefficient, dtype=torch.float64, device=device))
        self.register_buffer("features", torch.full(shape, -1, dtype=torch.int64, device=device))
        self.register_buffer("flat", torch.zeros(shape, dtype=torch.int64, device=device))
        self.register_buffer("valid", torch.zeros(shape, dtype=torch.bool, device=device))
        self.head = 0  # the ring buffer's newest slot; a Python int, so a step never waits on the device
        self.register_buffer("age_of_slot", torch.arange(self.length, device=device), persistent=False)

    def visit(self, features: torch.Tensor, flat: torch.Tensor, active: torch.Tensor) -> None:
        """Start a step: every trace decays by ``gamma lambda``, then the traces of ``(s, a)`` become 1.

        For ``active`` trials the traces of the visited features under other actions become 0.
        ``features`` ``[B, n_active]`` are the active features, ``flat`` their weight positions under
        the taken action in ``weight.view(-1)`` (see :meth:`LinearQ.flat_index`).
        """
        head = self.head = (self.head + 1) % self.length
        self.valid &= ~((self.features == features[:, None, :]) & active[:, None, None])
        self.features[:, head] = features
        self.flat[:, head] = flat
        self.valid[:, head] = active[:, None]

    def add_to(self, weight: torch.Tensor, step: torch.Tensor) -> None:
        """``weight += step_b * e_b`` for every trial ``b``; ``step`` is ``[B]`` (e.g. ``alpha delta``)."""
        ages = (self.head - self.age_of_slot) % self.length
        scaled = step.to(torch.float64)[:, None, None] * self.coefficient[ages][None, :, None] * self.valid
        weight.view(-1).index_add_(0, self.flat.view(-1), scaled.view(-1).to(weight.dtype))

    def get_extra_state(self) -> dict:
        return {"head": self.head}

    def set_extra_state(self, state: dict) -> None:
        self.head = state["head"]

    def clear(self, mask: torch.Tensor) -> None:
        """Set every trace of the trials in ``mask`` ``[B]`` to zero (Watkins cut, episode start)."""
        self.valid &= ~mask[:, None, None]
