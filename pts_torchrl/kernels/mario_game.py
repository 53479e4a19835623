"""The Mario game as the fused loop sees it: level and state arrays, one-row views, the tick, the state index.

Numba-side twins of :mod:`pts_torchrl.envs.mario`: :func:`state_index` is
:func:`~pts_torchrl.envs.mario.abstraction.mario_state_index` of the observation, tested equal to the torch
one; the tick is :mod:`pts_torchrl.kernels.mario_tick`'s kernel on one copy. The env kernel built on them:
:mod:`pts_torchrl.kernels.mario_env`.
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from pts_torchrl.facts.mario import ACTION_KEYS, CELL_PX, FIRE, N_ENEMY_CELLS, NONE_CELL, RADIUS, SIDE, MarioParams
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels._numba_cache import CACHE
from pts_torchrl.kernels.mario_tick import N_CLEARS, tick_constants, tick_into


class MarioLevelArrays(NamedTuple):
    """A level and the game's constants as the physics kernel takes them (all numba-passable)."""

    kind3: np.ndarray
    cellmap: np.ndarray
    solid: np.ndarray
    collect: np.ndarray
    cell_value: np.ndarray
    cell_is_item: np.ndarray
    item_cell: np.ndarray
    enemy_h: np.ndarray
    w: int
    h: int
    n_cells: int
    exit_x: np.float32
    c: np.ndarray  # float32 constants of mario_tick.tick_constants
    ic: np.ndarray  # int64 constants
    keys: np.ndarray  # [12, 4] bool: left, right, jump, speed


class MarioArrays(NamedTuple):
    """The fields of a :class:`~pts_torchrl.envs.mario.physics.MarioState` as numpy arrays (same order)."""

    x: np.ndarray
    y: np.ndarray
    xa: np.ndarray
    ya: np.ndarray
    facing: np.ndarray
    alive: np.ndarray
    awake: np.ndarray
    on_ground: np.ndarray
    mode: np.ndarray
    jump_time: np.ndarray
    invulnerable: np.ndarray
    may_jump: np.ndarray
    can_shoot: np.ndarray
    tick: np.ndarray
    points: np.ndarray
    cells: np.ndarray


def level_arrays(level, params: MarioParams) -> MarioLevelArrays:
    """The numpy arrays of a level for the fused kernel."""
    c, ic = tick_constants(params)
    return MarioLevelArrays(level.kind3.numpy(), level.cell.numpy(), level.solid.numpy(), level.collect.numpy(),
                            level.cell_value.numpy(), level.cell_is_item.numpy(), level.item_cell.numpy(),
                            level.enemy_height.numpy(), int(level.width), int(level.height), int(level.n_cells),
                            np.float32(level.exit_x), c, ic, np.array(ACTION_KEYS, dtype=np.bool_))


def mario_arrays(state) -> MarioArrays:
    """Contiguous numpy copies of a CPU :class:`~pts_torchrl.envs.mario.physics.MarioState` (any tuple of its
    fields that convert with ``.numpy()``)."""
    return MarioArrays(*(np.ascontiguousarray(t.numpy()).copy() for t in state))


@leaf
def state_index(x, y, alive, awake, facing, on_ground, may_jump, can_shoot, mode, max_fireballs):
    """Tabular state of row 0 of one copy's arrays: ``mario_state_index(**mario_observe(state))``, exactly.

    The closest live awake enemy by float32 squared distance (the first on ties, as ``argmin``); its
    offset in 13 px cells truncated toward zero; "none" when it lies outside [-10, 10]^2 or there is none.
    """
    n = x.shape[1]
    f0 = n - max_fireballs
    mx = x[0, 0]
    my = y[0, 0]
    best_j = -1
    best = np.float32(0.0)
    for j in range(1, f0):
        if alive[0, j] and awake[0, j]:
            dx = x[0, j] - mx
            dy = y[0, j] - my
            d = dx * dx + dy * dy
            if best_j < 0 or d < best:
                best = d
                best_j = j
    enemy = NONE_CELL
    if best_j >= 0:
        cx = int((x[0, best_j] - mx) / np.float32(CELL_PX))  # truncation, inline (math.trunc of a float32 calls
        cy = int((y[0, best_j] - my) / np.float32(CELL_PX))  # numba's helper library)
        if abs(cx) <= RADIUS and abs(cy) <= RADIUS:
            enemy = SIDE * (cx + RADIUS) + (cy + RADIUS)
    n_fire = 0
    for k in range(f0, n):
        if alive[0, k]:
            n_fire += 1
    shoot = can_shoot[0] and mode[0] == FIRE and n_fire < max_fireballs
    flags = 8 * int(may_jump[0]) + 4 * int(on_ground[0, 0]) + 2 * int(facing[0, 0] > 0) + int(shoot)
    return N_ENEMY_CELLS * flags + enemy


