"""How long a replacing eligibility trace lives under a threshold, and its decay factors (Singh & Sutton 1996).

Torch- and numba-free: both engines' lazily applied traces (``kernels/traces.py``, ``learners/lazy_traces.py``)
take their constants from here.
"""
from __future__ import annotations

import numpy as np


def trace_length(gamma_lambda: float, threshold: float, max_length: int = 10_000) -> int:
    """``L``: the updates one visit receives, ``1 + max{k : (gamma lambda)^k >= threshold}`` (the dense traces'
    exact cut-off, ``gl^k`` by repeated multiplication).

    >>> trace_length(0.95, 1e-3), trace_length(0.45, 1e-3), trace_length(0.0, 1e-3)
    (135, 9, 1)
    """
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


def powers(gamma_lambda: float, length: int) -> np.ndarray:
    """``gl^j`` for ``j < L``: ``pow[0] = 1``, ``pow[j] = pow[j - 1] * gl`` (float64, the dense traces' decays)."""
    out = np.empty(length)
    value = 1.0
    for j in range(length):
        out[j] = value
        value = value * gamma_lambda
    return out


def accumulating_length(gamma_lambda: float, threshold: float) -> int:
    """``L_max``: the most updates an accumulating trace (``e <- gl e + 1`` on a visit, Sutton & Barto 2018 eq.
    12.5) receives from its last visit on: :func:`trace_length` from the largest value one can reach, the float
    fixed point of ``e <- gl e + 1`` (rounding is monotone, so no trace exceeds it). Per trial at most
    ``n_active L_max`` (feature, action) traces are live.

    >>> accumulating_length(0.95, 1e-3), accumulating_length(0.45, 1e-3), accumulating_length(0.0, 1e-3)
    (194, 10, 1)
    """
    trace_length(gamma_lambda, threshold)  # the same refusals
    top, previous = 1.0, 0.0
    while top != previous:
        top, previous = top * gamma_lambda + 1.0, top
    length, value = 1, top * gamma_lambda
    while value >= threshold:
        length, value = length + 1, value * gamma_lambda
    return length
