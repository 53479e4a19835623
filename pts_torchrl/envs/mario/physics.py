"""The pure, batched game step: Mario, enemies and fireballs on tensors of shape [B, ...].

Every moving thing is a *body* in one set of ``[B, N]`` arrays: body 0 is Mario, bodies
``1 .. E`` the level's enemies, the last ``max_fireballs`` Mario's fireballs. Dead or sleeping
bodies keep their slot (fixed sizes, ``alive``/``awake`` masks), so the step has no Python branch
on tensor values and no loop over copies. Tile collisions follow the original game: a body moves
horizontally, then vertically; a move is blocked when a probe point on the leading edge lies in a
solid tile, and the body snaps to the tile's edge.

Order of one tick (the original's): Mario's keys (jump, walk/run, shoot), all bodies move, Mario's
head bumps a block, Mario collects coins and items, fireballs hit enemies, Mario stomps or touches
enemies, then win, death and time-out are scored.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from pts_torchrl.envs.mario.level import BRICK, ITEM_FLOWER, ITEM_MUSHROOM, QPOWER, TILE, LevelTensors
from pts_torchrl.facts import mario as _facts
from pts_torchrl.facts.mario import FIRE, LARGE, N_ACTIONS, NO_ENEMY, SMALL, MarioParams  # noqa: F401

ACTION_KEYS = torch.tensor(_facts.ACTION_KEYS, dtype=torch.bool)
"""``[12, 4]`` bool: the keys (left, right, jump, speed) of each action (``facts/mario.py``)."""


class MarioState(NamedTuple):
    """The full state of B copies of the game (all tensors on one device).

    ``x, y`` are bottom centres in pixels (y down); ``xa, ya`` pixel velocities; ``facing`` +-1.
    ``cells`` holds each copy's changeable tiles (see :mod:`~pts_torchrl.envs.mario.level`).
    ``points`` are the episode's points so far (``points_start`` at reset).
    """

    x: torch.Tensor  # [B, N] float32
    y: torch.Tensor
    xa: torch.Tensor
    ya: torch.Tensor
    facing: torch.Tensor
    alive: torch.Tensor  # [B, N] bool
    awake: torch.Tensor
    on_ground: torch.Tensor
    mode: torch.Tensor  # [B] int64 SMALL / LARGE / FIRE
    jump_time: torch.Tensor  # [B] int64
    invulnerable: torch.Tensor  # [B] int64 ticks left
    may_jump: torch.Tensor  # [B] bool
    can_shoot: torch.Tensor  # [B] bool: the speed key was released
    tick: torch.Tensor  # [B] int64
    points: torch.Tensor  # [B] float32
    cells: torch.Tensor  # [B, K+1] int64


class _Bodies(NamedTuple):
    """Per-body constants [N] of a level (derived from the number of enemy slots)."""

    speed: torch.Tensor  # |xa| of enemies and fireballs
    damping: torch.Tensor
    gravity: torch.Tensor
    is_fireball: torch.Tensor
    is_enemy: torch.Tensor


def _bodies(level: LevelTensors, params: MarioParams) -> _Bodies:
    e, f = level.enemy_x.shape[0], params.max_fireballs
    dev = level.enemy_x.device

    def vec(mario: float, enemy: float, fireball: float) -> torch.Tensor:
        return torch.tensor([mario] + [enemy] * e + [fireball] * f, dtype=torch.float32, device=dev)

    kind = torch.tensor([0] + [1] * e + [2] * f, device=dev)
    return _Bodies(
        speed=vec(0.0, params.enemy_speed, params.fireball_speed),
        damping=vec(params.air_damping, params.air_damping, params.fireball_damping),
        gravity=vec(params.gravity, params.enemy_gravity, params.fireball_gravity),
        is_fireball=kind == 2,
        is_enemy=kind == 1,
    )


def mario_initial_state(level: LevelTensors, params: MarioParams, batch: int) -> MarioState:
    """B copies at the level's start: Mario in fire mode standing at the start, enemies asleep."""
    dev = level.enemy_x.device
    e, f = level.enemy_x.shape[0], params.max_fireballs
    zero_f = torch.zeros(f, device=dev)

    def row(mario: float, enemies: torch.Tensor, fire: torch.Tensor) -> torch.Tensor:
        one = torch.tensor([mario], dtype=enemies.dtype, device=dev)
        return torch.cat([one, enemies, fire.to(enemies.dtype)]).expand(batch, -1).clone()

    no_b = torch.zeros(batch, dtype=torch.bool, device=dev)
    zero_i = torch.zeros(batch, dtype=torch.int64, device=dev)
    return MarioState(
        x=row(level.start_x, level.enemy_x, zero_f),
        y=row(level.start_y, level.enemy_y, zero_f),
        xa=row(0.0, torch.zeros(e, device=dev), zero_f),
        ya=row(0.0, torch.zeros(e, device=dev), zero_f),
        facing=row(1.0, -torch.ones(e, device=dev), zero_f + 1),
        alive=row(True, level.enemy_alive, zero_f.bool()),
        awake=row(True, torch.zeros(e, dtype=torch.bool, device=dev), zero_f.bool() | True),
        on_ground=row(True, torch.zeros(e, dtype=torch.bool, device=dev), zero_f.bool()),
        mode=zero_i + FIRE,
        jump_time=zero_i.clone(),
        invulnerable=zero_i.clone(),
        may_jump=no_b.clone(),
        can_shoot=no_b.clone(),
        tick=zero_i.clone(),
        points=torch.full((batch,), params.points_start, device=dev),
        cells=level.cell_start.expand(batch, -1).clone(),
    )


