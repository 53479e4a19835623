"""The Mario game tick as one numba kernel over copies: the fast path, equal to the torch step.

:func:`tick_kernel` runs exactly the tick of :func:`~pts_torchrl.envs.mario.physics.mario_step` (same order,
float32 arithmetic, same tie rules) as a compiled loop over copies and bodies on the state's numpy arrays;
:func:`tick_into` is the same tick on caller-allocated scratch, for the fused loop. The torch-side wrapper is
:func:`~pts_torchrl.envs.mario.physics_numba.mario_step_inplace`; the tests compare it with the torch step tick
by tick.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from pts_torchrl.facts.mario import BRICK, FIRE, ITEM_FLOWER, ITEM_MUSHROOM, LARGE, QPOWER, SMALL, TILE, MarioParams
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels._numba_cache import CACHE

_F32_FIELDS = (
    "walk_accel", "run_accel", "inertia", "min_speed", "jump_speed", "gravity", "air_damping", "max_fall_speed",
    "half_width", "small_height", "large_height", "enemy_speed", "enemy_gravity", "wake_distance", "stomp_reach",
    "fireball_speed", "fireball_start_ya", "fireball_bounce", "fireball_gravity", "fireball_damping",
    "fireball_height", "fireball_spawn_dx", "fireball_spawn_dy", "fireball_range", "fireball_reach",
    "points_start", "points_stomp", "points_fire_kill", "points_hurt", "points_win", "points_death",
)
(WALK, RUN, INERTIA, MIN_SPEED, JUMP_SPEED, GRAVITY, DAMPING, MAX_FALL, HALF_W, SMALL_H, LARGE_H, E_SPEED,
 E_GRAVITY, WAKE, STOMP_REACH, F_SPEED, F_START_YA, F_BOUNCE, F_GRAVITY, F_DAMPING, F_HEIGHT, F_DX, F_DY,
 F_RANGE, F_REACH, P_START, P_STOMP, P_FIRE_KILL, P_HURT, P_WIN, P_DEATH, JUMP_YA, STOMP_YA) = range(33)


@functools.lru_cache(maxsize=16)
def tick_constants(params: MarioParams) -> tuple[np.ndarray, np.ndarray]:
    f = [getattr(params, k) for k in _F32_FIELDS]
    f += [params.jump_ticks * params.jump_speed, params.stomp_jump_ticks * params.jump_speed]
    i = [params.jump_ticks, params.stomp_jump_ticks, params.invulnerable_ticks, params.max_fireballs, params.time_limit]
    return np.asarray(f, dtype=np.float32), np.asarray(i, dtype=np.int64)


@numba.njit(cache=CACHE, inline="always")
def _floor(v):
    """``math.floor(v)`` of a float32 ``v`` (``|v| < 2**63``), computed inline: numba lowers ``math.floor`` of a
    float32 to a call of its helper library, a tenth of a Mario agent-step. Truncation, then one down where
    that rounded a negative non-integer up."""
    t = int(v)
    return t - 1 if np.float32(t) > v else t


@numba.njit(cache=CACHE, inline="always")
def _code(kind3, cellmap, cells, b, w, h, px, py):
    col = _floor(px / np.float32(TILE))
    col = min(max(col, -1), w) + 1
    row = _floor(py / np.float32(TILE))
    if row < 0 or row >= h:
        row = h
    flat = col * (h + 1) + row
    cid = cellmap[flat]
    return kind3[flat] + cells[b, cid], cid


N_CLEARS = 7
"""Cells one tick may clear: a bumped block plus Mario's six collection points."""


@numba.njit(cache=CACHE)
def tick_kernel(kind3, cellmap, solid, collect, cell_value, cell_is_item, item_cell, enemy_h, w, h, n_cells, exit_x,
            c, ic, keys, action, x, y, xa, ya, facing, alive, awake, on_ground, mode, jump_time, invul, may_jump,
            can_shoot, tick, points, cells, reward, terminated):
    """:func:`tick_into` with its scratch allocated here (one call steps every copy)."""
    n = x.shape[1]
    tick_into(kind3, cellmap, solid, collect, cell_value, cell_is_item, item_cell, enemy_h, w, h, n_cells, exit_x,
              c, ic, keys, action, x, y, xa, ya, facing, alive, awake, on_ground, mode, jump_time, invul, may_jump,
              can_shoot, tick, points, cells, reward, terminated, np.empty(n, np.bool_), np.empty(n, np.bool_),
              np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(N_CLEARS, np.int64))


