"""Mario levels: the ASCII tile format, the seeded generator, and the level as torch tensors.

A level is a grid of ``height`` rows by ``width`` columns of 16 px tiles (row 0 at the top).
Tiles that can change during an episode (coins, bricks, question blocks and the cell above a
power-up block where its item appears) are *cells*: each copy of the game keeps one small integer
per cell, so the shared level never changes and a copy's changes are a ``[B, K]`` tensor.

ASCII characters: ``.`` empty, ``#`` ground, ``P`` pipe, ``C`` coin, ``B`` brick, ``?`` question
block with a coin, ``M`` question block with a power-up (mushroom when Mario is small, else fire
flower), ``g`` goomba, ``k`` koopa (standing in that cell), ``S`` Mario's start, ``E`` the exit
column (reaching its left edge wins). Letters other than terrain are empty space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
import torch

from pts_torchrl.facts.mario import (  # noqa: F401  (the tile kinds, re-exported with the level)
    BRICK, COIN, EMPTY, GOOMBA, GROUND, ITEM, ITEM_FLOWER, ITEM_MUSHROOM, KOOPA, N_KINDS, PIPE, QCOIN, QPOWER, TILE,
)

_CHAR_KIND = {".": EMPTY, "#": GROUND, "P": PIPE, "C": COIN, "B": BRICK, "?": QCOIN, "M": QPOWER}
_CHAR_ENEMY = {"g": GOOMBA, "k": KOOPA}
_CELL_START = {COIN: 1, BRICK: 1, QCOIN: 1, QPOWER: 1, ITEM: 0}


@dataclass(frozen=True, eq=False)
class MarioLevel:
    """One level: static tile kinds, the changeable cells, the enemies' start, start and exit.

    Example:
        >>> from pts_torchrl.envs.mario.level import MarioLevel
        >>> lvl = MarioLevel.from_ascii(["......", "S.C.gE", "######"])
        >>> lvl.width, lvl.height, lvl.n_cells, lvl.n_enemies, lvl.exit_col
        (6, 3, 1, 1, 5)
    """

    kinds: np.ndarray  # [W, H] int8 tile kind per column, row
    cell_index: np.ndarray  # [W, H] int64, -1 for tiles that never change
    cell_kind: np.ndarray  # [K] int8
    item_cell: np.ndarray  # [K] int64: for a QPOWER cell the ITEM cell above it, else -1
    enemy_x: np.ndarray  # [E] float32 bottom centre
    enemy_y: np.ndarray  # [E] float32
    enemy_kind: np.ndarray  # [E] int8 GOOMBA / KOOPA
    start_x: float
    start_y: float
    exit_col: int

    @property
    def width(self) -> int:
        return int(self.kinds.shape[0])

    @property
    def height(self) -> int:
        return int(self.kinds.shape[1])

    @property
    def n_cells(self) -> int:
        return int(self.cell_kind.shape[0])

    @property
    def n_enemies(self) -> int:
        return int(self.enemy_kind.shape[0])

    @classmethod
    def from_ascii(cls, rows: Sequence[str]) -> MarioLevel:
        """Builds a level from equal-length strings, top row first (see the module docstring)."""
        grid = np.array([list(r) for r in rows])
        if grid.ndim != 2:
            raise ValueError("rows must have equal length")
        height, width = grid.shape
        kinds = np.zeros((width, height), dtype=np.int8)
        for ch, kind in _CHAR_KIND.items():
            kinds[(grid == ch).T] = kind
        # the cell above each power-up block is where its item appears
        power = np.argwhere(kinds == QPOWER)
        for col, row in power:
            if row == 0 or kinds[col, row - 1] != EMPTY:
                raise ValueError(f"the tile above the power-up block at ({col}, {row}) must be empty")
            kinds[col, row - 1] = ITEM
        changeable = np.isin(kinds, list(_CELL_START))
        cell_index = np.full((width, height), -1, dtype=np.int64)
        cols, rws = np.nonzero(changeable)
        cell_index[cols, rws] = np.arange(cols.size)
        cell_kind = kinds[cols, rws].astype(np.int8)
        item_cell = np.full(cols.size, -1, dtype=np.int64)
        for col, row in power:
            item_cell[cell_index[col, row]] = cell_index[col, row - 1]
        ey, ex = np.nonzero(np.isin(grid, list(_CHAR_ENEMY)))
        order = np.lexsort((ey, ex))
        ex, ey = ex[order], ey[order]
        enemy_kind = np.array([_CHAR_ENEMY[grid[r, c]] for r, c in zip(ey, ex)], dtype=np.int8)
        starts = np.argwhere(grid == "S")
        srow, scol = (starts[0] if len(starts) else (height - 2, 2))
        exits = np.argwhere(grid == "E")
        exit_col = int(exits[0][1]) if len(exits) else width - 1
        return cls(
            kinds=kinds,
            cell_index=cell_index,
            cell_kind=cell_kind,
            item_cell=item_cell,
            enemy_x=(ex * TILE + TILE / 2).astype(np.float32),
            enemy_y=(ey * TILE + TILE - 1).astype(np.float32),
            enemy_kind=enemy_kind,
            start_x=float(scol * TILE + TILE / 2),
            start_y=float(srow * TILE + TILE - 1),
            exit_col=exit_col,
        )


def generate_ascii(
    level_seed: int = 0, difficulty: int = 0, length: int = 256, gaps: bool = False, enemies: bool = True
) -> list[str]:
    """The generated level as ASCII rows (15 rows), deterministic in its arguments.

    Terrain (ground, hills, pipes, gaps, bricks, question blocks, coins) is drawn from one random
    stream and the enemies from a second, so the terrain with and without enemies is identical.
    Zones after a flat 12-tile start: straight ground (with a row of blocks 4 tiles up and lines of
    coins), hills (a raised plateau 1-3 tiles high), pipes (2 wide, 2-3 tiles high, higher with
    difficulty), gaps (2-4 tiles, only with ``gaps``); the last 16 columns are flat and the exit is
    8 columns before the end. Every third block row holds a power-up block.
    """
    if length < 40:
        raise ValueError("length must be at least 40 tiles")
    height = 15
    terrain_ss, enemy_ss = np.random.SeedSequence([level_seed, difficulty, length, int(gaps)]).spawn(2)
    rng = np.random.default_rng(terrain_ss)
    grid = np.full((height, length), ".", dtype="<U1")
    flats: list[tuple[int, int, int]] = []  # (first col, end col, ground top row) where enemies may stand
    block_rows = 0

    def ground(c0: int, c1: int, top: int) -> None:
        grid[top:, c0:c1] = "#"

    def decorate(c0: int, c1: int, top: int) -> None:
        nonlocal block_rows
        if c1 - c0 >= 5 and rng.random() < 0.6:
            b0 = c0 + int(rng.integers(1, 3))
            b1 = min(c1 - 1, b0 + int(rng.integers(2, 6)))
            row = grid[top - 4, b0:b1]
            row[:] = np.where(rng.random(b1 - b0) < 0.3, "?", "B")
            if block_rows % 3 == 0:
                row[(b1 - b0) // 2] = "M"
            block_rows += 1
        if c1 - c0 >= 3 and rng.random() < 0.5:
            k0 = c0 + int(rng.integers(0, 2))
            k1 = min(c1, k0 + int(rng.integers(2, 6)))
            grid[top - int(rng.integers(2, 4)), k0:k1] = "C"

    top = height - 2
    ground(0, 12, top)
    col = 12
    kinds = ["straight", "hill", "pipes", "gap"]
    probs = np.array([0.4, 0.25, 0.2, 0.15 if gaps else 0.0])
    probs = probs / probs.sum()
    end = length - 16
    while col < end:
        zone = kinds[int(rng.choice(4, p=probs))]
        if zone == "straight":
            c1 = min(end, col + int(rng.integers(6, 15)))
            top = int(np.clip(top + rng.integers(-1, 2), 10, 13))
            ground(col, c1, top)
            decorate(col, c1, top)
            flats.append((col, c1, top))
        elif zone == "hill":
            plateau = int(rng.integers(4, 11))
            rise = int(rng.integers(1, 4))
            c1 = min(end, col + plateau + 4)
            ground(col, c1, top)
            ground(col + 2, c1 - 2, top - rise)
            decorate(col + 2, c1 - 2, top - rise)
            flats.append((col + 2, c1 - 2, top - rise))
        elif zone == "pipes":
            c1 = min(end, col + int(rng.integers(8, 15)))
            ground(col, c1, top)
            pos = col + 2
            while pos + 2 <= c1 - 2:
                grid[top - int(rng.integers(2, 4 + min(difficulty, 1))) : top, pos : pos + 2] = "P"
                flats.append((pos + 2, min(c1, pos + 5), top))
                pos += int(rng.integers(5, 8))
        else:
            width = int(rng.integers(2, 5))
            c1 = min(end, col + width + 4)
            ground(col, col + 2, top)
            ground(c1 - 2, c1, top)
        col = c1
    ground(col, length, height - 2)
    grid[height - 2 - 1, 2] = "S"
    grid[0, length - 8] = "E"
    if enemies:
        erng = np.random.default_rng(enemy_ss)
        for c0, c1, row_top in flats:
            for _ in range(int(erng.integers(0, 2 + difficulty))):
                c = int(erng.integers(c0, max(c0 + 1, c1)))
                kind = "g" if erng.random() < 0.6 else "k"
                if c < c1 and grid[row_top - 1, c] == ".":
                    grid[row_top - 1, c] = kind
    return ["".join(r) for r in grid]


def generate_level(
    level_seed: int = 0, difficulty: int = 0, length: int = 256, gaps: bool = False, enemies: bool = True
) -> MarioLevel:
    """The seeded level of :func:`generate_ascii` as a :class:`MarioLevel`.

    Example:
        >>> from pts_torchrl.envs.mario.level import generate_level
        >>> a, b = generate_level(0, enemies=True), generate_level(0, enemies=False)
        >>> bool((a.kinds == b.kinds).all()), b.n_enemies, a.n_enemies > 0
        (True, 0, True)
    """
    return MarioLevel.from_ascii(generate_ascii(level_seed, difficulty, length, gaps, enemies))


def _kind_state_table(pred) -> torch.Tensor:
    return torch.tensor([bool(pred(k, s)) for k in range(N_KINDS) for s in range(3)])


SOLID_TABLE = _kind_state_table(
    lambda k, s: k in (GROUND, PIPE, QCOIN, QPOWER) or (k == BRICK and s == 1)
)
COLLECT_TABLE = _kind_state_table(lambda k, s: (k == COIN and s == 1) or (k == ITEM and s > 0))


class LevelTensors(NamedTuple):
    """A :class:`MarioLevel` as flat torch tensors for the batched step (built once).

    The tile grid is padded: columns -1 and ``width`` are solid walls, and an extra empty row
    ``height`` stands for everything above and below the level. Lookups use the flat index
    ``(col + 1) * (height + 1) + row``. Cell ``K`` is a dummy that absorbs writes of no-ops.
    """

    kind3: torch.Tensor  # [(W+2)*(H+1)] int64: 3 * kind
    cell: torch.Tensor  # [(W+2)*(H+1)] int64 cell index, K for static tiles
    solid: torch.Tensor  # [24] bool, index 3 * kind + state
    collect: torch.Tensor  # [24] bool
    cell_start: torch.Tensor  # [K+1] int64
    cell_value: torch.Tensor  # [(K+1)*3] float32: points when the cell in that state is cleared
    cell_is_item: torch.Tensor  # [K+1] bool
    item_cell: torch.Tensor  # [K+1] int64, K when none
    enemy_x: torch.Tensor  # [E'] float32, E' = max(E, 1)
    enemy_y: torch.Tensor
    enemy_height: torch.Tensor
    enemy_alive: torch.Tensor  # [E'] bool (False for the filler slot of an enemy-free level)
    width: int
    height: int
    n_cells: int
    start_x: float
    start_y: float
    exit_x: float


def level_tensors(level: MarioLevel, params, device: torch.device | str = "cpu") -> LevelTensors:
    """Flattens ``level`` for :func:`~pts_torchrl.envs.mario.physics.mario_step`."""
    w, h, k = level.width, level.height, level.n_cells
    kinds = np.full((w + 2, h + 1), GROUND, dtype=np.int64)
    kinds[1:-1, :h] = level.kinds
    kinds[1:-1, h] = EMPTY
    cells = np.full((w + 2, h + 1), k, dtype=np.int64)
    cells[1:-1, :h] = np.where(level.cell_index >= 0, level.cell_index, k)
    start = np.array([_CELL_START[int(c)] for c in level.cell_kind] + [0], dtype=np.int64)
    value = np.zeros((k + 1, 3), dtype=np.float32)
    ck = np.append(level.cell_kind, EMPTY)
    value[ck == COIN, 1] = params.points_coin
    value[ck == QCOIN, 1] = params.points_hidden_block + params.points_coin
    value[ck == QPOWER, 1] = params.points_hidden_block
    value[ck == ITEM, ITEM_MUSHROOM] = params.points_mushroom
    value[ck == ITEM, ITEM_FLOWER] = params.points_flower
    item = np.append(np.where(level.item_cell >= 0, level.item_cell, k), k)
    n_e = max(level.n_enemies, 1)
    ex = np.zeros(n_e, np.float32)
    ey = np.zeros(n_e, np.float32)
    eh = np.full(n_e, params.goomba_height, np.float32)
    alive = np.zeros(n_e, bool)
    ex[: level.n_enemies] = level.enemy_x
    ey[: level.n_enemies] = level.enemy_y
    eh[: level.n_enemies] = np.where(level.enemy_kind == KOOPA, params.koopa_height, params.goomba_height)
    alive[: level.n_enemies] = True

    def t(a, dtype=None):
        return torch.as_tensor(a, dtype=dtype, device=device)

    return LevelTensors(
        kind3=t(3 * kinds.reshape(-1)),
        cell=t(cells.reshape(-1)),
        solid=SOLID_TABLE.to(device),
        collect=COLLECT_TABLE.to(device),
        cell_start=t(start),
        cell_value=t(value.reshape(-1)),
        cell_is_item=t(ck == ITEM),
        item_cell=t(item),
        enemy_x=t(ex),
        enemy_y=t(ey),
        enemy_height=t(eh),
        enemy_alive=t(alive),
        width=w,
        height=h,
        n_cells=k,
        start_x=level.start_x,
        start_y=level.start_y,
        exit_x=float(level.exit_col * TILE),
    )