def _lookup(level: LevelTensors, cells: torch.Tensor, px: torch.Tensor, py: torch.Tensor):
    """Tile at pixel points [B, P]: (3 * kind + state, cell index)."""
    col = torch.floor(px / TILE).long().clamp(-1, level.width) + 1
    row = torch.floor(py / TILE).long()
    row = torch.where((row < 0) | (row >= level.height), level.height, row)
    flat = col * (level.height + 1) + row
    cid = level.cell[flat]
    code = level.kind3[flat] + cells.gather(1, cid)
    return code, cid


def _move_x(level, cells, x, y, xa, height, half_w):
    """Horizontal move of all bodies; probes at the leading edge at feet, middle and head."""
    nx = x + xa
    edge = nx + torch.sign(xa) * half_w
    ex = edge.repeat(1, 3)
    ey = torch.cat([y, y - height / 2, y - height], 1)
    code, _ = _lookup(level, cells, ex, ey)
    n = x.shape[1]
    blocked = level.solid[code].view(-1, 3, n).any(1) & (xa != 0)
    tile_col = torch.floor(edge / TILE)
    snap = torch.where(xa > 0, tile_col * TILE - half_w - 1, (tile_col + 1) * TILE + half_w)
    return torch.where(blocked, snap, nx), torch.where(blocked, 0.0, xa), blocked


def _move_y(level, cells, x, y, ya, height, half_w):
    """Vertical move of all bodies; probes at the two corners of the head (up) or just below the feet.

    Probing one pixel below the feet also when ``ya == 0`` keeps a standing body on the ground
    (decision: the original leaves a decaying ``ya`` and re-detects the ground every tick).
    """
    ny = y + ya
    up = ya < 0
    edge = torch.where(up, ny - height, ny + 1)
    px = torch.cat([x - half_w, x + half_w], 1)
    py = edge.repeat(1, 2)
    code, cid = _lookup(level, cells, px, py)
    n = x.shape[1]
    solid = level.solid[code].view(-1, 2, n)
    blocked = solid.any(1)
    tile_row = torch.floor(edge / TILE)
    snap = torch.where(up, (tile_row + 1) * TILE + height, tile_row * TILE - 1)
    new_y = torch.where(blocked, snap, ny)
    # the block Mario's head bumps: the left corner's tile if solid, else the right corner's
    bump_left = solid[:, 0, 0]
    bump_code = torch.where(bump_left, code[:, 0], code[:, n])
    bump_cid = torch.where(bump_left, cid[:, 0], cid[:, n])
    return new_y, torch.where(blocked, 0.0, ya), blocked & ~up, blocked & up, bump_code, bump_cid