@leaf
def tick_into(kind3, cellmap, solid, collect, cell_value, cell_is_item, item_cell, enemy_h, w, h, n_cells, exit_x,
              c, ic, keys, action, x, y, xa, ya, facing, alive, awake, on_ground, mode, jump_time, invul, may_jump,
              can_shoot, tick, points, cells, reward, terminated, bog, bact, blive, burned, used, clears):
    """The tick of every copy, in place; ``bog .. used`` (``[n]`` bool: on ground, active, alive, burned, fireball
    used) and ``clears`` (``[N_CLEARS]`` int64) are scratch the caller allocates once (allocation-free, NRT-free)."""
    n = x.shape[1]
    f0 = n - ic[3]
    one = np.float32(1.0)
    tile = np.float32(TILE)
    death_y = np.float32(h * TILE + TILE)
    for b in range(x.shape[0]):
        a = action[b]
        left, right, jump, speed = keys[a, 0], keys[a, 1], keys[a, 2], keys[a, 3]
        mx0, my0 = x[b, 0], y[b, 0]
        inv = max(invul[b] - 1, 0)
        wog = on_ground[b, 0]
        start = jump and wog and may_jump[b]
        cont = jump and not start and jump_time[b] > 0
        jt0 = jump_time[b]
        jt = ic[0] if start else (jt0 - 1 if cont else (jt0 if jump else 0))
        mya = c[JUMP_YA] if start else (np.float32(jt0) * c[JUMP_SPEED] if cont else ya[b, 0])
        accel = c[RUN] if speed else c[WALK]
        mxa = xa[b, 0] + (np.float32(right) - np.float32(left)) * accel
        if abs(mxa) < c[MIN_SPEED]:
            mxa = np.float32(0.0)
        mfacing = -one if left else (one if right else facing[b, 0])
        n_fire = 0
        slot = -1
        for k in range(f0, n):
            if alive[b, k]:
                n_fire += 1
            elif slot < 0:
                slot = k
        shoot = speed and can_shoot[b] and mode[b] == FIRE and n_fire < ic[3]
        m_h = c[SMALL_H] if mode[b] == SMALL else c[LARGE_H]
        bump_code, bump_cid, bumped = 0, n_cells, False
        for i in range(n):
            awake[b, i] = awake[b, i] or (alive[b, i] and (x[b, i] - mx0) < c[WAKE])
            act = alive[b, i] and awake[b, i]
            if not act and i > 0 and (i < f0 or not alive[b, i]):
                # an enemy asleep or dead, or a spent fireball: it does not move and its collisions are never
                # read (they reach blive only through a live fireball's blocked_x), so only blive is written
                bog[i], bact[i] = False, False
                blive[i] = alive[b, i] and not (y[b, i] > death_y)
                continue
            if i == 0:
                hh, vx, vy = m_h, mxa, mya
            elif i < f0:
                hh, vx, vy = enemy_h[i - 1], facing[b, i] * c[E_SPEED], ya[b, i]
            else:
                hh, vx, vy = c[F_HEIGHT], facing[b, i] * c[F_SPEED], ya[b, i]
            vy = min(vy, c[MAX_FALL])
            x_old, y_old = x[b, i], y[b, i]
            nx = x_old + vx
            edge = nx + np.float32(np.sign(vx)) * c[HALF_W]
            blocked_x = False
            if vx != 0:
                for py in (y_old, y_old - hh / np.float32(2.0), y_old - hh):
                    if solid[_code(kind3, cellmap, cells, b, w, h, edge, py)[0]]:
                        blocked_x = True
            if blocked_x:
                col = np.float32(_floor(edge / tile))
                nx = col * tile - c[HALF_W] - one if vx > 0 else (col + one) * tile + c[HALF_W]
                vx = np.float32(0.0)
            ny = y_old + vy
            up = vy < 0
            edge_y = ny - hh if up else ny + one
            code_l, cid_l = _code(kind3, cellmap, cells, b, w, h, nx - c[HALF_W], edge_y)
            code_r, cid_r = _code(kind3, cellmap, cells, b, w, h, nx + c[HALF_W], edge_y)
            sl, sr = solid[code_l], solid[code_r]
            blocked_y = sl or sr
            if blocked_y:
                row = np.float32(_floor(edge_y / tile))
                ny = (row + one) * tile + hh if up else row * tile - one
                vy = np.float32(0.0)
            if i == 0:
                bumped = blocked_y and up
                bump_code, bump_cid = (code_l, cid_l) if sl else (code_r, cid_r)
            og = blocked_y and not up and act
            if act:
                x[b, i], y[b, i] = nx, ny
                if i >= f0 and og:
                    vy = c[F_BOUNCE]
                if i == 0:
                    damp, grav = c[DAMPING], c[GRAVITY]
                elif i < f0:
                    damp, grav = c[DAMPING], c[E_GRAVITY]
                    if blocked_x:
                        facing[b, i] = -facing[b, i]
                else:
                    damp, grav = c[F_DAMPING], c[F_GRAVITY]
                ya[b, i] = vy * damp + (np.float32(0.0) if og else grav)
                xa[b, i] = vx * c[INERTIA]
            bog[i], bact[i] = og, act
            fell = y[b, i] > death_y
            blive[i] = alive[b, i] and not fell and not (i >= f0 and blocked_x)
        mx, my = x[b, 0], y[b, 0]
        m_fell = not blive[0]
        for k in range(f0, n):
            if abs(x[b, k] - mx) > c[F_RANGE]:
                blive[k] = False
        # head bump and collection read the cells of the tick's start
        kind = bump_code // 3
        opened = (bumped and bump_cid != n_cells and bump_code % 3 == 1 and solid[bump_code]
                  and (kind != BRICK or mode[b] != SMALL))
        clear_n = 0
        if opened:
            clears[0] = bump_cid
            clear_n = 1
        for j in range(3):
            py = my if j == 0 else (my - m_h / np.float32(2.0) if j == 1 else my - m_h)
            for px in (mx - c[HALF_W], mx + c[HALF_W]):
                code, cid = _code(kind3, cellmap, cells, b, w, h, px, py)
                if collect[code]:
                    clears[clear_n] = cid
                    clear_n += 1
        tile_points = np.float32(0.0)
        got_mushroom, got_flower = False, False
        for j in range(clear_n):
            cid = clears[j]
            old = cells[b, cid]
            if old != 0:
                tile_points += cell_value[cid * 3 + old]
                if cell_is_item[cid]:
                    got_mushroom |= old == ITEM_MUSHROOM
                    got_flower |= old == ITEM_FLOWER
                cells[b, cid] = 0
        if opened and kind == QPOWER:
            cells[b, item_cell[bump_cid]] = ITEM_MUSHROOM if mode[b] == SMALL else ITEM_FLOWER
        m = mode[b]
        if got_mushroom:
            m = max(m, LARGE)
        if got_flower:
            m = FIRE
        # fireballs burn enemies; Mario stomps or is hurt
        for k in range(f0, n):
            used[k] = False
        n_burned = 0
        for j in range(1, f0):
            burned[j] = False
            if blive[j] and bact[j]:
                for k in range(f0, n):
                    if blive[k]:
                        fdx = x[b, k] - x[b, j]
                        fdy = y[b, k] - y[b, j]
                        if abs(fdx) < c[F_REACH] and fdy > -enemy_h[j - 1] and fdy < c[F_HEIGHT]:
                            burned[j] = True
                            used[k] = True
                n_burned += burned[j]
        from_above = ya[b, 0] > 0 and (not bog[0] or not wog)
        n_stomp = 0
        touched = False
        for j in range(1, f0):
            if blive[j] and bact[j] and not burned[j]:
                dx = mx - x[b, j]
                dy = my - y[b, j]
                if abs(dx) < c[STOMP_REACH] and dy > -enemy_h[j - 1] and dy < m_h:
                    if from_above and dy <= 0:
                        n_stomp += 1
                        blive[j] = False
                    else:
                        touched = True
        won = mx > exit_x
        hurt = touched and n_stomp == 0 and inv == 0 and not won
        alive[b, 0] = blive[0]
        for j in range(1, n):
            alive[b, j] = blive[j] and not (burned[j] if j < f0 else used[j])
        if n_stomp > 0:
            jt = ic[1]
            ya[b, 0] = c[STOMP_YA]
            inv = 1
        elif hurt and m > SMALL:
            inv = ic[2]
        if bumped:
            jt = 0
        died = m_fell or (hurt and m == SMALL)
        demoted = hurt and m > SMALL
        if demoted:
            m -= 1
        t = tick[b] + 1
        timed_out = t >= ic[4] and not won and not died
        dead = died or timed_out
        r = (c[P_STOMP] * np.float32(n_stomp) + c[P_FIRE_KILL] * np.float32(n_burned) + tile_points
             + (c[P_HURT] if demoted else np.float32(0.0)) + (c[P_WIN] if won else np.float32(0.0))
             + (c[P_DEATH] if dead else np.float32(0.0)))
        first = c[P_START] if tick[b] == 0 else np.float32(0.0)
        reward[b] = r + first
        points[b] = points[b] + (r + first) - first
        terminated[b] = won or dead
        on_ground[b, 0] = bog[0] and n_stomp == 0
        for j in range(1, n):
            on_ground[b, j] = bog[j]
        facing[b, 0] = mfacing
        mode[b], jump_time[b], invul[b], tick[b] = m, jt, inv, t
        may_jump[b] = wog and not jump
        can_shoot[b] = not speed
        if shoot:
            x[b, slot] = mx0 + mfacing * c[F_DX]
            y[b, slot] = my0 + c[F_DY]
            xa[b, slot] = mfacing * c[F_SPEED]
            ya[b, slot] = c[F_START_YA]
            facing[b, slot] = mfacing
            alive[b, slot] = True
            on_ground[b, slot] = False
