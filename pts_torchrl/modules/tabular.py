"""A tabular encoder: a discrete state index is a one-hot feature (tabular Q as a linear Q)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey


class TabularEncoder(TensorDictModuleBase):
    """Maps a discrete state index ``[B]`` to its single active feature ``[B, 1]``.

    It has the :class:`~pts_torchrl.modules.TileCoder` interface (one "tiling" of ``n_states``
    tiles), so the same :class:`~pts_torchrl.modules.LinearQ` and learners serve tabular tasks.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> encoder = TabularEncoder(7072)
        >>> encoder(TensorDict({"state": torch.tensor([3, 7071])}, batch_size=[2]))["features"]
        tensor([[   3],
                [7071]])
    """

    n_tilings = 1

    def __init__(self, n_states: int, *, in_key: NestedKey = "state", out_key: NestedKey = "features") -> None:
        super().__init__()
        if n_states < 1:
            raise ValueError(f"n_states must be >= 1, got {n_states}")
        self.n_features = n_states
        self.in_keys = [in_key]
        self.out_keys = [out_key]

    def indices(self, state: torch.Tensor) -> torch.Tensor:
        """Active feature ``[B, 1]`` of state indices ``[B]`` (or ``[B, 1]``)."""
        state = state.reshape(state.shape[0], -1)
        if state.shape[1] != 1 or state.dtype not in (torch.int64, torch.int32):
            raise ValueError(f"TabularEncoder expects integer state indices of shape [B], got {state.dtype} {list(state.shape)}")
        out_of_range = ((state < 0) | (state >= self.n_features)).any()
        if state.device.type != "cpu":  # no host sync: a device-side assert
            torch._assert_async(~out_of_range, "TabularEncoder: state index out of range")
        elif bool(out_of_range):
            raise ValueError(f"state index out of range [0, {self.n_features})")
        return state.to(torch.int64)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self.indices(tensordict.get(self.in_keys[0])))
        return tensordict
