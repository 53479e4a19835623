"""Tile coding (Albus 1981; Sutton & Barto 2018, section 9.5.4) as a batched TensorDict module."""
from __future__ import annotations

import math
from typing import Literal, Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from pts_torchrl.kernels import Backend, check_backend, runs_compiled

OffsetKind = Literal["uniform", "asymmetric"]


def tiling_offsets(n_tilings: int, n_dims: int, kind: OffsetKind = "uniform",
                   device: torch.device | str | None = None) -> torch.Tensor:
    """Offsets ``o[k, j]`` of tiling ``k`` along dimension ``j``, in tile widths, in ``[0, 1)``.

    ``uniform``: ``o[k, j] = k / n_tilings``; ``asymmetric`` (displacement vector 1, 3, 5, ...):
    ``o[k, j] = frac(k (2j + 1) / n_tilings)``.
    """
    if kind not in ("uniform", "asymmetric"):
        raise ValueError(f"unknown offsets {kind!r}; use 'uniform' or 'asymmetric'")
    k = torch.arange(n_tilings, dtype=torch.float64, device=device)[:, None]
    if kind == "uniform":
        return (k / n_tilings).expand(n_tilings, n_dims).clone()
    displacement = torch.arange(n_dims, dtype=torch.float64, device=device)[None, :] * 2 + 1
    return torch.remainder(k * displacement, n_tilings) / n_tilings


def tile_indices(
    observation: torch.Tensor,
    low: torch.Tensor,
    high: torch.Tensor,
    scale: torch.Tensor,
    offsets: torch.Tensor,
    tiles: int,
    strides: torch.Tensor,
    tiling_base: torch.Tensor,
) -> torch.Tensor:
    """Active feature of every tiling, ``[B, n_tilings]`` int64, for observations ``[B, d]``.

    With ``z_j = (clip(x_j, lo_j, hi_j) - lo_j) * scale_j`` (``scale_j = tiles / (hi_j - lo_j)``) and
    ``c_kj = min(floor(z_j + o_kj), tiles)``, the feature of tiling ``k`` is
    ``k (tiles + 1)^d + sum_j c_kj (tiles + 1)^j``.
    """
    z = (torch.clamp(observation.to(torch.float64), low, high) - low) * scale
    coords = torch.floor(z[:, None, :] + offsets).clamp_(max=tiles).to(torch.int64)
    return (coords * strides).sum(-1) + tiling_base


