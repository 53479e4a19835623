"""Inter-task mappings as tables (Taylor, Stone & Liu 2007; Brys et al. 2015): the form the fused engine reads.

``chi_S`` is a list of alternatives, each selecting target-state dimensions as the source state; ``chi_A`` maps
every target action to a source action; ``rho_A`` maps every source action to target actions. Ambiguous choices
carry cumulative probabilities (the first ``i`` with ``u < c_i`` is taken). The definition is the modules'
:class:`~pts_torchrl.modules.InterTaskMapping`; :func:`~pts_torchrl.modules.mappings.kernel_mapping` gives its
tables.

>>> identity_tables(3, 2).chi_dims.tolist(), identity_tables(3, 2).rho_a.tolist()
([[0, 1]], [[0], [1], [2]])
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Mapping(NamedTuple):
    chi_dims: np.ndarray  # [n_alt, d_src] int64
    chi_cum: np.ndarray  # [n_alt] float64
    chi_a: np.ndarray  # [A] int64
    rho_a: np.ndarray  # [A_src, n_rho] int64
    rho_cum: np.ndarray  # [A_src, n_rho] float64


def identity_tables(n_actions: int, n_dims: int) -> Mapping:
    """The tables of the identity mapping between two tasks with ``n_actions`` actions and ``n_dims``-dimensional
    states (``identity_mapping(n_actions)`` translated)."""
    actions = np.arange(n_actions, dtype=np.int64)
    return Mapping(np.arange(n_dims, dtype=np.int64)[None, :], np.ones(1), actions.copy(), actions[:, None].copy(),
                   np.ones((n_actions, 1)))
