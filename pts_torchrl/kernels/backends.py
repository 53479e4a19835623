"""Which implementation a torch-path module runs: the fused engine's compiled functions or torch operations.

``"kernels"``: the compiled functions on the tensors' memory (float64, CPU); ``"torch"``: torch operations (any
device and dtype); ``"auto"``: the compiled functions where they apply. Both give the same bits; the torch
operations are the reference the tests compare against.
"""
from __future__ import annotations

from typing import Literal

Backend = Literal["auto", "torch", "kernels"]
BACKENDS = ("auto", "torch", "kernels")


def check_backend(owner: str, backend: str) -> str:
    """``backend``, or a ValueError naming ``owner`` and the choices."""
    if backend not in BACKENDS:
        raise ValueError(f"{owner}: unknown backend {backend!r}; use 'auto', 'torch' or 'kernels'")
    return backend


def runs_compiled(owner: str, backend: str, fits: bool, needs: str) -> bool:
    """Whether ``backend`` runs the compiled functions for inputs that ``fits`` them (``needs`` says what fits);
    ``"kernels"`` with inputs that do not fit is a ValueError."""
    if backend == "kernels" and not fits:
        raise ValueError(f"{owner}(backend='kernels') needs {needs}; use backend='torch' or 'auto' for others")
    return backend != "torch" and fits