class TileCoder(TensorDictModuleBase):
    """Maps ``[B, d]`` observations to the active feature index of each tiling.

    Each tiling is a regular grid of ``tiles`` intervals per dimension over the dimension's range,
    tiling ``k`` shifted by ``offsets[k]`` tile widths; a shifted tiling needs ``tiles + 1`` intervals
    per dimension to cover the range. Inputs outside the range (``+-inf`` too) are clipped into it;
    a NaN input is refused.

    Args:
        n_tilings: number of tilings.
        tiles: intervals per dimension of the range (10 in the paper).
        ranges: ``(low, high)`` per observation dimension.
        offsets: ``"uniform"`` (tiling k offset by k / n_tilings) or ``"asymmetric"``.

    Keyword Args:
        in_key: observation key. out_key: features key. device: of the buffers (as the observations).
        backend: ``"auto"`` (default) computes the features of CPU observations in one compiled call, the fused
            engine's tile coder (:mod:`pts_torchrl.kernels.module_rows`); ``"torch"``: torch operations
            (:func:`tile_indices`, any device); ``"kernels"``: compiled only. The same integers either way.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> coder = TileCoder(14, 10, [(-1.2, 0.6), (-0.07, 0.07)])
        >>> td = coder(TensorDict({"observation": torch.tensor([[-0.5, 0.0]])}, batch_size=[1]))
        >>> td["features"].shape, coder.n_features
        (torch.Size([1, 14]), 1694)
    """

    def __init__(
        self,
        n_tilings: int,
        tiles: int,
        ranges: Sequence[tuple[float, float]],
        offsets: OffsetKind = "uniform",
        *,
        in_key: NestedKey = "observation",
        out_key: NestedKey = "features",
        device: torch.device | str | None = None,
        backend: Backend = "auto",
    ) -> None:
        super().__init__()
        self.backend = check_backend("TileCoder", backend)
        for name, size in (("n_tilings", n_tilings), ("tiles", tiles)):
            if isinstance(size, bool) or not isinstance(size, int) or size < 1:
                raise ValueError(f"TileCoder: {name} must be an int >= 1, got {size!r}")
        if not ranges or not all(len(pair) == 2 and math.isfinite(float(pair[0])) and math.isfinite(float(pair[1]))
                                 and math.isfinite(tiles / (float(pair[1]) - float(pair[0])))
                                 and float(pair[1]) > float(pair[0]) for pair in ranges):
            raise ValueError(f"TileCoder: ranges must be finite (low, high) pairs with high > low, got {list(ranges)}")
        bounds = torch.tensor([[float(low), float(high)] for low, high in ranges], dtype=torch.float64, device=device)
        self.in_keys = [in_key]
        self.out_keys = [out_key]
        self.n_tilings, self.tiles, self.n_dims = n_tilings, tiles, bounds.shape[0]
        self.tiles_per_tiling = (tiles + 1) ** self.n_dims
        self.n_features = n_tilings * self.tiles_per_tiling
        self.register_buffer("low", bounds[:, 0].clone())
        self.register_buffer("high", bounds[:, 1].clone())
        width = bounds[:, 1] - bounds[:, 0]
        self.register_buffer("scale", torch.full_like(width, float(tiles)) / width)
        self.register_buffer("offsets", tiling_offsets(n_tilings, self.n_dims, offsets, bounds.device))
        self.register_buffer("strides", (tiles + 1) ** torch.arange(self.n_dims, dtype=torch.int64, device=bounds.device))
        self.register_buffer("tiling_base",
                             torch.arange(n_tilings, dtype=torch.int64, device=bounds.device) * self.tiles_per_tiling)

    def indices(self, observation: torch.Tensor) -> torch.Tensor:
        """Active features ``[B, n_tilings]`` of observations ``[B, d]``."""
        if observation.ndim != 2 or observation.shape[-1] != self.n_dims:
            raise ValueError(
                f"TileCoder expects observations of shape [B, {self.n_dims}], got {list(observation.shape)}"
            )
        if self.backend != "torch" and runs_compiled("TileCoder", self.backend, self._fits(observation),
                                                     "float observations and float64 buffers on the CPU"):
            return self._compiled_indices(observation)
        # NaN would become index INT64_MIN (+-inf clip into the range): on the CPU one reduction, exact check only
        # if NaN; elsewhere a device-side assert (no host sync)
        if observation.device.type != "cpu":
            torch._assert_async(~torch.isnan(observation).any(), "TileCoder: observation holds NaN")
        elif math.isnan(observation.sum().item()) and bool(torch.isnan(observation).any()):
            self._refuse_nan(observation)
        return tile_indices(observation, self.low, self.high, self.scale, self.offsets, self.tiles, self.strides, self.tiling_base)

    def _fits(self, observation: torch.Tensor) -> bool:
        return (observation.device.type == "cpu" and observation.is_floating_point() and self.low.device.type == "cpu"
                and self.low.dtype == self.offsets.dtype == torch.float64)

    def _compiled_indices(self, observation: torch.Tensor) -> torch.Tensor:
        from pts_torchrl.kernels import tile_rows

        states = observation.detach().to(torch.float64).contiguous()
        out = torch.empty((states.shape[0], self.n_tilings), dtype=torch.int64, device="cpu")
        if tile_rows(self.n_tilings, self.tiles, self.low.numpy(), self.high.numpy(), self.scale.numpy(),
                     self.offsets.numpy(), states.numpy(), out.numpy()):
            self._refuse_nan(observation)
        return out

    @staticmethod
    def _refuse_nan(observation: torch.Tensor) -> None:
        rows = torch.isnan(observation).any(-1).nonzero().flatten().tolist()[:8]
        raise ValueError(f"TileCoder: observation holds NaN (rows {rows})")

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self.indices(tensordict.get(self.in_keys[0])))
        return tensordict
