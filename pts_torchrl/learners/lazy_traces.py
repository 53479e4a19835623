"""Lazily applied replacing traces (Singh & Sutton 1996), batched over trials: per-step work O(n_active x actions)."""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from pts_torchrl.kernels import Backend, check_backend, runs_compiled
from pts_torchrl.facts.traces import powers, trace_length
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

    The state is the fused engine's layout (``kernels/buffers.py``), one tensor per field of
    :class:`pts_torchrl.kernels.traces.LazyTraces`: ``clock`` ``[B, 2]`` (now, cuts), ``sums`` ``[B, K, R]``,
    ``cuts_before`` and ``cut_time`` ``[B, R]``, the live visit per *feature* ``vis_t`` (int32, ``-1``: none) and
    ``vis_a`` (int8), the visit ring ``[B, R, n_active]``; ``R`` the power of two ``>= L + 1``. The features of
    one step must be distinct (a tile coder's are; a visit refuses duplicates). A step is :meth:`start`
    (begin, visit, read ``Q(x, a)``) and :meth:`finish` (the coefficients, the cut); the single operations
    (:meth:`begin`, :meth:`visit`, :meth:`append`, :meth:`end`) and the reads (:meth:`values`, :meth:`value`)
    are public too. Trials outside ``active`` do nothing. The buffers are the persisted state (raw weights plus
    this state resume exactly); :meth:`materialize` gives exact weights.

    ``backend``: ``"kernels"`` runs :meth:`start`, :meth:`finish`, the reads and :meth:`materialize` as the
    fused engine's compiled trace functions on the tensors' memory (``kernels/trace_steps.py``: a few calls per
    step instead of hundreds of torch operations), for float64 tables on the CPU; ``"torch"`` runs torch
    operations (any device); ``"auto"`` picks ``"kernels"`` where it applies. Both give the same bits.
    """

    def __init__(self, batch_size: int, n_actions: int, n_features: int, n_active: int, gamma_lambda: float,
                 threshold: float = 1e-3, n_tables: int = 1, *, device: torch.device | str | None = None,
                 backend: Backend = "auto") -> None:
        super().__init__()
        check_backend("LazyTraces", backend)
        if n_actions > 127:
            raise ValueError(f"LazyTraces: at most 127 actions (vis_a is int8, as in the fused engine), got {n_actions}")
        self.length = length = trace_length(gamma_lambda, threshold)
        self.block = (length + 1) // 2
        self.ring_steps = 1 << length.bit_length()  # R >= L + 1, a power of two: an index is a bitwise and
        self.n_actions, self.n_features, self.n_active, self.n_tables = n_actions, n_features, n_active, n_tables
        self.backend = backend
        exact = powers(gamma_lambda, length).tolist()
        padded = exact + [0.0] * (2 * self.block + 1 - length)  # the torch reads' masked lanes index the padding
        batch, ring = batch_size, self.ring_steps
        self.register_buffer("powers", torch.tensor(exact, dtype=torch.float64, device=device), persistent=False)
        self.register_buffer("power", torch.tensor(padded, dtype=torch.float64, device=device), persistent=False)
        self.register_buffer("clock", torch.zeros(batch, 2, dtype=torch.int64, device=device))
        self.register_buffer("sums", torch.zeros(batch, n_tables, ring, dtype=torch.float64, device=device))
        self.register_buffer("cuts_before", torch.zeros(batch, ring, dtype=torch.int64, device=device))
        self.register_buffer("cut_time", torch.zeros(batch, ring, dtype=torch.int64, device=device))
        self.register_buffer("vis_t", torch.full((batch, n_features), -1, dtype=torch.int32, device=device))
        self.register_buffer("vis_a", torch.zeros(batch, n_features, dtype=torch.int8, device=device))
        self.register_buffer("ring", torch.full((batch, ring, n_active), -1, dtype=torch.int32, device=device))
        self.register_buffer("trial", torch.arange(batch, device=device), persistent=False)
        self.register_buffer("action_ids", torch.arange(n_actions, device=device), persistent=False)
        self._views = None  # (buffers, their numpy views) for the compiled functions

    @property
    def now(self) -> torch.Tensor:
        """``[B]``: each trial's clock, the step being taken (a view of ``clock``)."""
        return self.clock[:, 0]

    @property
    def n_cuts(self) -> torch.Tensor:
        """``[B]``: the cuts recorded so far (a view of ``clock``)."""
        return self.clock[:, 1]

    def uses_kernels(self, weights: Sequence[torch.Tensor]) -> bool:
        """Whether ``backend`` runs the compiled trace functions for these tables (float64 ``[B, A, F]``, CPU,
        contiguous)."""
        if self.backend == "torch":
            return False
        shape = (self.clock.shape[0], self.n_actions, self.n_features)
        fits = self.clock.device.type == "cpu" and all(
            w.dtype == torch.float64 and w.device.type == "cpu" and w.is_contiguous() and w.shape == shape
            for w in weights)
        return runs_compiled("LazyTraces", self.backend, fits, f"contiguous float64 tables {list(shape)} on the CPU")

    def _check_tables(self, weights: Sequence[torch.Tensor]) -> None:
        if len(weights) != self.n_tables:
            raise ValueError(f"LazyTraces: a step updates all {self.n_tables} tables, got {len(weights)}")

    def _arrays(self):
        """The buffers as the compiled functions' :class:`pts_torchrl.kernels.traces.LazyTraces` of numpy views
        (made again when a buffer is replaced: ``.to``, ``load_state_dict(assign=True)``)."""
        from pts_torchrl.kernels import TraceArrays as Arrays

        tensors = tuple(self._buffers[name] for name in Arrays._fields)
        if self._views is None or any(a is not b for a, b in zip(self._views[0], tensors)):
            self._views = tensors, Arrays(*(tensor.numpy() for tensor in tensors))
        return self._views[1]

    def _features_array(self, features: torch.Tensor):
        """``features`` for a compiled call, after the shape check the compiled code does not make."""
        batch = self.clock.shape[0]
        if features.shape != (batch, self.n_active) or features.dtype != torch.int64:
            raise ValueError(f"LazyTraces: features must be int64 [B={batch}, n_active={self.n_active}], got "
                             f"{features.dtype} {list(features.shape)}")
        return features.contiguous().numpy()

    def _trial_arrays(self, *per_trial: tuple[torch.Tensor, torch.dtype]) -> list:
        """Per-trial inputs ``(tensor, dtype)``, each ``[B]`` of its dtype (actions int64, masks bool), for a
        compiled call: the checks the torch operations make by failing."""
        batch = self.clock.shape[0]
        for tensor, dtype in per_trial:
            if tensor.shape != (batch,) or tensor.dtype != dtype:
                raise ValueError(f"LazyTraces: per-trial inputs must be {dtype} [B={batch}], got {tensor.dtype} "
                                 f"{list(tensor.shape)}")
        return [tensor.contiguous().numpy() for tensor, _ in per_trial]

    def _visits(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Visit time (``-1``: none) and action of the live visits of ``features``, int64."""
        return self.vis_t.gather(1, features).long(), self.vis_a.gather(1, features).long()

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
        prefix, power = self.sums[:, k], self.power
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
        visit_time, visit_action = self._visits(features)
        return visit_time >= 0, visit_action, self.pending(k, visit_time, now).to(weight.dtype)

    def values(self, weight: torch.Tensor, k: int, features: torch.Tensor, now: torch.Tensor | None = None) -> torch.Tensor:
        """``[B, A]``: ``sum_i term(i, a)`` left to right, ``term = w[a, f_i] + pending`` where ``a`` is ``f_i``'s live
        visit, else ``w[a, f_i]``; nothing is written."""
        if now is None and self.uses_kernels([weight]):
            from pts_torchrl.kernels import read_values

            out = torch.empty(weight.shape[0], self.n_actions, dtype=torch.float64, device=weight.device)
            _refused(read_values(self._arrays(), weight.numpy(), k, self._features_array(features), out.numpy()))
            return out
        live, visit_action, pending = self._terms(weight, k, features, self.now if now is None else now)
        stored = torch.gather(weight, 2, features[:, None, :].expand(-1, self.n_actions, -1))
        mask = live[:, None, :] & (visit_action[:, None, :] == self.action_ids[None, :, None])
        return tiling_sum(torch.where(mask, stored + pending[:, None, :], stored))

    def value(self, weight: torch.Tensor, k: int, features: torch.Tensor, action: torch.Tensor,
              now: torch.Tensor | None = None) -> torch.Tensor:
        """``[B]``: the terms of :meth:`values` for ``action`` ``[B]`` only."""
        if now is None and self.uses_kernels([weight]):
            from pts_torchrl.kernels import read_value

            out = torch.empty(weight.shape[0], dtype=torch.float64, device=weight.device)
            (a,) = self._trial_arrays((action, torch.int64))
            _refused(read_value(self._arrays(), weight.numpy(), k, self._features_array(features), a, out.numpy()))
            return out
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
        repeated = (ordered[:, 1:] == ordered[:, :-1]).any()
        if features.device.type != "cpu":  # no host sync: a device-side assert
            torch._assert_async(~repeated, "LazyTraces: the active features of a step must be distinct")
        elif bool(repeated):
            _duplicate_error()
        visit_time, visit_action = self._visits(features)
        self._flush(weights, features, visit_time, visit_action, active[:, None] & (visit_time >= 0), self.now)
        on = active[:, None]
        self.vis_t.scatter_(1, features, torch.where(on, self.now[:, None], visit_time).to(torch.int32))
        self.vis_a.scatter_(1, features, torch.where(on, action[:, None], visit_action).to(torch.int8))
        ring = self.ring.view(-1, self.n_active)
        slot = self.trial * self.ring_steps + (self.now & (self.ring_steps - 1))
        ring[slot] = torch.where(on, features, ring[slot].long()).to(torch.int32)

    def append(self, k: int, step: torch.Tensor, active: torch.Tensor) -> None:
        """Table ``k``'s coefficient ``c`` ``[B]`` of step ``now``: ``P(now) = c`` at a block start, else
        ``P(now - 1) + c gl^(now mod Lb)``."""
        prefix, now = self.sums[:, k], self.now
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
        slot = self.trial * self.ring_steps + ((self.now - self.length + 1) & (self.ring_steps - 1))
        features = ring[slot].long()
        safe = features.clamp(min=0)
        visit_time, visit_action = self._visits(safe)
        expiring = active[:, None] & (features >= 0) & (visit_time == (self.now - self.length + 1)[:, None])
        self._flush(weights, safe, visit_time, visit_action, expiring, self.now + 1)
        self.vis_t.scatter_(1, safe, torch.where(expiring, -1, visit_time).to(torch.int32))
        ring[slot] = torch.where(active[:, None], -1, features).to(torch.int32)
        self.clock[:, 0] += active

    def start(self, weights: Sequence[torch.Tensor], features: torch.Tensor, action: torch.Tensor,
              active: torch.Tensor, visit: bool = True) -> torch.Tensor:
        """A step's first half for the ``active`` trials: :meth:`begin`, with ``visit`` :meth:`visit` ``(x, a)``;
        returns table 0's ``Q(x, a)`` ``[B]`` after it (every trial reads)."""
        self._check_tables(weights)
        if self.uses_kernels(weights):
            from pts_torchrl.kernels import start_step

            out = torch.empty(features.shape[0], dtype=torch.float64, device=weights[0].device)
            w = [weight.numpy() for weight in weights]
            a, on = self._trial_arrays((action, torch.int64), (active, torch.bool))
            _refused(start_step(self._arrays(), w[0], w[-1], self._features_array(features), a, on, visit, out.numpy()))
            return out
        self.begin(active)
        if visit:
            self.visit(weights, features, action, active)
        return self.value(weights[0], 0, features, action)

    def finish(self, weights: Sequence[torch.Tensor], coefficients: torch.Tensor, cut: torch.Tensor,
               active: torch.Tensor) -> None:
        """A step's second half: :meth:`append` table ``k``'s ``coefficients[k]`` ``[K, B]``, then :meth:`end`."""
        self._check_tables(weights)
        if self.uses_kernels(weights):
            from pts_torchrl.kernels import finish_step

            w = [weight.numpy() for weight in weights]
            if coefficients.shape != (self.n_tables, self.clock.shape[0]) or coefficients.dtype != torch.float64:
                raise ValueError(f"LazyTraces: coefficients must be float64 [K={self.n_tables}, B], got "
                                 f"{coefficients.dtype} {list(coefficients.shape)}")
            flags = self._trial_arrays((cut, torch.bool), (active, torch.bool))
            finish_step(self._arrays(), w[0], w[-1], coefficients.contiguous().numpy(), *flags)
            return
        for k in range(self.n_tables):
            self.append(k, coefficients[k], active)
        self.end(weights, cut, active)

    def _record_cut(self, record: torch.Tensor, time: torch.Tensor) -> None:
        slot = (self.n_cuts & (self.ring_steps - 1))[:, None]
        self.cut_time.scatter_(1, slot, torch.where(record, time, self.cut_time.gather(1, slot)[:, 0])[:, None])
        self.clock[:, 1] += record

    def clear(self, mask: torch.Tensor) -> None:
        """``e <- 0`` between steps for the trials in ``mask`` ``[B]``: a cut at ``now - 1`` unless one is there."""
        last = self.cut_time.gather(1, ((self.n_cuts - 1) & (self.ring_steps - 1))[:, None])[:, 0]
        recorded = (self.n_cuts > 0) & (last == self.now - 1)
        self._record_cut(mask & (self.now > 0) & ~recorded, self.now - 1)

    def materialize(self, weights: Sequence[torch.Tensor], in_place: bool = False) -> list[torch.Tensor]:
        """The exact tables: each live visit's pending update added (copies, the state unchanged), or with
        ``in_place`` written into ``weights`` and retired (at a run's end, after every trial's last cut)."""
        out = list(weights) if in_place else [weight.clone() for weight in weights]
        if len(out) == self.n_tables and self.uses_kernels(out):  # fewer tables: the first ones, torch operations
            from pts_torchrl.kernels import materialize_kernel

            arrays = [weight.numpy() for weight in out]
            materialize_kernel(self._arrays(), arrays[0], arrays[-1])
        else:
            visit_time, visit_action = self.vis_t.long(), self.vis_a.long()
            features = torch.arange(self.n_features, device=self.vis_t.device).expand_as(visit_time)
            self._flush(out, features, visit_time, visit_action, visit_time >= 0, self.now)
        if in_place:
            self.vis_t.fill_(-1)
        return out


def _refused(answer: int) -> None:
    from pts_torchrl.kernels import TRACE_DUPLICATE, TRACE_OUT_OF_RANGE

    if answer == TRACE_OUT_OF_RANGE:  # LinearQ turns this into a message naming the range
        raise RuntimeError("LazyTraces: a feature or an action is out of range (nothing was changed)")
    if answer == TRACE_DUPLICATE:
        _duplicate_error()


def _duplicate_error() -> None:
    raise ValueError("LazyTraces: the active features of a step must be distinct (a tile coder's are); "
                     "this encoder gave one feature twice in a step")
