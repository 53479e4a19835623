"""Inter-task mappings for the fused path: the arrays of an :class:`~pts_torchrl.modules.InterTaskMapping`.

One mapping, two forms: the modules' :class:`~pts_torchrl.modules.InterTaskMapping` (Taylor, Stone &
Liu 2007; Brys et al. 2015) is the definition, :func:`kernel_mapping` its translation. ``chi_S`` is a
list of alternatives, each selecting target-state dimensions as the source state; ``chi_A`` maps every
target action to a source action; ``rho_A`` maps every source action to target actions. Ambiguous
choices carry cumulative probabilities (the first ``i`` with ``u < c_i`` is taken).

>>> from pts_torchrl.modules import mountain_car_3d_to_2d
>>> m = kernel_mapping(mountain_car_3d_to_2d(), 2)
>>> m.chi_dims.tolist(), m.chi_a.tolist(), m.rho_a.tolist()
([[0, 1], [2, 3]], [1, 0, 2, 0, 2], [[1, 3], [0, 0], [2, 4]])
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pts_torchrl.modules.mappings import IdentityState, InterTaskMapping, SelectDims


class Mapping(NamedTuple):
    chi_dims: np.ndarray  # [n_alt, d_src] int64
    chi_cum: np.ndarray  # [n_alt] float64
    chi_a: np.ndarray  # [A] int64
    rho_a: np.ndarray  # [A_src, n_rho] int64
    rho_cum: np.ndarray  # [A_src, n_rho] float64


def kernel_mapping(mapping: InterTaskMapping, n_dims: int) -> Mapping:
    """The fused path's arrays of ``mapping`` for source states of ``n_dims`` dimensions.

    :class:`~pts_torchrl.modules.mappings.SelectDims` gives its ``dims``, an
    :class:`~pts_torchrl.modules.mappings.IdentityState` all ``n_dims``; any other state map is refused.
    """
    dims = []
    for state_map in mapping.state_maps:
        if isinstance(state_map, SelectDims):
            dims.append(state_map.dims.tolist())
        elif isinstance(state_map, IdentityState):
            dims.append(list(range(n_dims)))
        else:
            raise ValueError("the fused path maps states by SelectDims or IdentityState, not "
                             f"{type(state_map).__name__}; use engine.backend=torch")
    return Mapping(np.ascontiguousarray(dims, dtype=np.int64),
                   np.ascontiguousarray(mapping.state_cumulative.cpu().numpy(), dtype=np.float64),
                   np.ascontiguousarray(mapping.action_map.cpu().numpy(), dtype=np.int64),
                   np.ascontiguousarray(mapping.reuse_actions.cpu().numpy(), dtype=np.int64),
                   np.ascontiguousarray(mapping.reuse_cumulative.cpu().numpy(), dtype=np.float64))