def mario_step(
    level: LevelTensors, state: MarioState, action: torch.Tensor, params: MarioParams
) -> tuple[MarioState, torch.Tensor, torch.Tensor]:
    """Advances every copy by one tick under ``action`` (int64 [B], the 12 actions).

    Returns ``(next_state, reward [B] float32, terminated [B] bool)``. The reward is the change of
    the episode's points this tick; on a copy's first tick it also carries ``points_start`` (-1),
    so an episode's return equals its total points. ``terminated`` is a win (x past the exit), a
    death (hurt while small, falling below the level) or the time-out (``tick`` reaches
    ``time_limit``, scored as a death). A terminated copy must be reset before it steps again.
    """
    p = params
    bodies = _bodies(level, p)
    keys = ACTION_KEYS.to(action.device)[action]
    left, right, jump, speed = keys.unbind(1)
    s = state
    e = level.enemy_x.shape[0]
    f0 = 1 + e
    mx0, my0 = s.x[:, 0], s.y[:, 0]
    invulnerable = (s.invulnerable - 1).clamp_min(0)
    was_on_ground = s.on_ground[:, 0]

    # Mario's keys: jump (held goes higher), walk / run, face, shoot
    start_jump = jump & was_on_ground & s.may_jump
    cont_jump = jump & ~start_jump & (s.jump_time > 0)
    jump_time = torch.where(start_jump, p.jump_ticks, torch.where(cont_jump, s.jump_time - 1, s.jump_time * jump))
    m_ya = torch.where(
        start_jump, p.jump_ticks * p.jump_speed, torch.where(cont_jump, s.jump_time * p.jump_speed, s.ya[:, 0])
    )
    accel = torch.where(speed, p.run_accel, p.walk_accel)
    m_xa = s.xa[:, 0] + (right.float() - left.float()) * accel
    m_xa = torch.where(m_xa.abs() < p.min_speed, 0.0, m_xa)
    m_facing = torch.where(left, -1.0, torch.where(right, 1.0, s.facing[:, 0]))
    fire_alive = s.alive[:, f0:]
    shoot = speed & s.can_shoot & (s.mode == FIRE) & (fire_alive.sum(1) < p.max_fireballs)
    first_free = torch.cumsum((~fire_alive).long(), 1) == 1
    spawn = shoot[:, None] & first_free & ~fire_alive
    may_jump = was_on_ground & ~jump
    can_shoot = ~speed

    # all bodies move: Mario with his velocities, enemies and fireballs at facing * speed
    awake = s.awake | (s.alive & ((s.x - mx0[:, None]) < p.wake_distance))
    active = s.alive & awake
    m_height = torch.where(s.mode == SMALL, p.small_height, p.large_height)
    height = torch.cat([m_height[:, None], level.enemy_height.expand(len(mx0), -1),
                        torch.full_like(s.x[:, f0:], p.fireball_height)], 1)
    facing = torch.cat([m_facing[:, None], s.facing[:, 1:]], 1)
    xa = torch.cat([m_xa[:, None], facing[:, 1:] * bodies.speed[1:]], 1)
    ya = torch.cat([m_ya[:, None], s.ya[:, 1:]], 1).clamp(max=p.max_fall_speed)
    x, xa, blocked_x = _move_x(level, s.cells, s.x, s.y, xa, height, p.half_width)
    y, ya, on_ground, bumped, bump_code, bump_cid = _move_y(level, s.cells, x, s.y, ya, height, p.half_width)
    x = torch.where(active, x, s.x)
    y = torch.where(active, y, s.y)
    on_ground = on_ground & active
    facing = torch.where(bodies.is_enemy & blocked_x & active, -facing, facing)
    ya = torch.where(bodies.is_fireball & on_ground, p.fireball_bounce, ya)
    ya = torch.where(active, ya * bodies.damping + (~on_ground) * bodies.gravity, s.ya)
    xa = torch.where(active, xa * p.inertia, s.xa)
    fell = y > (level.height * TILE + TILE)
    mx, my = x[:, 0], y[:, 0]
    fire_out = (x - mx[:, None]).abs() > p.fireball_range
    alive = s.alive & ~fell & ~(bodies.is_fireball & (blocked_x | fire_out))

    # head bump (bricks break when large, question blocks open) and collection of coins and items
    bump_state = bump_code % 3
    bump_kind = bump_code // 3
    hit_block = bumped[:, 0] & (bump_cid != level.n_cells) & (bump_state == 1) & level.solid[bump_code]
    opened = hit_block & ((bump_kind != BRICK) | (s.mode != SMALL))
    clear = [torch.where(opened, bump_cid, level.n_cells)[:, None]]
    cx = torch.stack([mx - p.half_width, mx + p.half_width], 1).repeat(1, 3)
    cy = torch.stack([my, my - m_height / 2, my - m_height], 1).repeat_interleave(2, 1)
    code, cid = _lookup(level, s.cells, cx, cy)
    clear.append(torch.where(level.collect[code], cid, level.n_cells))
    cells = s.cells.scatter(1, torch.cat(clear, 1), 0)
    item = torch.where(opened & (bump_kind == QPOWER), level.item_cell[bump_cid], level.n_cells)
    item_value = torch.where(s.mode == SMALL, ITEM_MUSHROOM, ITEM_FLOWER)
    cells = cells.scatter(1, item[:, None], item_value[:, None])
    cleared = (cells == 0) & (s.cells != 0)
    offset = torch.arange(s.cells.shape[1], device=cells.device) * 3
    tile_points = (level.cell_value[offset + s.cells] * cleared).sum(1)
    took = cleared & level.cell_is_item
    mode = torch.where((took & (s.cells == ITEM_MUSHROOM)).any(1), s.mode.clamp_min(LARGE), s.mode)
    mode = torch.where((took & (s.cells == ITEM_FLOWER)).any(1), FIRE, mode)

    # fireballs kill enemies they touch; Mario stomps enemies from above or gets hurt
    e_alive = alive[:, 1:f0] & active[:, 1:f0]
    ex, ey, eh = x[:, 1:f0], y[:, 1:f0], level.enemy_height
    f_alive = alive[:, f0:]
    fdx = x[:, None, f0:] - ex[:, :, None]
    fdy = y[:, None, f0:] - ey[:, :, None]
    burn = (e_alive[:, :, None] & f_alive[:, None, :] & (fdx.abs() < p.fireball_reach)
            & (fdy > -eh[None, :, None]) & (fdy < p.fireball_height))
    burned = burn.any(2)
    e_alive = e_alive & ~burned
    dx = mx[:, None] - ex
    dy = my[:, None] - ey
    touch = e_alive & (dx.abs() < p.stomp_reach) & (dy > -eh) & (dy < m_height[:, None])
    from_above = (ya[:, 0] > 0) & (~on_ground[:, 0] | ~was_on_ground)
    stomped = touch & from_above[:, None] & (dy <= 0)
    any_stomp = stomped.any(1)
    won = mx > level.exit_x
    hurt = (touch & ~stomped).any(1) & ~any_stomp & (invulnerable == 0) & ~won
    alive = torch.cat([alive[:, :1], alive[:, 1:f0] & ~burned & ~stomped, alive[:, f0:] & ~burn.any(1)], 1)

    jump_time = torch.where(any_stomp, p.stomp_jump_ticks, jump_time)
    m_ya = torch.where(any_stomp, p.stomp_jump_ticks * p.jump_speed, ya[:, 0])
    invulnerable = torch.where(any_stomp, 1, torch.where(hurt & (mode > SMALL), p.invulnerable_ticks, invulnerable))
    m_on_ground = on_ground[:, 0] & ~any_stomp
    jump_time = torch.where(bumped[:, 0], 0, jump_time)
    died = fell[:, 0] | (hurt & (mode == SMALL))
    demoted = hurt & (mode > SMALL)
    mode = mode - demoted.long()
    tick = s.tick + 1
    timed_out = (tick >= p.time_limit) & ~won & ~died
    dead = died | timed_out
    terminated = won | dead

    reward = (
        p.points_stomp * stomped.sum(1)
        + p.points_fire_kill * burned.sum(1)
        + tile_points
        + p.points_hurt * demoted
        + p.points_win * won
        + p.points_death * dead
    ).float()
    reward = reward + torch.where(s.tick == 0, p.points_start, 0.0)

    # new fireballs appear where Mario stood and move from the next tick on
    spawn_x = (mx0 + m_facing * p.fireball_spawn_dx)[:, None]
    spawn_y = (my0 + p.fireball_spawn_dy)[:, None]
    fb = slice(f0, None)
    xa_f = torch.where(spawn, m_facing[:, None] * p.fireball_speed, xa[:, fb])
    new = MarioState(
        x=torch.cat([x[:, :f0], torch.where(spawn, spawn_x, x[:, fb])], 1),
        y=torch.cat([y[:, :f0], torch.where(spawn, spawn_y, y[:, fb])], 1),
        xa=torch.cat([xa[:, :1], xa[:, 1:f0], xa_f], 1),
        ya=torch.cat([m_ya[:, None], ya[:, 1:f0], torch.where(spawn, p.fireball_start_ya, ya[:, fb])], 1),
        facing=torch.cat([facing[:, :f0], torch.where(spawn, m_facing[:, None], facing[:, fb])], 1),
        alive=torch.cat([alive[:, :f0], alive[:, fb] | spawn], 1),
        awake=awake,
        on_ground=torch.cat([m_on_ground[:, None], on_ground[:, 1:f0], on_ground[:, fb] & ~spawn], 1),
        mode=mode,
        jump_time=jump_time,
        invulnerable=invulnerable,
        may_jump=may_jump,
        can_shoot=can_shoot,
        tick=tick,
        points=s.points + reward - torch.where(s.tick == 0, p.points_start, 0.0),
        cells=cells,
    )
    return new, reward, terminated


