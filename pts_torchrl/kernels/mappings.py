"""Inter-task mappings for the fused path (Taylor, Stone & Liu 2007; Brys et al. 2015).

``chi_S`` is a list of alternatives, each selecting target-state dimensions as the source state;
``chi_A`` maps every target action to a source action; ``rho_A`` maps every source action to target
actions. Ambiguous choices carry cumulative probabilities (the first ``i`` with ``u < c_i`` is taken).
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


def make_mapping(chi_dims, chi_prob, chi_a, rho_a, rho_prob) -> Mapping:
    """Build a ``Mapping`` from alternatives and their probabilities (rows of ``rho_prob`` sum to 1)."""
    return Mapping(
        np.ascontiguousarray(chi_dims, dtype=np.int64),
        np.cumsum(np.asarray(chi_prob, dtype=np.float64)),
        np.ascontiguousarray(chi_a, dtype=np.int64),
        np.ascontiguousarray(rho_a, dtype=np.int64),
        np.cumsum(np.asarray(rho_prob, dtype=np.float64), axis=1),
    )


def identity_mapping(d: int, n_actions: int) -> Mapping:
    """Same state, same actions (Cart Pole -> Heavy Cart Pole)."""
    return make_mapping([list(range(d))], [1.0], list(range(n_actions)), [[a] for a in range(n_actions)],
                        [[1.0]] * n_actions)


def mountain_car_3d_from_2d() -> Mapping:
    """MC3D -> MC2D: chi_S = (x, v_x) or (y, v_y), 1/2 each; chi_A: Neutral->Neutral, West/South->Left,
    East/North->Right; rho_A: Left -> West | South, Neutral -> Neutral, Right -> East | North (1/2 each).

    >>> m = mountain_car_3d_from_2d()
    >>> m.chi_a.tolist(), m.rho_a.tolist()
    ([1, 0, 2, 0, 2], [[1, 3], [0, 0], [2, 4]])
    """
    return make_mapping(
        [[0, 1], [2, 3]], [0.5, 0.5],
        [1, 0, 2, 0, 2],
        [[1, 3], [0, 0], [2, 4]],
        [[0.5, 0.5], [1.0, 0.0], [0.5, 0.5]],
    )
