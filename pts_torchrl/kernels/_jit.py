"""``leaf``: njit for the allocation-free helpers of the fused loop.

Numba reference-counts every array a compiled function receives (NRT incref/decref, atomic operations),
and a helper that takes a tuple of arrays pays that on every call: for the tile coder about 60% of its
time. Helpers that allocate nothing are compiled without NRT (numba's ``_nrt=False`` target option),
which drops the counting; where a numba version lacks the option they fall back to plain ``njit``.
The cache is keyed on the whole kernel source (:mod:`pts_torchrl.kernels._numba_cache`).

``inlined_leaf`` inlines at numba's IR level. The loop's per-step chain (the update, the traces' visit, end and
reads) is inlined into the loop body this way: called as separate functions, each call passes the records by
value (a trace record is eight arrays, about sixty machine words), and the chain cost half of a Mountain Car 2D
agent-step (docs/benchmarks.md, 2026-12-25). Numba 0.68 on Python 3.11 then reports ``NumbaIRAssumptionWarning``
("variable ... is not in scope") for functions inlined through an overload, as the protocol functions of
:mod:`pts_torchrl.kernels._dispatch` are: a pedantic check of its SSA pass (numba issue 9489, open), not an
error. Those warnings, located in this package's kernels only, are not shown; the compiled loop is checked against
its references, float for float, by tests/kernels and by the committed runs (scripts/check_committed_runs.py).
"""
from __future__ import annotations

import warnings

import numba as nb
from numba.core.cpu import CPUTargetOptions
from numba.core.errors import NumbaIRAssumptionWarning

from pts_torchrl.kernels._numba_cache import CACHE

_OPTIONS = {"cache": CACHE, "_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {"cache": CACHE}

warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning, module=r".*[/\\]pts_torchrl[/\\]kernels[/\\]")


def leaf(fn):
    """Compile ``fn`` (no array allocation, no slicing that needs NRT) as a cached, NRT-free njit function."""
    return nb.njit(**_OPTIONS)(fn)


def inlined_leaf(fn):
    """:func:`leaf`, inlined into its callers at numba's IR level (``inline="always"``): for helpers called per
    feature or per step, whose many array arguments (a tuple of eight trace arrays) would otherwise be passed per
    call."""
    return nb.njit(inline="always", **_OPTIONS)(fn)
