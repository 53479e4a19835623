"""The arrays the fused loops take: sparse-trace allocation and the shape, dtype and layout checks.

Shared by :mod:`pts_torchrl.kernels.fused` and :mod:`pts_torchrl.kernels.mario_agent`: the kernels
index without bounds checks, so every array is checked here before a call.
"""
from __future__ import annotations

import numpy as np

from pts_torchrl.kernels.agent import Traces


def allocate_traces(batch: int, capacity: int, n_features: int) -> Traces:
    """Empty sparse traces: ``feat``/``act`` ``[B, C]`` int32, ``val`` ``[B, C]`` float64, ``count`` ``[B]``
    int64, ``pos`` ``[B, F]`` int32 filled with -1."""
    return Traces(np.zeros((batch, capacity), np.int32), np.zeros((batch, capacity), np.int32),
                  np.zeros((batch, capacity)), np.zeros(batch, np.int64), np.full((batch, n_features), -1, np.int32))


def expect(name: str, arr: np.ndarray, shape: tuple, dtype) -> None:
    if arr.shape != shape or arr.dtype != dtype or not arr.flags.c_contiguous:
        raise ValueError(f"{name} must be C-contiguous {np.dtype(dtype)} {shape}, got {arr.dtype} {arr.shape}")


def check_traces(name: str, tr: Traces, b: int, capacity: int, f: int) -> None:
    if tr.feat.shape[0] != b or tr.feat.shape[1] < capacity:
        raise ValueError(f"{name} need capacity >= {capacity}, got {tr.feat.shape}")
    expect(f"{name}.feat", tr.feat, tr.feat.shape, np.int32)
    expect(f"{name}.act", tr.act, tr.feat.shape, np.int32)
    expect(f"{name}.val", tr.val, tr.feat.shape, np.float64)
    expect(f"{name}.count", tr.count, (b,), np.int64)
    expect(f"{name}.pos", tr.pos, (b, f), np.int32)


def as_draws(draws: np.ndarray, shape: tuple) -> np.ndarray:
    if draws.shape != shape or draws.dtype != np.float64:
        raise ValueError(f"draws must be float64 {shape}, got {draws.dtype} {draws.shape}")
    return draws


def check_outputs(steps_out: np.ndarray, returns_out: np.ndarray, shape: tuple) -> None:
    """``steps_out`` int32 and ``returns_out`` float64, both ``shape`` = ``(B, max_episodes)``."""
    if steps_out.shape != shape or steps_out.dtype != np.int32:
        raise ValueError(f"steps_out must be int32 {shape}")
    if returns_out.shape != shape or returns_out.dtype != np.float64:
        raise ValueError(f"returns_out must be float64 {shape}")
