"""The arrays the fused loops take: trace allocation and the shape, dtype and layout checks.

Used by :mod:`pts_torchrl.kernels.fused` for every env: the kernels
index without bounds checks, so every array is checked here before a call.
"""
from __future__ import annotations

import numpy as np

from pts_torchrl.kernels.traces import LazyTraces, materialize_kernel, ring_length
from pts_torchrl.facts.traces import powers, trace_length

MAX_CLOCK = np.iinfo(np.int32).max
"""The steps a trial's traces can count (``vis_t`` is int32)."""


def _layout(batch: int, n_features: int, n_active: int, length: int, n_tables: int) -> tuple:
    r = ring_length(length)
    return (((batch, 2), np.int64), ((batch, n_tables, r), np.float64), ((batch, r), np.int64),
            ((batch, r), np.int64), ((batch, n_features), np.int32), ((batch, n_features), np.int8),
            ((batch, r, n_active), np.int32), ((length,), np.float64))


def allocate_traces(batch: int, n_features: int, n_active: int, gamma_lambda: float, threshold: float,
                    n_tables: int = 1) -> LazyTraces:
    """Empty lazily applied traces of ``batch`` trials over ``n_features`` features, ``n_active`` per step, for
    ``n_tables`` weight tables: clock 0, no cut, no live visit (``vis_t = -1``), empty ring."""
    length = trace_length(gamma_lambda, threshold)
    shapes = _layout(batch, n_features, n_active, length, n_tables)
    fill = {"vis_t": -1, "ring": -1}
    arrays = [np.full(shape, fill.get(name, 0), dtype) for name, (shape, dtype) in zip(LazyTraces._fields, shapes)]
    arrays[-1] = powers(gamma_lambda, length)
    return LazyTraces(*arrays)


def expect(name: str, arr: np.ndarray, shape: tuple, dtype) -> None:
    if arr.shape != shape or arr.dtype != dtype or not arr.flags.c_contiguous:
        raise ValueError(f"{name} must be C-contiguous {np.dtype(dtype)} {shape}, got {arr.dtype} {arr.shape}")


def check_traces(name: str, tr: LazyTraces, batch: int, n_features: int, n_active: int, gamma_lambda: float,
                 threshold: float, n_tables: int, rows: int) -> None:
    """``tr`` has :func:`allocate_traces`'s layout for this configuration and clock room for ``rows`` more steps."""
    length = trace_length(gamma_lambda, threshold)
    for field, arr, (shape, dtype) in zip(tr._fields, tr, _layout(batch, n_features, n_active, length, n_tables)):
        expect(f"{name}.{field}", arr, shape, dtype)
    if not np.array_equal(tr.powers, powers(gamma_lambda, length)):
        raise ValueError(f"{name}.powers must be gl^j of this learner")
    now = tr.clock[:, 0]
    if (now < 0).any() or (now > MAX_CLOCK - rows).any() or (tr.clock[:, 1] < 0).any():
        raise ValueError(f"{name}.clock must be in [0, {MAX_CLOCK - rows}] for {rows} more steps")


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


def exact_tables(traces: LazyTraces, phi_traces: LazyTraces, theta: np.ndarray, phi: np.ndarray, shared: bool,
                 own_phi: bool) -> tuple[np.ndarray, np.ndarray]:
    """Copies of ``theta`` and ``phi`` with every pending trace update applied (the trace state unchanged):
    Q's structure serves ``phi`` too when ``shared`` (SARSA + dynamic PTS), Phi's own when ``own_phi``."""
    theta, phi = theta.copy(), phi.copy()
    materialize_kernel(traces, theta, phi if shared else theta)
    if own_phi:
        materialize_kernel(phi_traces, phi, phi)
    return theta, phi
