"""Ranges of independent trials run on threads: the fused loop's parallelism.

The compiled loop (:func:`~pts_torchrl.kernels.agent.run_trials`) releases the GIL, so ``n`` threads each
advance a contiguous range of the B trials (numba's thread count, ``numba.set_num_threads``, caps ``n``). The
ranges hold equal numbers of the trials still running (a finished trial costs one check), so the threads stay
evenly loaded as trials finish at different times. A trial's numbers do not depend on which thread runs it or
when.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba as nb
import numpy as np

_POOLS: dict[int, ThreadPoolExecutor] = {}


def trial_ranges(batch: int, n_threads: int, active: np.ndarray | None = None) -> list[tuple[int, int]]:
    """``n = min(n_threads, batch)`` contiguous ranges covering ``0:batch`` whose counts of ``active`` trials
    (default: all) differ by at most one; fewer ranges when fewer trials are active (at least one range)."""
    running = np.cumsum(np.ones(batch, bool) if active is None else np.asarray(active, bool))
    total = int(running[-1]) if batch else 0
    n = max(1, min(n_threads, total))
    quotas = np.linspace(0, total, n + 1).round().astype(int)[1:-1]
    inner = np.searchsorted(running, quotas, side="left") + 1  # each range ends at the trial that fills its quota
    bounds = [0, *inner.tolist(), batch]
    return [(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:])]


def over_trials(kernel, batch: int, *args, active: np.ndarray | None = None) -> None:
    """``kernel(first, stop, *args)`` for every range of :func:`trial_ranges`, the first on this thread."""
    ranges = trial_ranges(batch, nb.get_num_threads(), active)
    helpers = len(ranges) - 1
    if helpers and helpers not in _POOLS:
        _POOLS[helpers] = ThreadPoolExecutor(helpers, thread_name_prefix="pts-trials")
    futures = [_POOLS[helpers].submit(kernel, lo, hi, *args) for lo, hi in ranges[1:]]
    kernel(*ranges[0], *args)
    for future in futures:
        future.result()
