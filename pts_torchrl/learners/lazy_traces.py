"""Lazily applied replacing traces (Singh & Sutton 1996), batched over trials: per-step work O(n_active x actions)."""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from pts_torchrl.learners.traces import powers, trace_length
from pts_torchrl.learners.tiling_sum import tiling_sum


class LazyTraces(nn.Module):
    """Replacing traces of ``K`` linear tables whose updates are applied when a weight is read or visited.

    With replacing traces a feature ``f`` has at most one live visit ``(a_f, t_f)``; it receives at steps
    ``u = t_f .. end`` the update ``c(u) (gamma lambda)^(u - t_f)`` (``c = alpha delta``), ``end`` the first
    of ``t_f + L - 1`` (the threshold's exact cut-off, :func:`trace_length`), the first cut at or after
    ``t_f`` and ``now - 1``. Per trial and table the block prefix sums
    ``P(t) = sum_{u = block start}^{t} c(u) (gamma lambda)^(u - block start)`` (blocks of
    ``ceil(L / 2)`` steps of the trial's clock) give that pending update in O(1) (:meth:`pending`); a
    visit's update is written into the table once, when the feature is visited again or its window has
    closed. Every float64 operation and its order follow the scalar reference both engines translate
    (``tests/lazy_reference.py``), so the torch path and the fused path agree bit for bit.

    State per trial: the packed visit ``t_f A + a_f`` per *feature* (``-1``: none), rings of ``L + 1``
    steps (prefix sums, cuts) and ``L x n_active`` visit slots; the features of one step must be distinct
    (a tile coder's are; :meth:`visit` refuses duplicates). A step is :meth:`begin`, :meth:`visit`, one
    :meth:`append` per table, :meth:`end`; reads (:meth:`values`, :meth:`value`) add the pending updates
    without writing. Trials outside ``active`` do nothing. The buffers are the persisted state (raw
    weights plus this state resume exactly); :meth:`materialize` gives exact weights.
    """

    def __init__(self, batch_size: int, n_actions: int, n_features: int, n_active: int, gamma_lambda: float,
                 threshold: float = 1e-3, n_tables: int = 1, *, device: torch.device | str | None = None) -> None:
        super().__init__()
        self.length = length = trace_length(gamma_lambda, threshold)
        # rings of steps (prefix sums, cuts: >= L + 1 entries) and of visit slots (>= L): powers of two, so an
        # index is a bitwise and (any such length gives the same numbers)
        self.block, self.ring_steps, self.slots = (length + 1) // 2, 1 << length.bit_length(), 1 << (length - 1).bit_length()
        self.n_actions, self.n_features, self.n_active, self.n_tables = n_actions, n_features, n_active, n_tables
        power = powers(gamma_lambda, length).tolist() + [0.0] * (2 * self.block + 1 - length)  # padding: masked lanes
        batch = batch_size
        self.register_buffer("power", torch.tensor(power, dtype=torch.float64, device=device), persistent=False)
        self.register_buffer("now", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("n_cuts", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("prefix", torch.zeros(n_tables, batch, self.ring_steps, dtype=torch.float64, device=device))
        self.register_buffer("cuts_before", torch.zeros(batch, self.ring_steps, dtype=torch.int64, device=device))
        self.register_buffer("cut_time", torch.zeros(batch, self.ring_steps, dtype=torch.int64, device=device))
        self.register_buffer("visit_code", torch.full((batch, n_features), -1, dtype=torch.int64, device=device))
        self.register_buffer("ring", torch.full((batch, self.slots, n_active), -1, dtype=torch.int64, device=device))
        self.register_buffer("trial", torch.arange(batch, device=device), persistent=False)
        self.register_buffer("action_ids", torch.arange(n_actions, device=device), persistent=False)

    def _decode(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Visit time (``-1``: none) and action of packed visits."""
        return torch.where(code >= 0, code.div(self.n_actions, rounding_mode="floor"), -1), code.remainder(self.n_actions)

    def pending(self, k: int, visit_time: torch.Tensor, now: torch.Tensor) -> torch.Tensor:
        """Table ``k``'s not yet applied update ``[B, n]`` of visits made at ``visit_time`` ``[B, n]`` (``-1``: none),
        from the steps before ``now`` ``[B]``.

        With ``s = t_f mod Lb``, ``S = t_f - s``, ``base = P(t_f - 1)`` (``0.0`` when ``s = 0``) and
        ``E = min(end, S + Lb - 1)``: ``acc = (P(E) - base) / gl^s``; ``+ P(S + 2 Lb - 1) gl^(Lb - s)`` if
        ``end >= S + 2 Lb``; ``+ P(end) gl^(B - t_f)`` if ``end >= S + Lb`` (``B = S + 2 Lb`` or ``S + Lb``).
        """
        length, ring, block = self.length, self.ring_steps - 1, self.block
        tf = visit_time.clamp(min=0)
        end = torch.minimum(now[:, None] - 1, tf + (length - 1))
        cuts = self.cuts_before.gather(1, tf & ring)
        end = torch.where(cuts < self.n_cuts[:, None], torch.minimum(end, self.cut_time.gather(1, cuts & ring)), end)
        prefix, power = self.prefix[k], self.power
        s = tf % block
        start = tf - s
        base = torch.where(s > 0, prefix.gather(1, (tf - 1) & ring), 0.0)
        acc = (prefix.gather(1, torch.minimum(end, start + block - 1) & ring) - base) / power[s]
        two = end >= start + 2 * block
        acc = acc + torch.where(two, prefix.gather(1, (start + 2 * block - 1) & ring) * power[block - s], 0.0)
        tail = power[torch.where(two, 2 * block - s, block - s)]
        acc = acc + torch.where(end >= start + block, prefix.gather(1, end & ring) * tail, 0.0)
        return torch.where((visit_time >= 0) & (end >= tf), acc, 0.0)

    def _terms(self, weight: torch.Tensor, k: int, features: torch.Tensor, now: torch.Tensor) -> tuple:
        visit_time, visit_action = self._decode(self.visit_code.gather(1, features))
        return visit_time >= 0, visit_action, self.pending(k, visit_time, now).to(weight.dtype)

    def values(self, weight: torch.Tensor, k: int, features: torch.Tensor, now: torch.Tensor | None = None) -> torch.Tensor:
        """``[B, A]``: ``sum_i term(i, a)`` left to right, ``term = w[a, f_i] + pending`` where ``a`` is ``f_i``'s live
        visit, else ``w[a, f_i]``; nothing is written."""
        live, visit_action, pending = self._terms(weight, k, features, self.now if now is None else now)
        stored = torch.gather(weight, 2, features[:, None, :].expand(-1, self.n_actions, -1))
        mask = live[:, None, :] & (visit_action[:, None, :] == self.action_ids[None, :, None])
        return tiling_sum(torch.where(mask, stored + pending[:, None, :], stored))

    def value(self, weight: torch.Tensor, k: int, features: torch.Tensor, action: torch.Tensor,
              now: torch.Tensor | None = None) -> torch.Tensor:
        """``[B]``: the terms of :meth:`values` for ``action`` ``[B]`` only."""
        live, visit_action, pending = self._terms(weight, k, features, self.now if now is None else now)
        stored = weight[self.trial[:, None], action[:, None], features]
        return tiling_sum(torch.where(live & (visit_action == action[:, None]), stored + pending, stored))

    def _flush(self, weights: Sequence[torch.Tensor], features: torch.Tensor, visit_time: torch.Tensor,
               visit_action: torch.Tensor, live: torch.Tensor, now: torch.Tensor) -> None:
        """``w_k[a_f, f] += pending_k`` of the ``live`` visits (tables in order); the caller retires them."""
        flat = (self.trial[:, None] * self.n_actions + visit_action) * self.n_features + features
        time = torch.where(live, visit_time, -1)
        for k, weight in enumerate(weights):
            weight.view(-1).index_add_(0, flat.view(-1), self.pending(k, time, now).to(weight.dtype).view(-1))

    def begin(self, active: torch.Tensor) -> None:
        """Start step ``now``: ``cuts_before[now] = n_cuts``."""
        slot = (self.now & (self.ring_steps - 1))[:, None]
        self.cuts_before.scatter_(1, slot, torch.where(active, self.n_cuts, self.cuts_before.gather(1, slot)[:, 0])[:, None])

    def visit(self, weights: Sequence[torch.Tensor], features: torch.Tensor, action: torch.Tensor,
              active: torch.Tensor) -> None:
        """Replacing traces at ``(x, a)``: flush the old visits of ``features`` ``[B, n]``, then they are live
        under ``action`` ``[B]`` at ``now``."""
        ordered = features.sort(-1).values
        if bool((ordered[:, 1:] == ordered[:, :-1]).any()):
            raise ValueError("LazyTraces: the active features of a step must be distinct (a tile coder's are); "
                             "this encoder gave one feature twice in a step")
        code = self.visit_code.gather(1, features)
        visit_time, visit_action = self._decode(code)
        self._flush(weights, features, visit_time, visit_action, active[:, None] & (visit_time >= 0), self.now)
        new = torch.where(active[:, None], (self.now * self.n_actions + action)[:, None], code)
        self.visit_code.scatter_(1, features, new)
        ring = self.ring.view(-1, self.n_active)
        slot = self.trial * self.slots + (self.now & (self.slots - 1))
        ring[slot] = torch.where(active[:, None], features, ring[slot])

    def append(self, k: int, step: torch.Tensor, active: torch.Tensor) -> None:
        """Table ``k``'s coefficient ``c`` ``[B]`` of step ``now``: ``P(now) = c`` at a block start, else
        ``P(now - 1) + c gl^(now mod Lb)``."""
        prefix, now = self.prefix[k], self.now
        s = now % self.block
        new = torch.where(s == 0, step, prefix.gather(1, ((now - 1) & (self.ring_steps - 1))[:, None])[:, 0] + step * self.power[s])
        slot = (now & (self.ring_steps - 1))[:, None]
        prefix.scatter_(1, slot, torch.where(active, new, prefix.gather(1, slot)[:, 0])[:, None])

    def end(self, weights: Sequence[torch.Tensor], cut: torch.Tensor, active: torch.Tensor) -> None:
        """End step ``now``: record a cut, write out the visits of step ``now - L + 1`` (their last update was
        this step's), clear their ring slot, ``now += 1``."""
        record = cut & active
        self._record_cut(record, self.now)
        ring = self.ring.view(-1, self.n_active)
        slot = self.trial * self.slots + ((self.now - self.length + 1) & (self.slots - 1))
        features = ring[slot]
        visit_time, visit_action = self._decode(self.visit_code.gather(1, features.clamp(min=0)))
        expiring = active[:, None] & (features >= 0) & (visit_time == (self.now - self.length + 1)[:, None])
        self._flush(weights, features.clamp(min=0), visit_time, visit_action, expiring, self.now + 1)
        code = self.visit_code.gather(1, features.clamp(min=0))
        self.visit_code.scatter_(1, features.clamp(min=0), torch.where(expiring, -1, code))
        ring[slot] = torch.where(active[:, None], -1, features)
        self.now += active

    def _record_cut(self, record: torch.Tensor, time: torch.Tensor) -> None:
        slot = (self.n_cuts & (self.ring_steps - 1))[:, None]
        self.cut_time.scatter_(1, slot, torch.where(record, time, self.cut_time.gather(1, slot)[:, 0])[:, None])
        self.n_cuts += record

    def clear(self, mask: torch.Tensor) -> None:
        """``e <- 0`` between steps for the trials in ``mask`` ``[B]``: a cut at ``now - 1`` unless one is there."""
        last = self.cut_time.gather(1, ((self.n_cuts - 1) & (self.ring_steps - 1))[:, None])[:, 0]
        recorded = (self.n_cuts > 0) & (last == self.now - 1)
        self._record_cut(mask & (self.now > 0) & ~recorded, self.now - 1)

    def materialize(self, weights: Sequence[torch.Tensor], in_place: bool = False) -> list[torch.Tensor]:
        """The exact tables: each live visit's pending update added (copies, the state unchanged), or with
        ``in_place`` written into ``weights`` and retired (at a run's end, after every trial's last cut)."""
        visit_time, visit_action = self._decode(self.visit_code)
        features = torch.arange(self.n_features, device=self.visit_code.device).expand_as(visit_time)
        out = list(weights) if in_place else [weight.clone() for weight in weights]
        self._flush(out, features, visit_time, visit_action, visit_time >= 0, self.now)
        if in_place:
            self.visit_code.fill_(-1)
        return out
