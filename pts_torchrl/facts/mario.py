"""The facts of the Mario-like platformer, close to Infinite Mario Bros / Mario AI benchmark 0.1.9: its
constants (:class:`MarioParams`), tile kinds, action keys and the state abstraction's sizes, torch-free.

Units are pixels and ticks (the benchmark runs 15 ticks per game second; one agent decision per
tick). Positions are a body's bottom centre, y grows downward, tiles are 16 px.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MarioParams:
    """Physics, sizes and points of the game; one frozen value shared by every copy.

    Movement (the original's per-tick order): horizontal speed ``xa`` grows by ``walk_accel``
    (``run_accel`` with the speed key) towards the pressed direction and is multiplied by
    ``inertia`` after the move; a jump from the ground sets ``ya = jump_ticks * jump_speed`` and,
    while the key stays held, ``ya = k * jump_speed`` for ``k = jump_ticks .. 1`` (held jump goes
    higher); otherwise ``ya <- ya * air_damping + gravity``. Speeds under ``min_speed`` stop.

    Example:
        >>> from pts_torchrl.facts.mario import MarioParams
        >>> MarioParams().points_win
        1024.0
        >>> MarioParams(time_limit=100).time_limit
        100
    """

    # Mario
    walk_accel: float = 0.6
    run_accel: float = 1.2
    inertia: float = 0.89
    min_speed: float = 0.5
    jump_speed: float = -1.9
    jump_ticks: int = 7
    stomp_jump_ticks: int = 8
    gravity: float = 3.0
    air_damping: float = 0.85
    max_fall_speed: float = 15.0  # decision: the original reaches 20 px/tick; 15 < 16 px keeps the one-probe collision exact
    half_width: float = 4.0
    small_height: float = 12.0
    large_height: float = 24.0
    invulnerable_ticks: int = 32
    # Enemies (goombas and green koopas: walk, turn at walls, walk off ledges)
    enemy_speed: float = 1.75
    enemy_gravity: float = 2.0
    goomba_height: float = 12.0
    koopa_height: float = 24.0
    wake_distance: float = 176.0  # an enemy starts moving when it is this close ahead of Mario (half a screen + a tile)
    stomp_reach: float = 12.0  # |dx| < 2 * half_width + 4 touches
    # Fireballs
    max_fireballs: int = 2
    fireball_speed: float = 8.0
    fireball_start_ya: float = 4.0
    fireball_bounce: float = -10.0
    fireball_gravity: float = 1.5
    fireball_damping: float = 0.95
    fireball_height: float = 8.0
    fireball_spawn_dx: float = 6.0
    fireball_spawn_dy: float = -20.0
    fireball_range: float = 224.0  # removed when this far from Mario (off screen + 64 px)
    fireball_reach: float = 16.0  # |dx| < 16 hits an enemy
    # Episode
    time_limit: int = 3000
    # Points (the benchmark's values); episode points start at points_start
    points_start: float = -1.0
    points_stomp: float = 10.0
    points_fire_kill: float = 0.0  # decision: the listed points name only stomps
    points_coin: float = 16.0
    points_mushroom: float = 58.0
    points_flower: float = 64.0
    points_hidden_block: float = 24.0
    points_win: float = 1024.0
    points_hurt: float = -42.0
    points_death: float = -512.0


# The level's tiles (``envs/mario/level.py``): 16 px; the kinds of a cell and of an enemy.
TILE = 16
EMPTY, GROUND, PIPE, COIN, BRICK, QCOIN, QPOWER, ITEM = range(8)
N_KINDS = 8
GOOMBA, KOOPA = 0, 1
# Cell states: COIN/BRICK 1 present, 0 gone; QCOIN/QPOWER 1 unopened, 0 used (still solid);
# ITEM 0 nothing, 1 mushroom, 2 fire flower.
ITEM_MUSHROOM, ITEM_FLOWER = 1, 2

# Keys of the 12 actions (left, right, jump, speed): 0 none, 1 L, 2 R, 3 J, 4 L+J, 5 R+J, 6 S, 7 L+S, 8 R+S,
# 9 J+S, 10 L+J+S, 11 R+J+S
ACTION_KEYS = ((0, 0, 0, 0), (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 0, 1, 0), (0, 1, 1, 0),
               (0, 0, 0, 1), (1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1), (1, 0, 1, 1), (0, 1, 1, 1))
N_ACTIONS = 12
SMALL, LARGE, FIRE = 0, 1, 2
NO_ENEMY = 10_000.0  # enemy_offset of a copy without a live, awake enemy

# The state abstraction (``envs/mario/abstraction.py``): enemies' cells of 13 px within 10 cells of Mario.
CELL_PX = 13
RADIUS = 10
SIDE = 2 * RADIUS + 1
NONE_CELL = SIDE * SIDE  # 441
N_ENEMY_CELLS = NONE_CELL + 1  # 442
N_STATES = 16 * N_ENEMY_CELLS  # 7072
