"""``cos`` and ``sin`` of CPU tensors by the C library, the functions the numba kernels call.

PyTorch's CPU ``cos``/``sin`` run SLEEF's vectorised code (to 1 ulp), which differs from libm's in
about 0.2% of float64 arguments, even for two-element tensors; one such ulp in one step makes the
torch path and the fused path (numba's ``math.cos`` is libm's) diverge. NumPy's float64 ``cos``/``sin``
are libm's, so on the CPU the envs take them from there (zero-copy); other devices use torch's.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def cos(x: Tensor) -> Tensor:
    """``cos(x)``, element for element equal to libm's ``cos`` on the CPU."""
    return torch.from_numpy(np.asarray(np.cos(x.numpy()))) if x.device.type == "cpu" else torch.cos(x)


def sin(x: Tensor) -> Tensor:
    """``sin(x)``, element for element equal to libm's ``sin`` on the CPU."""
    return torch.from_numpy(np.asarray(np.sin(x.numpy()))) if x.device.type == "cpu" else torch.sin(x)
