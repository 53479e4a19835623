"""Several sources as one source record of the fused loop: the soft vote of their R_pi, and PPR's library.

:class:`SourceSet` holds ``K`` sources over one source tile coder, each with its own inter-task mapping (tables
padded to the largest, cumulative probabilities padded with 1.0, which no uniform reaches) and its kind:

- a greedy source (a learned or random Q): ``pi_k(s, .) = 1`` on every tied maximiser of ``Q_k(chi_S(s), .)``
  (Brys et al. 2015);
- a demonstrator (``frequency[k]``): ``pi_k(s, .) = 1/n_t sum_t f(x_t(s), .)``, the tile-coded action frequency
  of the recorded pairs (:mod:`pts_torchrl.modules.demonstrations`; its table in place of Q's weights).

PTS's secondary reward is the mean over sources of each one's mean over its state alternatives,
``R_pi(s, a) = 1/K sum_k 1/n_k sum_i pi_k(chi_S,k,i(s), chi_A,k(a))`` (the soft vote, Brys et al. 2017), summed in
the torch path's order (:class:`~pts_torchrl.modules.source_set.MeanSourcePolicy`), so both engines give the same
floats. PPR reuses the source chosen at the episode's start from the per-trial uniforms ``selection_draws[b, e]``:
PRQ-Learning's softmax of ``tau W`` (``tau = tau_step e``, ``W_k`` the mean return of the episodes that reused
source ``k``; Fernandez & Veloso 2006) or uniformly (:class:`~pts_torchrl.modules.policy_library.PolicyLibraryReuse`).
The library's state (``W``, the uses, the choice) is the run's state (:class:`LibraryState`, checkpointed).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pts_torchrl.facts.draw_slots import U_CHI, U_RHO, U_TIE
from pts_torchrl.facts.mappings import Mapping
from pts_torchrl.kernels._dispatch import implements
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.behaviour import greedy_tie, max_value, pick_in_row, ppr_action, r_pi_all
from pts_torchrl.kernels.sources import library_choose, library_record, source_scratch
from pts_torchrl.kernels.tiles import TileParams, tile_features

LIBRARY_PRQ = 0
LIBRARY_UNIFORM = 1
LIBRARY_IDS = {"prq": LIBRARY_PRQ, "uniform": LIBRARY_UNIFORM}


class SourceSet(NamedTuple):
    """``K`` sources on one source tile coder, each with its mapping (all numba-passable)."""

    weights: np.ndarray  # [B, K, A_src, F_src] float64: Q_k's weights, or a demonstrator's frequency table (f^T)
    frequency: np.ndarray  # [K] bool: source k is a demonstrator (pi_k its values), else greedy on Q_k
    tiles: TileParams
    n_alt: np.ndarray  # [K] int64: chi_S alternatives of each source's mapping
    chi_dims: np.ndarray  # [K, n_alt_max, d_src] int64
    chi_cum: np.ndarray  # [K, n_alt_max] float64, padded with 1.0
    chi_a: np.ndarray  # [K, A] int64
    rho_a: np.ndarray  # [K, A_src, n_rho_max] int64
    rho_cum: np.ndarray  # [K, A_src, n_rho_max] float64, padded with 1.0
    library: int  # LIBRARY_PRQ | LIBRARY_UNIFORM
    tau_step: float
    selection_draws: np.ndarray  # [B, E + 1] float64: the uniform of trial b's choice for episode e


class LibraryState(NamedTuple):
    """PPR's library, per trial: ``W_k`` (the mean return of the episodes that reused ``k``), their number and the
    source the current episode reuses. A one-column stand-in for a single source."""

    gain: np.ndarray  # [B, K] float64
    uses: np.ndarray  # [B, K] float64
    choice: np.ndarray  # [B] int64


class SourceSetScratch(NamedTuple):
    s_src: np.ndarray  # [d_src] the mapped state
    x_src: np.ndarray  # [n_tilings] its features
    values: np.ndarray  # [A_src] Q_k(x_src, .), or pi_k
    r_k: np.ndarray  # [A] one source's R_pi
    p: np.ndarray  # [K] the library's probabilities, then their running sum
    gain: np.ndarray  # [K] views of the trial's LibraryState rows
    uses: np.ndarray
    choice: np.ndarray  # [1]
    selection_draws: np.ndarray  # [E + 1]


def library_state(batch: int, n_sources: int) -> LibraryState:
    """A fresh library: no gains, no uses, every trial on source 0 (the first choice is drawn before any step)."""
    return LibraryState(np.zeros((batch, n_sources)), np.zeros((batch, n_sources)), np.zeros(batch, np.int64))


def _padded(rows: list[np.ndarray], shape: tuple, fill, dtype) -> np.ndarray:
    out = np.full((len(rows), *shape), fill, dtype=dtype)
    for k, row in enumerate(rows):
        out[(k, *tuple(slice(0, n) for n in row.shape))] = row
    return out


def make_source_set(weights: list[np.ndarray], frequency: list[bool], tiles: TileParams, mappings: list[Mapping],
                    library: str, tau_step: float, selection_draws: np.ndarray) -> SourceSet:
    """The record of ``K`` sources: ``weights[k]`` ``[B, A_src, F_src]`` (a demonstrator's frequency broadcast over
    the trials), ``mappings[k]``'s tables, PPR's ``library`` (``prq`` | ``uniform``) and its uniforms ``[B, E + 1]``."""
    if library not in LIBRARY_IDS:
        raise ValueError(f"library must be one of {sorted(LIBRARY_IDS)}, got {library!r}")
    shapes = {w.shape for w in weights}
    if len(shapes) != 1 or len(weights) != len(mappings) or len(frequency) != len(weights):
        raise ValueError(f"sources need one weights shape and one mapping each, got {sorted(shapes)} for "
                         f"{len(mappings)} mappings")
    (batch, n_src_actions, n_features), = shapes
    if n_features != tiles.n_features or selection_draws.shape[0] != batch:
        raise ValueError(f"source weights must be [B, A_src, {tiles.n_features}], selection draws [B={batch}, E + 1]")
    n_alt = max(m.chi_dims.shape[0] for m in mappings)
    n_rho = max(m.rho_a.shape[1] for m in mappings)
    d_src = {m.chi_dims.shape[1] for m in mappings}
    if d_src != {tiles.dim}:
        raise ValueError(f"every mapping must give {tiles.dim}-dimensional source states, got {sorted(d_src)}")
    return SourceSet(
        np.ascontiguousarray(np.stack(weights, 1), dtype=np.float64), np.asarray(frequency, dtype=np.bool_), tiles,
        np.array([m.chi_dims.shape[0] for m in mappings], np.int64),
        _padded([m.chi_dims for m in mappings], (n_alt, tiles.dim), 0, np.int64),
        _padded([m.chi_cum for m in mappings], (n_alt,), 1.0, np.float64),
        np.stack([m.chi_a for m in mappings]).astype(np.int64),
        _padded([m.rho_a for m in mappings], (n_src_actions, n_rho), 0, np.int64),
        _padded([m.rho_cum for m in mappings], (n_src_actions, n_rho), 1.0, np.float64),
        LIBRARY_IDS[library], float(tau_step), np.ascontiguousarray(selection_draws, dtype=np.float64))


@implements(source_scratch, SourceSet)
def _set_scratch(src, library, b):
    return SourceSetScratch(np.empty(src.chi_dims.shape[2]), np.empty(src.tiles.n_tilings, np.int64),
                            np.empty(src.weights.shape[2]), np.empty(src.chi_a.shape[1]),
                            np.empty(src.weights.shape[1]), library.gain[b], library.uses[b],
                            library.choice[b:b + 1], src.selection_draws[b])


@leaf
def _source_values(src, w_src, obs, k, alt, sc):
    """``sc.values``: ``Q_k(chi_S,k,alt(obs), .)``, or a demonstrator's ``pi_k`` there (the mean over tilings)."""
    for j in range(sc.s_src.shape[0]):
        sc.s_src[j] = obs[src.chi_dims[k, alt, j]]
    tile_features(src.tiles, sc.s_src, sc.x_src)
    for a in range(sc.values.shape[0]):
        acc = 0.0
        for t in range(sc.x_src.shape[0]):
            acc += w_src[k, a, sc.x_src[t]]
        sc.values[a] = acc / sc.x_src.shape[0] if src.frequency[k] else acc


