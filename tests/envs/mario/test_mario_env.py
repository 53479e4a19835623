"""MarioEnv as a TorchRL env: specs, batch = singles, per-copy reset, episode return = points."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from pts_torchrl.envs.mario import MarioEnv


@pytest.mark.parametrize("batch", [1, 7, 100])
def test_check_env_specs(batch):
    check_env_specs(MarioEnv(batch_size=batch), seed=0)


def biased_actions(gen, steps, batch):
    """Mostly rightward actions, so copies get far into the level and meet enemies."""
    right = torch.tensor([2, 5, 8, 11, 11, 8])
    pick = right[torch.randint(0, 6, (steps, batch), generator=gen)]
    anyone = torch.randint(0, 12, (steps, batch), generator=gen)
    return torch.where(torch.rand(steps, batch, generator=gen) < 0.25, anyone, pick)


def play(env, actions):
    """Steps with auto-reset; returns the stacked observations and rewards [T, B, ...]."""
    td = env.reset()
    out = []
    for a in actions:
        td["action"] = a
        td, td_next = env.step_and_maybe_reset(td)
        out.append(td["next"].select("reward", "done", "mario_pos", "enemy_offset", "can_jump", "can_shoot", "mode"))
        td = td_next
    return torch.stack(out)


def test_a_batch_equals_single_copies_under_the_same_actions():
    steps, batch = 400, 5
    actions = biased_actions(torch.Generator().manual_seed(3), steps, batch)
    together = play(MarioEnv(batch_size=batch, time_limit=150), actions)
    assert together["done"].sum() >= batch  # every copy ended an episode at least once
    for b in range(batch):
        alone = play(MarioEnv(batch_size=1, time_limit=150), actions[:, b : b + 1])
        assert (together[:, b : b + 1] == alone).all()


def test_reset_mask_resets_only_the_chosen_copies():
    env = MarioEnv(batch_size=3)
    td = env.reset()
    start = td["mario_pos"].clone()
    for _ in range(20):
        td = env.step(td.set("action", torch.full((3,), 8)))["next"]
    moved = td["mario_pos"].clone()
    out = env.reset(td.set("_reset", torch.tensor([[True], [False], [True]])))
    assert torch.equal(out["mario_pos"][0], start[0]) and torch.equal(out["mario_pos"][2], start[2])
    assert torch.equal(out["mario_pos"][1], moved[1])
    assert env.state.tick.tolist() == [0, 20, 0]
    assert env.state.points[0] == -1.0


def test_episode_return_equals_total_points_and_time_out_terminates():
    env = MarioEnv(batch_size=4, time_limit=200)
    gen = torch.Generator().manual_seed(1)
    actions = biased_actions(gen, 200, 4)
    td = env.reset()
    total = torch.zeros(4)
    for t, a in enumerate(actions):
        td = env.step(td.set("action", a))
        total += td["next", "reward"][:, 0]
        done = td["next", "done"][:, 0]
        td = td["next"]
        if done.all():
            break
    assert done.all() and td["terminated"].all() and not td["truncated"].any()
    assert torch.equal(total, env.state.points)


def test_rollout_shapes_and_dtypes():
    env = MarioEnv(batch_size=2, enemies=False, level_length=64)
    td = env.rollout(30, break_when_any_done=False)
    assert td["next", "reward"].shape == (2, 30, 1) and td["next", "reward"].dtype == torch.float32
    assert td["action"].dtype == torch.int64
    for key in ("can_jump", "on_ground", "facing_right", "can_shoot"):
        assert td["next", key].dtype == torch.bool and td["next", key].shape == (2, 30)
    assert td["next", "enemy_offset"].shape == (2, 30, 2)
