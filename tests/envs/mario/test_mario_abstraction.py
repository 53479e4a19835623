"""The 7072-state abstraction: 13 px cells truncated toward zero, "none" outside +-10 cells, chi_S."""

from __future__ import annotations

import itertools

import torch
from tensordict import TensorDict

from pts_torchrl.envs.mario import MarioEnv, MarioStateAbstraction, mario_source_state, mario_state_index
from pts_torchrl.envs.mario.abstraction import N_ENEMY_CELLS, N_STATES, NONE_CELL
from pts_torchrl.envs.mario.physics import NO_ENEMY


def enemy_part(dx, dy):
    off = torch.tensor([[float(dx), float(dy)]])
    f = torch.zeros(1, dtype=torch.bool)
    return int(mario_state_index(f, f, f, f, off)[0])


def test_counts():
    assert N_STATES == 7072 == 2**4 * (21**2 + 1)


def test_cells_truncate_toward_zero():
    assert enemy_part(-12, 0) == enemy_part(0, 0) == enemy_part(12.9, -12.9) == 21 * 10 + 10
    assert enemy_part(-13, 0) == 21 * 9 + 10
    assert enemy_part(13, 0) == 21 * 11 + 10
    assert enemy_part(0, -26) == 21 * 10 + 8
    assert enemy_part(-130, 130) == 21 * 0 + 20
    assert enemy_part(142.9, -142.9) == 21 * 20 + 0  # trunc(10.99) = 10


def test_outside_ten_cells_or_no_enemy_is_none():
    assert enemy_part(143, 0) == NONE_CELL
    assert enemy_part(0, -143) == NONE_CELL
    assert enemy_part(200, 500) == NONE_CELL
    assert enemy_part(NO_ENEMY, NO_ENEMY) == NONE_CELL


def test_flags_and_layout_cover_every_index_once():
    seen = set()
    for bits in itertools.product([False, True], repeat=4):
        b = [torch.tensor([v]) for v in bits]
        for dx, dy in [(0, 0), (-130, -130), (130, 130), (NO_ENEMY, NO_ENEMY)]:
            seen.add(int(mario_state_index(*b, torch.tensor([[float(dx), float(dy)]]))[0]))
    assert len(seen) == 16 * 4 and max(seen) == N_STATES - 1 and min(seen) == 0
    b = [torch.tensor([v]) for v in (True, False, True, False)]  # flags 8 + 2 = 10
    assert int(mario_state_index(*b, torch.tensor([[0.0, 0.0]]))[0]) == 10 * N_ENEMY_CELLS + 220


def test_source_state_keeps_flags_and_drops_the_enemy():
    s = torch.arange(N_STATES)
    src = mario_source_state(s)
    assert torch.equal(src // N_ENEMY_CELLS, s // N_ENEMY_CELLS)
    assert (src % N_ENEMY_CELLS == NONE_CELL).all()
    assert mario_source_state(7071) == 7071 and mario_source_state(0) == NONE_CELL


def test_module_on_env_output_and_the_source_task_sees_only_none():
    module = MarioStateAbstraction()
    assert module.out_keys == ["state"]
    env = MarioEnv(batch_size=3, enemies=False)
    td = env.rollout(50, break_when_any_done=False)
    states = module(td["next"].clone())["state"]
    assert states.dtype == torch.int64 and states.shape == (3, 50)
    assert (states % N_ENEMY_CELLS == NONE_CELL).all()
    td = TensorDict({k: td["next", k][:, -1] for k in module.in_keys}, batch_size=[3])
    assert module(td)["state"].shape == (3,)


def test_enemy_offset_points_at_the_closest_awake_enemy():
    env = MarioEnv(batch_size=1, enemies=True)
    td = env.reset()
    assert (td["enemy_offset"] == NO_ENEMY).all()  # every enemy still asleep
    ex = env.level.enemy_x[0]
    state = env.state
    env.state = state._replace(x=torch.cat([torch.tensor([[float(ex) - 50]]), state.x[:, 1:]], 1))
    td = env.step(td.set("action", torch.tensor([0])))["next"]
    assert abs(float(td["enemy_offset"][0, 0]) - 50) < 5
