"""Scripted scenes with exact point deltas: coin, blocks, items, stomp, hurt, death, time-out, win."""

from __future__ import annotations

import torch

from pts_torchrl.envs.mario.level import ITEM_FLOWER, ITEM_MUSHROOM
from pts_torchrl.envs.mario.physics import FIRE, LARGE, SMALL

NONE, LEFT, RIGHT, JUMP, SPEED, RIGHT_JUMP, RIGHT_SPEED = 0, 1, 2, 3, 6, 5, 8
FLAT = "#" * 40
AIR = "." * 40


def nonzero(rewards):
    return [(t, r) for t, r in enumerate(rewards) if r != 0]


def test_first_tick_pays_the_start_point_and_standing_still_earns_nothing(scene):
    s = scene([AIR, AIR, "S" + AIR[1:], FLAT])
    rewards, terms = s.run([NONE] * 50)
    assert nonzero(rewards) == [(0, -1.0)]
    assert not any(terms)
    assert float(s.env.state.points[0]) == -1.0
    assert bool(s.td["on_ground"][0]) and bool(s.td["can_jump"][0])


def test_walking_into_a_coin_pays_16_once(scene):
    s = scene([AIR, AIR, "S..C" + AIR[4:], FLAT])
    rewards, _ = s.run([RIGHT] * 30)
    hits = nonzero(rewards)
    assert hits[0] == (0, -1.0) and [r for _, r in hits[1:]] == [16.0]
    assert sum(rewards) == float(s.env.state.points[0]) == 15.0


def test_head_bumps_question_block_brick_and_power_block(scene):
    rows = [AIR, AIR, AIR, AIR, AIR, ".?....B....M" + AIR[12:], AIR, AIR, AIR, "S" + AIR[1:], FLAT]
    s = scene(rows)
    s.run([NONE])  # the first tick: jump needs a released jump key on the ground
    s.set(x=torch.cat([torch.tensor([[24.0]]), s.env.state.x[:, 1:]], 1))
    rewards, _ = s.run([JUMP] * 12)
    assert [r for _, r in nonzero(rewards)] == [40.0]  # hidden block 24 + coin 16
    s.run([NONE] * 12)
    # a large Mario breaks a brick (no points)
    s.set(x=torch.cat([torch.tensor([[104.0]]), s.env.state.x[:, 1:]], 1))
    rewards, _ = s.run([JUMP] * 12)
    assert nonzero(rewards) == []
    brick = s.env.level.cell_index[6, 5]
    assert int(s.env.state.cells[0, brick]) == 0
    s.run([NONE] * 12)
    # a fire Mario opens the power-up block: a fire flower appears above it
    s.set(x=torch.cat([torch.tensor([[184.0]]), s.env.state.x[:, 1:]], 1))
    rewards, _ = s.run([JUMP] * 12)
    assert [r for _, r in nonzero(rewards)] == [24.0]
    item = s.env.level.cell_index[11, 4]
    assert int(s.env.state.cells[0, item]) == ITEM_FLOWER
    # Mario put into the item's tile takes the flower
    s.set(x=torch.cat([torch.tensor([[184.0]]), s.env.state.x[:, 1:]], 1),
          y=torch.cat([torch.tensor([[79.0]]), s.env.state.y[:, 1:]], 1))
    rewards, _ = s.run([NONE])
    assert rewards == [64.0] and int(s.env.state.mode[0]) == FIRE


def test_small_mario_bumps_a_brick_without_breaking_it_and_gets_a_mushroom(scene):
    rows = [AIR, AIR, AIR, AIR, AIR, ".B.M" + AIR[4:], AIR, AIR, AIR, "S" + AIR[1:], FLAT]
    s = scene(rows)
    s.set(mode=torch.tensor([SMALL]))
    s.run([NONE])
    s.set(x=torch.cat([torch.tensor([[24.0]]), s.env.state.x[:, 1:]], 1))
    rewards, _ = s.run([JUMP] * 12)
    assert nonzero(rewards) == []
    assert int(s.env.state.cells[0, s.env.level.cell_index[1, 5]]) == 1
    s.run([NONE] * 12)
    s.set(x=torch.cat([torch.tensor([[56.0]]), s.env.state.x[:, 1:]], 1))
    rewards, _ = s.run([JUMP] * 12)
    assert [r for _, r in nonzero(rewards)] == [24.0]
    assert int(s.env.state.cells[0, s.env.level.cell_index[3, 4]]) == ITEM_MUSHROOM
    s.set(y=torch.cat([torch.tensor([[79.0]]), s.env.state.y[:, 1:]], 1))
    rewards, _ = s.run([NONE])
    assert rewards == [58.0] and int(s.env.state.mode[0]) == LARGE


