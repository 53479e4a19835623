"""The values the fused loop indexes with, checked once per chunk in Python (numba does no bounds checks).

The shapes and dtypes are :meth:`FusedAgent._check`'s (the env's state: its ``check_state``, a classic-control
state also finite); here the contents that would make the compiled loop read or write outside an array:
an action outside ``[0, A)``, a draw cursor outside ``[0, T]``, negative counters
(the traces' clocks: :func:`~pts_torchrl.kernels.buffers.check_traces`). O(B) work per chunk; the ``[T, B, 2, 6]`` draws come from
:class:`~pts_torchrl.trainers.DrawStream` and the weights are only read as values.
"""
from __future__ import annotations

import numpy as np


def _refuse(name: str, bad: np.ndarray, allowed: str) -> None:
    if bad.any():
        raise ValueError(f"fused state: {name} must be {allowed}; trials {np.flatnonzero(bad)[:8].tolist()} are not")


def check_state_values(st, n_actions: int, rows: int) -> None:
    """Raise ``ValueError`` naming the field and the trials whose values the kernel cannot index with."""
    _refuse("action", (st.action < 0) | (st.action >= n_actions), f"in [0, {n_actions})")
    _refuse("cursor", (st.cursor < 0) | (st.cursor > rows), f"in [0, {rows}] (the chunk's rows)")
    _refuse("t", st.t < 0, ">= 0")
    _refuse("episodes", st.episodes < 0, ">= 0")
