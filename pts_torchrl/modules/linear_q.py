"""Linear action-value heads over sparse binary features, one weight table per trial."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from pts_torchrl.learners.tiling_sum import tiling_sum


class LinearQ(TensorDictModuleBase):
    """``Q(s, a) = theta_a^T phi(s) = sum_k theta[a, feature_k(s)]``, batched over trials.

    The weights ``weight`` ``[B, n_actions, n_features]`` (trial ``b`` owns ``weight[b]``) are changed by the
    learners' update rules, not by autograd. A learner with lazily applied traces (:class:`~pts_torchrl.learners.
    TDLambda`) writes into the buffer ``applied_weight`` and keeps the rest pending; ``weight`` and
    ``state_dict()["weight"]`` are exact at any time all the same (the pending updates added), so a saved head
    loads into a fresh ``LinearQ`` with the learner's values. The state dict also holds ``applied_weight``,
    with which a head whose learner is attached resumes exactly (with the learner's own state). The same
    class holds the secondary potential Phi of :class:`~pts_torchrl.modules.PolicyTransferShaping`.

    Args:
        batch_size: number of trials B.
        n_actions: number of actions.
        n_features: size of the feature space (``TileCoder.n_features``).
        n_active: active features per state (``n_tilings``); ``initial_value`` is spread over them.
        initial_value: initial Q of every state-action pair: each weight starts at
            ``initial_value / n_active`` (the paper's -250 is a weight of -250/14).

    Keyword Args:
        in_key: features key. out_key: ``"action_value"``, TorchRL's QValueModule name.
        dtype, device: of the weights.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> q = LinearQ(2, n_actions=3, n_features=1694, n_active=14, initial_value=-250.0)
        >>> td = q(TensorDict({"features": torch.zeros(2, 14, dtype=torch.int64)}, batch_size=[2]))
        >>> td["action_value"].shape, bool(torch.allclose(td["action_value"], torch.tensor(-250.0)))
        (torch.Size([2, 3]), True)
    """

    def __init__(
        self,
        batch_size: int,
        n_actions: int,
        n_features: int,
        n_active: int,
        initial_value: float = 0.0,
        *,
        in_key: NestedKey = "features",
        out_key: NestedKey = "action_value",
        dtype: torch.dtype = torch.float32,
        device: torch.device | str | None = None,
    ) -> None:
        super().__init__()
        sizes = {"batch_size": batch_size, "n_actions": n_actions, "n_features": n_features, "n_active": n_active}
        for name, size in sizes.items():
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise ValueError(f"LinearQ: {name} must be an int >= 1, got {size!r}")
        if not math.isfinite(initial_value):
            raise ValueError(f"LinearQ: initial_value must be finite, got {initial_value!r}")
        self.in_keys = [in_key]
        self.out_keys = [out_key]
        self.n_actions, self.n_features, self.n_active = n_actions, n_features, n_active
        weight = torch.full((batch_size, n_actions, n_features), initial_value / n_active, dtype=dtype, device=device)
        self.register_buffer("applied_weight", weight)
        self._reads = None  # (traces, table) once a learner with lazily applied traces attaches

    @property
    def weight(self) -> torch.Tensor:
        """The exact weights ``[B, n_actions, n_features]``: ``applied_weight`` itself while nothing is pending
        (no learner, before its first step, after its flush: writable), else a copy with the pending updates
        added (:meth:`exact_weight`; write through ``applied_weight`` then)."""
        if self._reads is None or not bool((self._reads[0].vis_t >= 0).any()):
            return self.applied_weight
        return self.exact_weight()

    @weight.setter
    def weight(self, value: torch.Tensor) -> None:
        self.applied_weight = value

    def attach(self, traces, table: int = 0) -> None:
        """Reads see table ``table`` of ``traces``' pending updates (a learner with lazily applied traces,
        :class:`~pts_torchrl.learners.lazy_traces.LazyTraces`, owns them; ``applied_weight`` holds the applied part)."""
        self._reads = (traces, table)

    def exact_weight(self) -> torch.Tensor:
        """The weights with every pending update applied (a copy when traces are attached; ``applied_weight``
        itself otherwise)."""
        if self._reads is None:
            return self.applied_weight
        traces, table = self._reads
        return traces.materialize([self.applied_weight] * (table + 1))[table]

    def _save_to_state_dict(self, destination, prefix: str, keep_vars: bool) -> None:
        """``applied_weight`` and the exact ``weight`` (one copy for a head held by two parents, e.g. a trainer's q
        that is also its learner's)."""
        super()._save_to_state_dict(destination, prefix, keep_vars)
        applied = self.applied_weight
        twin = next((key[:-len("applied_weight")] for key, value in destination.items()
                     if key.endswith("applied_weight") and key != prefix + "applied_weight" and applied.device.type != "meta"
                     and value.shape == applied.shape and value.data_ptr() == applied.data_ptr()), None)
        if twin is not None:
            destination[prefix + "weight"] = destination[twin + "weight"]
            return
        exact = self.weight
        destination[prefix + "weight"] = exact if keep_vars else exact.detach()

    def _load_from_state_dict(self, state_dict, prefix: str, *args) -> None:
        """The exact ``weight`` into a head without a learner; a head whose learner is attached takes
        ``applied_weight`` (its learner's state holds the rest), or ``weight`` where that is all there is."""
        exact = state_dict.pop(prefix + "weight", None)
        if exact is not None and (self._reads is None or prefix + "applied_weight" not in state_dict):
            state_dict[prefix + "applied_weight"] = exact
        super()._load_from_state_dict(state_dict, prefix, *args)

    @classmethod
    def from_weight(cls, weight: torch.Tensor, n_active: int, **keys: NestedKey) -> "LinearQ":
        """A head that adopts ``weight`` ``[B, n_actions, n_features]`` (no copy, no second table)."""
        if weight.ndim != 3:
            raise ValueError(f"weight must be [B, n_actions, n_features], got {list(weight.shape)}")
        q = cls(weight.shape[0], weight.shape[1], 1, n_active, dtype=weight.dtype, device=weight.device, **keys)
        q.n_features = weight.shape[2]
        q.applied_weight = weight
        return q

    def _check(self, features: torch.Tensor, action: torch.Tensor | None = None) -> None:
        """Shapes always; with ``action``, the ranges of both, so no index reaches another trial: on the CPU two
        reductions and a ``ValueError`` naming the problem, elsewhere a device-side assert (no host sync)."""
        batch = self.applied_weight.shape[0]
        if features.device != self.applied_weight.device:
            raise ValueError(f"LinearQ: features are on {features.device}, the weights on "
                             f"{self.applied_weight.device}; move them to the weights' device")
        if features.shape != (batch, self.n_active) or features.dtype != torch.int64:
            raise ValueError(f"LinearQ: features must be int64 [B={batch}, n_active={self.n_active}], got "
                             f"{features.dtype} {list(features.shape)}")
        if action is None:
            return
        if action.shape != (batch,) or action.dtype != torch.int64:
            raise ValueError(f"LinearQ: action must be int64 [B={batch}], got {action.dtype} {list(action.shape)}")
        if features.device.type != "cpu":
            in_range = (((features >= 0) & (features < self.n_features)).all()
                        & ((action >= 0) & (action < self.n_actions)).all())
            torch._assert_async(in_range, "LinearQ: a feature or an action is out of range")
            return
        low, high = torch.aminmax(features)
        action_low, action_high = torch.aminmax(action)
        if low.item() < 0 or high.item() >= self.n_features or action_low.item() < 0 or action_high.item() >= self.n_actions:
            self._range_error(features, action)

    def _range_error(self, features: torch.Tensor, action: torch.Tensor | None = None) -> None:
        if action is not None and bool(((action < 0) | (action >= self.n_actions)).any()):
            raise ValueError(f"LinearQ: action must lie in [0, n_actions={self.n_actions}), got "
                             f"{action.unique().tolist()[:8]}")
        raise ValueError(f"LinearQ: features must lie in [0, n_features={self.n_features}), got values in "
                         f"[{int(features.min())}, {int(features.max())}]")

    def values(self, features: torch.Tensor) -> torch.Tensor:
        """All action values ``[B, n_actions]`` of active features ``[B, n_active]``."""
        self._check(features)
        index = features[:, None, :].expand(-1, self.n_actions, -1)
        try:
            if self._reads is not None:
                traces, table = self._reads
                return traces.values(self.applied_weight, table, features)
            return tiling_sum(torch.gather(self.applied_weight, 2, index))
        except RuntimeError:  # gather checks the bounds itself: say which
            self._range_error(features)
            raise

    def value(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``Q(s, a)`` ``[B]`` of features ``[B, n_active]`` and actions ``[B]``."""
        index = self.flat_index(features, action)
        if self._reads is not None:
            traces, table = self._reads
            return traces.value(self.applied_weight, table, features, action)
        return self.value_at(index)

    def value_at(self, index: torch.Tensor) -> torch.Tensor:
        """The applied weights (no pending updates) at positions ``index`` ``[B, n_active]`` (:meth:`flat_index`), summed."""
        return tiling_sum(self.applied_weight.view(-1)[index])

    def flat_index(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Positions ``[B, n_active]`` of the weights of ``(s, a)`` in ``applied_weight.view(-1)``.

        Raises:
            ValueError: a shape, dtype, feature or action out of range (it would address another trial).
        """
        self._check(features, action)
        trial = torch.arange(features.shape[0], device=features.device)
        return (trial * self.n_actions + action)[:, None] * self.n_features + features

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self.values(tensordict.get(self.in_keys[0])))
        return tensordict