class TickScratch(NamedTuple):
    """The tick's per-body scratch (:func:`~pts_torchrl.kernels.mario_tick.tick_into`), allocated once per
    trial."""

    on_ground: np.ndarray  # [n] bool
    active: np.ndarray
    alive: np.ndarray
    burned: np.ndarray
    used: np.ndarray
    clears: np.ndarray  # [N_CLEARS] int64


@nb.njit(cache=CACHE)
def tick_scratch(n_bodies):
    return TickScratch(np.empty(n_bodies, np.bool_), np.empty(n_bodies, np.bool_), np.empty(n_bodies, np.bool_),
                       np.empty(n_bodies, np.bool_), np.empty(n_bodies, np.bool_), np.empty(N_CLEARS, np.int64))


@leaf
def _index_of(ms, max_fb):
    return state_index(ms.x, ms.y, ms.alive, ms.awake, ms.facing, ms.on_ground, ms.may_jump, ms.can_shoot, ms.mode,
                       max_fb)


@nb.njit(cache=CACHE)
def _row(ms, b):
    """One-row views ``[b:b+1]`` of every state array."""
    return MarioArrays(ms.x[b:b + 1], ms.y[b:b + 1], ms.xa[b:b + 1], ms.ya[b:b + 1], ms.facing[b:b + 1],
                       ms.alive[b:b + 1], ms.awake[b:b + 1], ms.on_ground[b:b + 1], ms.mode[b:b + 1],
                       ms.jump_time[b:b + 1], ms.invulnerable[b:b + 1], ms.may_jump[b:b + 1], ms.can_shoot[b:b + 1],
                       ms.tick[b:b + 1], ms.points[b:b + 1], ms.cells[b:b + 1])


@leaf
def _copy_row(dst, src):
    """Row 0 of the 2-D ``dst`` set to row 0 of ``src``, element by element (no view: callable without NRT)."""
    for j in range(dst.shape[1]):
        dst[0, j] = src[0, j]


@leaf
def _reset(row, ini):
    """Row 0 of ``row`` set to row 0 of ``ini`` (the level's start)."""
    _copy_row(row.x, ini.x)
    _copy_row(row.y, ini.y)
    _copy_row(row.xa, ini.xa)
    _copy_row(row.ya, ini.ya)
    _copy_row(row.facing, ini.facing)
    _copy_row(row.alive, ini.alive)
    _copy_row(row.awake, ini.awake)
    _copy_row(row.on_ground, ini.on_ground)
    row.mode[0] = ini.mode[0]
    row.jump_time[0] = ini.jump_time[0]
    row.invulnerable[0] = ini.invulnerable[0]
    row.may_jump[0] = ini.may_jump[0]
    row.can_shoot[0] = ini.can_shoot[0]
    row.tick[0] = ini.tick[0]
    row.points[0] = ini.points[0]
    _copy_row(row.cells, ini.cells)


@leaf
def _tick(lv, row, act1, rew1, term1, sc):
    tick_into(lv.kind3, lv.cellmap, lv.solid, lv.collect, lv.cell_value, lv.cell_is_item, lv.item_cell, lv.enemy_h,
              lv.w, lv.h, lv.n_cells, lv.exit_x, lv.c, lv.ic, lv.keys, act1, row.x, row.y, row.xa, row.ya, row.facing,
              row.alive, row.awake, row.on_ground, row.mode, row.jump_time, row.invulnerable, row.may_jump,
              row.can_shoot, row.tick, row.points, row.cells, rew1, term1, sc.on_ground, sc.active, sc.alive,
              sc.burned, sc.used, sc.clears)

