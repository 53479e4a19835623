"""Source policies' values for the fused loop, dispatched on the source record's type.

A source is greedy on a linear Q over its own features (Brys et al. 2015): ``Q_src(chi_S,i(s), .)`` for the
state-mapping alternative ``i``. :class:`TiledSource` tile-codes the mapped state dimensions of a classic-control
state vector; :class:`TabularSource` looks the tabular index up in a state map (Mario: chi_S drops the enemy).
Both carry the action maps ``chi_A`` / ``rho_A``; :mod:`pts_torchrl.kernels.behaviour` builds R_pi and PPR on
:func:`source_values`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pts_torchrl.kernels._dispatch import implements, protocol
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.tiles import TileParams, tile_features


class TiledSource(NamedTuple):
    """A source greedy on a tile-coded linear Q, with the inter-task mappings (all numba-passable)."""

    weights: np.ndarray  # [B, A_src, F_src] source Q weights per trial
    tiles: TileParams  # the source tile coder
    chi_dims: np.ndarray  # [n_alt, d_src] int64: target-state dims of each chi_S alternative
    chi_cum: np.ndarray  # [n_alt] float64 cumulative probabilities
    chi_a: np.ndarray  # [A] int64: chi_A, target action -> source action
    rho_a: np.ndarray  # [A_src, n_rho] int64: rho_A alternatives, source action -> target action
    rho_cum: np.ndarray  # [A_src, n_rho] float64 cumulative probabilities


class TabularSource(NamedTuple):
    """A source greedy on a tabular Q, chi_S a table over the target's states (one alternative)."""

    weights: np.ndarray  # [B, A_src, F_src]
    state_map: np.ndarray  # [F] int64: chi_S, target state -> source state
    chi_cum: np.ndarray  # [1] float64: [1.0]
    chi_a: np.ndarray
    rho_a: np.ndarray
    rho_cum: np.ndarray


class TiledScratch(NamedTuple):
    s_src: np.ndarray  # [d_src] the mapped state
    x_src: np.ndarray  # [n_tilings] its features
    q_src: np.ndarray  # [A_src] its source values


class TabularScratch(NamedTuple):
    x_src: np.ndarray  # [1]
    q_src: np.ndarray  # [A_src]


@leaf
def linear_values(w, x, out):
    """``out[a] = sum_k w[a, x_k]``, summed in tiling order in float64."""
    for a in range(w.shape[0]):
        acc = 0.0
        for k in range(x.shape[0]):
            acc += w[a, x[k]]
        out[a] = acc


@protocol
def source_scratch(src, library, b):
    """Trial ``b``'s scratch of the source functions (``library``: the run's
    :class:`~pts_torchrl.kernels.source_set.LibraryState`, read by several sources)."""


@protocol
def source_values(src, w_src, obs, alt, sc):
    """``sc.q_src = Q_src(chi_S,alt(obs), .)`` with the trial's source weights ``w_src`` ``[A_src, F_src]``."""


@protocol
def library_choose(src, sc, episode):
    """PPR's choice of the source that episode ``episode`` of the scratch's trial reuses (several sources)."""


@protocol
def library_record(src, sc, ret):
    """Fold an ended episode's return ``ret`` into the gain of the source it reused (several sources)."""


@implements(source_scratch, TiledSource)
def _tiled_scratch(src, library, b):
    return TiledScratch(np.empty(src.chi_dims.shape[1]), np.empty(src.tiles.n_tilings, np.int64),
                        np.empty(src.weights.shape[1]))


@implements(source_values, TiledSource)
def _tiled_values(src, w_src, obs, alt, sc):
    for j in range(sc.s_src.shape[0]):
        sc.s_src[j] = obs[src.chi_dims[alt, j]]
    tile_features(src.tiles, sc.s_src, sc.x_src)
    linear_values(w_src, sc.x_src, sc.q_src)


@implements(source_scratch, TabularSource)
def _tabular_scratch(src, library, b):
    return TabularScratch(np.empty(1, np.int64), np.empty(src.weights.shape[1]))


@implements(source_values, TabularSource)
def _tabular_values(src, w_src, obs, alt, sc):
    sc.x_src[0] = src.state_map[np.int64(obs[0])]  # the tabular index, exact in float64
    linear_values(w_src, sc.x_src, sc.q_src)

def _one_source_choose(src, sc, episode):
    """One source: nothing to choose."""


def _one_source_record(src, sc, ret):
    """One source: nothing to record."""


for _record in (TiledSource, TabularSource):
    implements(library_choose, _record)(_one_source_choose)
    implements(library_record, _record)(_one_source_record)
