"""The torch path's tile coder, epsilon-greedy and env physics on the CPU: the fused engine's leaf functions over
B rows.

:class:`pts_torchrl.modules.TileCoder`, :func:`pts_torchrl.modules.epsilon_greedy` and the batched classic-control
envs' ``physics`` (backend ``"auto"``, :mod:`pts_torchrl.kernels.backends`) call these on their tensors' memory for
float64 inputs on the CPU: one compiled call per step instead of ten to twenty torch operations each, and the
operations are the fused engine's own (:func:`~pts_torchrl.kernels.tiles.tile_features`,
:func:`~pts_torchrl.kernels.behaviour.epsilon_greedy`, :func:`~pts_torchrl.kernels.physics.env_step`), so both give
the same bits. An input the torch operations would treat otherwise (NaN, a state that is not finite, an action
out of range) is refused before anything is written, and the caller runs the torch operations, which define what
follows from it.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels.behaviour import epsilon_greedy, max_value
from pts_torchrl.kernels.physics import env_step
from pts_torchrl.kernels.tiles import TileParams, tile_features
from pts_torchrl.facts.draw_slots import U_ACTION, U_EXPLORE, U_TIE

HAS_NAN, OUT_OF_RANGE, NOT_FINITE = 1, 2, 3
"""The answers that refuse an input (nothing was written): it holds NaN; an action is out of range; a state is
not finite (the torch operations' ``clamp`` keeps NaN where the compiled ``min``/``max`` would not)."""


@nb.njit(cache=CACHE)
def _has_nan(x):
    for b in range(x.shape[0]):
        for j in range(x.shape[1]):
            if math.isnan(x[b, j]):
                return True
    return False


@nb.njit(cache=CACHE)
def _all_finite(x):
    for b in range(x.shape[0]):
        for j in range(x.shape[1]):
            if not math.isfinite(x[b, j]):
                return False
    return True


@nb.njit(cache=CACHE)
def tile_rows(n_tilings, n, lows, highs, scale, offsets, s, out):
    """``out[b] = `` the active features of state ``s[b]`` (float64 ``[B, d]``, int64 ``out`` ``[B, n_tilings]``);
    0, or :data:`HAS_NAN` (nothing written)."""
    if _has_nan(s):
        return HAS_NAN
    tiles = TileParams(n_tilings, n, lows, highs, scale, offsets)
    for b in range(s.shape[0]):
        tile_features(tiles, s[b], out[b])
    return 0


@nb.njit(cache=CACHE)
def epsilon_greedy_rows(q, draws, epsilon, action, greedy):
    """Per row ``b``: ``action[b]`` epsilon-greedy on ``q[b]`` (float64 ``[B, A]``) from ``draws[b]``
    (``[B, N_DRAWS]``), ``greedy[b] = q[b, action[b]] == max q[b]``; 0, or :data:`HAS_NAN` (nothing written)."""
    if _has_nan(q):
        return HAS_NAN
    for b in range(q.shape[0]):
        a = epsilon_greedy(q[b], epsilon, draws[b, U_EXPLORE], draws[b, U_ACTION], draws[b, U_TIE])
        action[b] = a
        greedy[b] = q[b, a] == max_value(q[b])
    return 0


@nb.njit(cache=CACHE)
def env_rows(env, p, n_actions, state, action, next_state, reward, terminated):
    """Per row ``b``: ``next_state[b]`` = ``state[b]`` (float64 ``[B, d]``) stepped by ``action[b]`` (in
    ``[0, n_actions)``) under the fused engine's physics of ``env`` (constants ``p``,
    :func:`~pts_torchrl.kernels.physics.env_params`), with its reward and termination; 0, :data:`OUT_OF_RANGE` or
    :data:`NOT_FINITE` (nothing written)."""
    for b in range(action.shape[0]):
        if not 0 <= action[b] < n_actions:
            return OUT_OF_RANGE
    if not _all_finite(state):
        return NOT_FINITE
    for b in range(action.shape[0]):
        for j in range(state.shape[1]):
            next_state[b, j] = state[b, j]
        r, done = env_step(env, next_state[b], action[b], p)
        reward[b] = r
        terminated[b] = done
    return 0