def test_stomping_a_goomba_pays_10_and_bounces(scene):
    rows = [AIR, ".....S" + AIR[6:], AIR, "....PgP" + AIR[7:], FLAT]
    s = scene(rows)
    rewards, terms = s.run([NONE] * 30)
    assert [r for _, r in nonzero(rewards)] == [-1.0, 10.0]
    assert not any(terms)
    assert not bool(s.env.state.alive[0, 1])
    t = next(t for t, r in enumerate(rewards) if r == 10.0)
    assert int(s.env.state.mode[0]) == FIRE and t > 2


def test_a_koopa_is_stomped_like_a_goomba(scene):
    rows = [AIR, ".....S" + AIR[6:], AIR, AIR, "....PkP" + AIR[7:], FLAT]
    s = scene(rows)
    rewards, _ = s.run([NONE] * 30)
    assert [r for _, r in nonzero(rewards)] == [-1.0, 10.0]


def test_walking_into_a_goomba_hurts_once_and_drops_one_mode(scene):
    s = scene([AIR, AIR, "S.......g" + AIR[9:], FLAT])
    rewards, terms = s.run([RIGHT] * 40)
    assert [r for _, r in nonzero(rewards)] == [-1.0, -42.0]
    assert int(s.env.state.mode[0]) == LARGE and not any(terms)


def test_hurt_while_small_is_death(scene):
    s = scene([AIR, AIR, "S.......g" + AIR[9:], FLAT])
    s.set(mode=torch.tensor([SMALL]))
    rewards, terms = s.run([RIGHT] * 40)
    assert [r for _, r in nonzero(rewards)] == [-1.0, -512.0]
    assert terms[-1] and sum(rewards) == -513.0


def test_falling_into_a_gap_is_death(scene):
    s = scene([AIR, AIR, "S" + AIR[1:], "#####....###############################"[:40]])
    rewards, terms = s.run([RIGHT] * 60)
    assert terms[-1] and [r for _, r in nonzero(rewards)] == [-1.0, -512.0]


def test_time_out_is_a_terminated_death(scene):
    s = scene([AIR, AIR, "S" + AIR[1:], FLAT], time_limit=10)
    rewards, terms = s.run([NONE] * 20)
    assert len(rewards) == 10 and terms == [False] * 9 + [True]
    assert rewards[-1] == -512.0 and sum(rewards) == -513.0
    assert not bool(s.td["truncated"][0])


def test_reaching_the_exit_wins(scene):
    s = scene([AIR, AIR, "S.......E" + AIR[9:], FLAT])
    rewards, terms = s.run([RIGHT_SPEED] * 60)
    assert terms[-1] and [r for _, r in nonzero(rewards)] == [-1.0, 1024.0]
    assert sum(rewards) == 1023.0


def test_fireballs_two_at_most_need_a_released_speed_key_and_kill_enemies(scene):
    s = scene([AIR, AIR, "S" + AIR[1:], FLAT])
    assert not bool(s.td["can_shoot"][0])  # the speed key has not been released yet
    s.run([NONE])
    assert bool(s.td["can_shoot"][0])
    s.run([SPEED] * 3)
    assert int(s.env.state.alive[0, -2:].sum()) == 1 and not bool(s.td["can_shoot"][0])
    s.run([NONE, SPEED, NONE, SPEED])
    assert int(s.env.state.alive[0, -2:].sum()) == 2
    s.run([NONE, SPEED])
    assert int(s.env.state.alive[0, -2:].sum()) == 2
    # a fireball kills a goomba ahead (no points), and no one is hurt
    s = scene([AIR, AIR, "S.........g" + AIR[11:], FLAT])
    rewards, _ = s.run([NONE, SPEED] + [NONE] * 20)
    assert nonzero(rewards) == [(0, -1.0)] and not bool(s.env.state.alive[0, 1])


def test_walls_stop_mario_from_the_side_and_the_ground_holds_him(scene):
    s = scene([AIR, AIR, "S...P" + AIR[5:], FLAT])
    s.run([RIGHT] * 30)
    x, y = float(s.env.state.x[0, 0]), float(s.env.state.y[0, 0])
    assert 4 * 16 - 4 - 1 <= x < 4 * 16 - 4 and y == 3 * 16 - 1  # right edge stays inside tile 3
    s.run([LEFT] * 40)
    assert float(s.env.state.x[0, 0]) == 4.0  # the level's left wall
