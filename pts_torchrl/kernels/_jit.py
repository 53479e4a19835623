"""``leaf``: njit for the allocation-free helpers of the fused loop.

Numba reference-counts every array a compiled function receives (NRT incref/decref, atomic operations),
and a helper that takes a tuple of arrays pays that on every call: for the tile coder about 60% of its
time. Helpers that allocate nothing are compiled without NRT (numba's ``_nrt=False`` target option),
which drops the counting; where a numba version lacks the option they fall back to plain ``njit``.
The cache is keyed on the whole kernel source (:mod:`pts_torchrl.kernels._numba_cache`).
"""
from __future__ import annotations

import numba as nb
from numba.core.cpu import CPUTargetOptions

from pts_torchrl.kernels._numba_cache import CACHE

_OPTIONS = {"cache": CACHE, "_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {"cache": CACHE}


def leaf(fn):
    """Compile ``fn`` (no array allocation, no slicing that needs NRT) as a cached, NRT-free njit function."""
    return nb.njit(**_OPTIONS)(fn)


def inlined_leaf(fn):
    """:func:`leaf`, inlined into its callers at numba's IR level (``inline="always"``): for small helpers called
    per feature, whose many array arguments (a tuple of eight trace arrays) would otherwise be passed per call."""
    return nb.njit(inline="always", **_OPTIONS)(fn)
