"""The level generator: deterministic, enemies from their own stream, the pieces the paper names."""

from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.envs.mario.level import (
    BRICK, COIN, GROUND, PIPE, QCOIN, QPOWER, MarioLevel, generate_ascii, generate_level,
)


def test_generation_is_deterministic_in_its_arguments():
    assert generate_ascii(0) == generate_ascii(0)
    assert generate_ascii(0) != generate_ascii(1)
    assert generate_ascii(0) != generate_ascii(0, difficulty=1)
    assert generate_ascii(0, length=128) != generate_ascii(0)[:128]


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("gaps", [False, True])
def test_terrain_is_identical_with_and_without_enemies(seed, gaps):
    a = generate_level(seed, gaps=gaps, enemies=True)
    b = generate_level(seed, gaps=gaps, enemies=False)
    assert np.array_equal(a.kinds, b.kinds) and np.array_equal(a.cell_index, b.cell_index)
    assert (a.start_x, a.start_y, a.exit_col) == (b.start_x, b.start_y, b.exit_col)
    assert b.n_enemies == 0 and a.n_enemies >= 5
    assert set(a.enemy_kind.tolist()) == {0, 1}  # goombas and koopas


def test_level_zero_has_every_piece():
    lvl = generate_level(0)
    assert lvl.width == 256 and lvl.height == 15
    for kind in (GROUND, PIPE, COIN, BRICK, QCOIN, QPOWER):
        assert (lvl.kinds == kind).any(), kind
    assert (lvl.kinds == QPOWER).sum() >= 2  # a mushroom and a fire flower
    assert lvl.exit_col == 248


def test_gaps_only_when_asked():
    def holes(lvl):
        return int((~(lvl.kinds == GROUND).any(1)).sum())

    assert holes(generate_level(0)) == 0
    assert holes(generate_level(0, gaps=True)) > 0


def test_enemies_stand_on_ground():
    lvl = generate_level(3)
    cols = (lvl.enemy_x // 16).astype(int)
    rows = (lvl.enemy_y // 16).astype(int)
    assert (lvl.kinds[cols, rows + 1] == GROUND).all()


def test_ascii_parser():
    lvl = MarioLevel.from_ascii([".....", "..M..", "S.CgE", "#####"])
    assert lvl.n_cells == 3  # the power-up block, its item tile above, the coin
    assert lvl.item_cell[lvl.cell_index[2, 1]] == lvl.cell_index[2, 0]
    assert lvl.item_cell[lvl.cell_index[2, 2]] == -1
    assert (lvl.start_x, lvl.start_y, lvl.exit_col) == (8.0, 47.0, 4)
    assert lvl.n_enemies == 1 and (lvl.enemy_x[0], lvl.enemy_y[0]) == (56.0, 47.0)
    with pytest.raises(ValueError):
        MarioLevel.from_ascii(["M", "#"])