def mario_observe(state: MarioState, params: MarioParams) -> dict[str, torch.Tensor]:
    """The raw facts the learner's abstraction reads, per copy.

    ``can_jump`` (jump released on the ground last tick), ``on_ground``, ``facing_right``,
    ``can_shoot`` (fire mode, speed key released, fewer than ``max_fireballs`` fireballs),
    ``enemy_offset`` ``[B, 2]`` float32 pixels (dx, dy) = closest live awake enemy minus Mario
    (bottom centres, y down; Euclidean distance), ``NO_ENEMY`` in both when there is none,
    ``mario_pos`` ``[B, 2]``, ``mode`` int64. The tensors never alias the state's (the numba step
    writes the state in place).
    """
    f0 = state.x.shape[1] - params.max_fireballs
    dx = state.x[:, 1:f0] - state.x[:, :1]
    dy = state.y[:, 1:f0] - state.y[:, :1]
    live = state.alive[:, 1:f0] & state.awake[:, 1:f0]
    dist = torch.where(live, dx * dx + dy * dy, float("inf"))
    closest = dist.argmin(1, keepdim=True)
    offset = torch.cat([dx.gather(1, closest), dy.gather(1, closest)], 1)
    offset = torch.where(live.any(1, keepdim=True), offset, NO_ENEMY)
    n_fire = state.alive[:, f0:].sum(1)
    return {
        "can_jump": state.may_jump.clone(),
        "on_ground": state.on_ground[:, 0].clone(),
        "facing_right": state.facing[:, 0] > 0,
        "can_shoot": state.can_shoot & (state.mode == FIRE) & (n_fire < params.max_fireballs),
        "enemy_offset": offset,
        "mario_pos": torch.stack([state.x[:, 0], state.y[:, 0]], 1),
        "mode": state.mode.clone(),
    }


def mario_reset(state: MarioState, initial: MarioState, mask: torch.Tensor) -> MarioState:
    """``state`` with the copies where ``mask`` [B] is True set back to ``initial``."""
    return MarioState(
        *(torch.where(mask.view(-1, *([1] * (cur.dim() - 1))), ini, cur) for cur, ini in zip(state, initial))
    )
