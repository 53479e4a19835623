"""Accumulating eligibility traces, applied eagerly, batched over trials: per-step work O(live traces)."""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from pts_torchrl.facts.traces import accumulating_length
from pts_torchrl.learners.tiling_sum import tiling_sum


class AccumulatingTraces(nn.Module):
    """Accumulating traces of ``K`` linear tables, with :class:`~pts_torchrl.learners.lazy_traces.LazyTraces`' step
    interface (:meth:`start`, :meth:`finish`, :meth:`materialize`, :meth:`uses_kernels`) for ``TDLambda``.

    A visit of ``(x, a)`` adds 1 to the trace of each active feature under ``a`` (``e(f, a) <- e(f, a) + 1``; the
    other actions' traces at ``f`` are untouched: Sutton & Barto 2018 eq. 12.5 for binary features, MushroomRL's
    default); the step's update is ``w_k += c_k e`` (``c = alpha delta``), then ``e <- 0`` at a cut (Watkins 1989,
    an episode end), else ``e <- gamma lambda e`` with each (feature, action) trace under ``threshold`` dropped (the
    dense rule ``e[e < threshold] = 0``). A trace visited often outlives a replacing one, so nothing is deferred:
    per trial the live entries ``(feature, action, e)`` (``feature = -1``: free), at most ``n_active L_max``
    (:func:`~pts_torchrl.facts.traces.accumulating_length`); :meth:`finish` writes the step's update and decays
    them. Per step O(n_active x capacity) elementwise work (finding ``(f, a)`` among all ``n_active L_max`` slots),
    independent of the table size but not cheap: MC2D at B = 100 (L_max 194) runs about 20x slower than the compiled
    replacing traces (docs/architecture.md, "Sparse traces"); the weights are always exact, so ``LinearQ`` reads its tables as they are (it is not
    attached) and :meth:`materialize` has nothing to add. Torch operations on any device (no compiled backend);
    the float64 operations are those of the fused engine's :mod:`pts_torchrl.kernels.accumulating_traces`.
    """

    def __init__(self, batch_size: int, n_actions: int, n_features: int, n_active: int, gamma_lambda: float,
                 threshold: float = 1e-3, n_tables: int = 1, *, device: torch.device | str | None = None) -> None:
        super().__init__()
        self.capacity = n_active * accumulating_length(gamma_lambda, threshold)
        self.n_actions, self.n_features, self.n_active, self.n_tables = n_actions, n_features, n_active, n_tables
        self.gamma_lambda, self.threshold = gamma_lambda, threshold
        shape = (batch_size, self.capacity)
        self.register_buffer("feature", torch.full(shape, -1, dtype=torch.int64, device=device))
        self.register_buffer("action", torch.zeros(shape, dtype=torch.int64, device=device))
        self.register_buffer("trace", torch.zeros(shape, dtype=torch.float64, device=device))
        self.register_buffer("trial", torch.arange(batch_size, device=device), persistent=False)

    def uses_kernels(self, weights: Sequence[torch.Tensor]) -> bool:
        """Never: torch operations only (``TDLambda`` then checks the features' and actions' range itself)."""
        return False

    def visit(self, features: torch.Tensor, action: torch.Tensor, active: torch.Tensor) -> None:
        """``e(f, a) += 1`` for the active features ``[B, n]`` (distinct) under ``action`` ``[B]``: an existing entry
        grows, a new one takes a free slot (the first free ones, in order)."""
        ordered = features.sort(-1).values
        repeated = (ordered[:, 1:] == ordered[:, :-1]).any()
        if features.device.type != "cpu":  # no host sync: a device-side assert
            torch._assert_async(~repeated, "AccumulatingTraces: the active features of a step must be distinct")
        elif bool(repeated):
            raise ValueError("AccumulatingTraces: the active features of a step must be distinct (a tile coder's are)")
        match = (self.feature[:, None, :] == features[:, :, None]) & (self.action[:, None, :] == action[:, None, None])
        hit = match.any(-1)
        free = torch.argsort((self.feature >= 0).to(torch.int8), dim=1, stable=True)[:, :features.shape[1]]
        new = ~hit & active[:, None]
        slot = torch.where(hit, match.to(torch.int8).argmax(-1), free.gather(1, (new.cumsum(1) - 1).clamp(min=0)))
        on = active[:, None]
        grown = torch.where(hit, self.trace.gather(1, slot) + 1.0, 1.0)
        self.trace.scatter_(1, slot, torch.where(on, grown, self.trace.gather(1, slot)))
        self.feature.scatter_(1, slot, torch.where(on, features, self.feature.gather(1, slot)))
        self.action.scatter_(1, slot, torch.where(on, action[:, None].expand_as(slot), self.action.gather(1, slot)))

    def start(self, weights: Sequence[torch.Tensor], features: torch.Tensor, action: torch.Tensor,
              active: torch.Tensor, visit: bool = True) -> torch.Tensor:
        """A step's first half for the ``active`` trials: with ``visit`` :meth:`visit` ``(x, a)``; returns table 0's
        ``Q(x, a)`` ``[B]`` (every trial reads)."""
        if visit:
            self.visit(features, action, active)
        return tiling_sum(weights[0][self.trial[:, None], action[:, None], features])

    def finish(self, weights: Sequence[torch.Tensor], coefficients: torch.Tensor, cut: torch.Tensor,
               active: torch.Tensor) -> None:
        """A step's second half: ``w_k += coefficients[k] e`` (``[K, B]``), then the cut or the decay and drop."""
        if len(weights) != self.n_tables:
            raise ValueError(f"AccumulatingTraces: a step updates all {self.n_tables} tables, got {len(weights)}")
        live = self.feature >= 0
        on = live & active[:, None]
        flat = ((self.trial[:, None] * self.n_actions + self.action) * self.n_features + self.feature.clamp(min=0))
        for k, weight in enumerate(weights):  # adding -0.0 leaves every weight as it is
            step = torch.where(on, coefficients[k][:, None] * self.trace, -0.0).to(weight.dtype)
            weight.view(-1).index_add_(0, flat.view(-1), step.view(-1))
        decayed = self.trace * self.gamma_lambda
        keep = torch.where(active[:, None], live & ~cut[:, None] & ~(decayed < self.threshold), live)
        self.trace.copy_(torch.where(keep, torch.where(active[:, None], decayed, self.trace), 0.0))
        self.feature.masked_fill_(~keep, -1)

    def materialize(self, weights: Sequence[torch.Tensor], in_place: bool = False) -> list[torch.Tensor]:
        """The exact tables: ``weights`` themselves (``in_place``) or copies; nothing is pending between steps."""
        return list(weights) if in_place else [weight.clone() for weight in weights]