@implements(r_pi_all, SourceSet)
def _set_r_pi(src, w_src, obs, sc, out):
    n_sources = src.n_alt.shape[0]
    for a in range(out.shape[0]):
        out[a] = 0.0
    for k in range(n_sources):
        for a in range(out.shape[0]):
            sc.r_k[a] = 0.0
        for i in range(src.n_alt[k]):
            _source_values(src, w_src, obs, k, i, sc)
            m = max_value(sc.values)
            for a in range(out.shape[0]):
                v = sc.values[src.chi_a[k, a]]
                if src.frequency[k]:
                    sc.r_k[a] += v
                elif v == m:
                    sc.r_k[a] += 1.0
        for a in range(out.shape[0]):
            out[a] += sc.r_k[a] / src.n_alt[k]
    for a in range(out.shape[0]):
        out[a] /= n_sources


@implements(ppr_action, SourceSet)
def _set_ppr_action(src, w_src, obs, u, sc):
    k = sc.choice[0]
    alt = pick_in_row(src.chi_cum, k, u[U_CHI])
    _source_values(src, w_src, obs, k, alt, sc)
    a_src = greedy_tie(sc.values, u[U_TIE])
    return src.rho_a[k, a_src, pick_in_row(src.rho_cum[k], a_src, u[U_RHO])]


@implements(library_choose, SourceSet)
def _set_choose(src, sc, episode):
    """The source of episode ``episode``: the first ``k`` whose running sum of ``P(k)`` exceeds the episode's
    uniform; ``P`` PRQ's softmax ``exp(x_k - max x) / sum_j exp(x_j - max x)``, ``x = tau_step episode W``."""
    n = sc.p.shape[0]
    if src.library == LIBRARY_UNIFORM:
        for k in range(n):
            sc.p[k] = 1.0 / n
    else:
        tau = src.tau_step * episode
        top = tau * sc.gain[0]
        for k in range(1, n):
            top = max(top, tau * sc.gain[k])
        total = 0.0
        for k in range(n):
            sc.p[k] = math.exp(tau * sc.gain[k] - top)
            total += sc.p[k]
        for k in range(n):
            sc.p[k] /= total
    u = sc.selection_draws[min(episode, sc.selection_draws.shape[0] - 1)]
    running = 0.0
    choice = n - 1
    for k in range(n):
        running += sc.p[k]
        if u < running:
            choice = k
            break
    sc.choice[0] = choice


@implements(library_record, SourceSet)
def _set_record(src, sc, ret):
    """``W_k <- (W_k U_k + R) / (U_k + 1)``, ``U_k += 1`` for the source the ended episode reused."""
    k = sc.choice[0]
    sc.gain[k] = (sc.gain[k] * sc.uses[k] + ret) / (sc.uses[k] + 1.0)
    sc.uses[k] += 1.0
