"""Mountain Car 3D: each axis follows the 2D law, walls, the two-coordinate goal, the start offset."""
from __future__ import annotations

import math

import torch

from pts_torchrl.envs import (
    MountainCar3DEnv,
    MountainCar3DParams,
    MountainCarParams,
    mountain_car_3d_start,
    mountain_car_3d_step,
    mountain_car_step,
)

PARAMS = MountainCar3DParams()
# 3D action -> the 2D action (0 Left, 1 Neutral, 2 Right) of each axis
TO_2D_X = torch.tensor([1, 0, 2, 1, 1])
TO_2D_Y = torch.tensor([1, 1, 1, 0, 2])


def random_states(n: int, generator: torch.Generator, high: float) -> torch.Tensor:
    pos = torch.rand(n, 2, generator=generator, dtype=torch.float64) * (high + 1.2) - 1.2
    pos[: n // 10] = -1.2  # some cars at the west / south wall
    vel = (torch.rand(n, 2, generator=generator, dtype=torch.float64) * 2 - 1) * 0.07
    return torch.stack((pos[:, 0], vel[:, 0], pos[:, 1], vel[:, 1]), dim=-1)


def test_each_axis_follows_the_2d_law():
    g = torch.Generator().manual_seed(0)
    # positions below 0.6 - 0.07: the east/north wall (absent from the 2D law) cannot be reached
    state = random_states(5000, g, high=0.5)
    action = torch.randint(0, 5, (5000,), generator=g)
    nxt, reward, _ = mountain_car_3d_step(state, action, PARAMS)
    nxt_x, _, _ = mountain_car_step(state[:, 0:2], TO_2D_X[action], MountainCarParams())
    nxt_y, _, _ = mountain_car_step(state[:, 2:4], TO_2D_Y[action], MountainCarParams())
    torch.testing.assert_close(nxt[:, 0:2], nxt_x, rtol=0, atol=1e-15)
    torch.testing.assert_close(nxt[:, 2:4], nxt_y, rtol=0, atol=1e-15)
    assert (reward == -1).all()
    assert (nxt[: 500, 0] == -1.2).any()  # the west wall was exercised


def test_walls_stop_outward_velocity_only():
    state = torch.tensor(
        [
            [-1.19, -0.07, 0.59, 0.07],  # west and north walls, moving out
            [0.59, 0.07, -1.19, -0.07],  # east and south walls, moving out
            [-1.2, 0.01, 0.6, -0.01],  # at the walls, moving in
        ],
        dtype=torch.float64,
    )
    nxt, _, terminated = mountain_car_3d_step(state, torch.tensor([1, 2, 0]), PARAMS)
    assert nxt[0].tolist() == [-1.2, 0.0, 0.6, 0.0]
    assert nxt[1].tolist() == [0.6, 0.0, -1.2, 0.0]
    assert nxt[2, 1] > 0 and nxt[2, 3] < 0 and nxt[2, 0] > -1.2 and nxt[2, 2] < 0.6
    assert not terminated.any()


def test_goal_needs_both_coordinates():
    state = torch.tensor(
        [[0.55, 0.0, 0.55, 0.0], [0.55, 0.0, 0.3, 0.0], [0.3, 0.0, 0.55, 0.0], [0.6, 0.0, 0.6, 0.0]],
        dtype=torch.float64,
    )
    _, _, terminated = mountain_car_3d_step(state, torch.zeros(4, dtype=torch.int64), PARAMS)
    assert terminated.tolist() == [True, False, False, True]


def test_start_offset_fixed_per_copy_across_resets():
    env = MountainCar3DEnv(batch_size=500, seed=0, max_episode_steps=3, dtype=torch.float64)
    offset = env.start_offset.clone()
    assert offset.shape == (500,)
    assert (offset >= -0.005).all() and (offset < 0.005).all() and offset.std() > 0.002
    start, zero = offset - math.pi / 6, torch.zeros(500, dtype=torch.float64)
    expected = torch.stack((start, zero, start, zero), dim=-1)
    td_ = env.reset()
    assert torch.equal(td_["observation"], expected)
    resets = 0
    g = torch.Generator().manual_seed(0)
    for _ in range(10):
        td, td_ = env.step_and_maybe_reset(td_.set("action", torch.randint(0, 5, (500,), generator=g)))
        if td["next", "done"].any():
            resets += 1
            assert torch.equal(td_["observation"], expected)  # all copies restart together at the cap
    assert resets == 3 and torch.equal(env.start_offset, offset)


def test_start_offset_follows_the_seed():
    a, b, c = (MountainCar3DEnv(batch_size=50, seed=s).start_offset for s in (1, 1, 2))
    assert torch.equal(a, b) and not torch.equal(a, c)
    env = MountainCar3DEnv(batch_size=50, seed=2)
    env.set_seed(1)
    assert torch.equal(env.start_offset, a)


def test_offset_does_not_depend_on_dtype():
    a = MountainCar3DEnv(batch_size=50, seed=3, dtype=torch.float64).start_offset
    b = MountainCar3DEnv(batch_size=50, seed=3, dtype=torch.float32).start_offset
    torch.testing.assert_close(b.double(), a, rtol=0, atol=1e-9)


def test_uniform_start():
    offset = torch.zeros(4000, dtype=torch.float64)
    state = mountain_car_3d_start(offset, PARAMS, start="uniform", generator=torch.Generator().manual_seed(0))
    pos = state[:, [0, 2]]
    assert (pos >= -1.2).all() and (pos < 0.4).all() and pos.min() < -1.19 and pos.max() > 0.39
    assert (state[:, [1, 3]] == 0).all()
    assert not torch.equal(state[:, 0], state[:, 2])


def test_truncation_at_default_cap():
    env = MountainCar3DEnv(batch_size=2, seed=0)
    td = env.reset().set("step_count", torch.full((2, 1), 3999))
    td["action"] = torch.zeros(2, dtype=torch.int64)
    out = env.step(td)["next"]
    assert out["truncated"].all() and not out["terminated"].any() and out["done"].all()
