"""Mountain Car 2D: step-by-step parity with gymnasium's MountainCar-v0, plus hand-checked physics."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from pts_torchrl.envs import MountainCarEnv, MountainCarParams, mountain_car_start, mountain_car_step

PARAMS = MountainCarParams()
B = 8


def reference_envs(n: int):
    envs = [gym.make("MountainCar-v0").unwrapped for _ in range(n)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
        env.state = np.array([-0.5, 0.0])
    return envs


def biased_actions(obs: torch.Tensor, generator: torch.Generator, episode_bias: torch.Tensor) -> torch.Tensor:
    """Pump energy (push along v) with a per-copy probability, else a uniformly random action."""
    pump = torch.where(obs[:, 1] >= 0, 2, 0)
    random = torch.randint(0, 3, (obs.shape[0],), generator=generator)
    return torch.where(torch.rand(obs.shape[0], generator=generator) < episode_bias, pump, random)


def test_parity_with_gymnasium_mountain_car():
    env = MountainCarEnv(batch_size=B, seed=0, dtype=torch.float64)
    ref = reference_envs(B)
    g = torch.Generator().manual_seed(0)
    bias = torch.rand(B, generator=g)
    td_ = env.reset()
    episodes, steps, left_wall_hits = 0, 0, 0
    while episodes < 40:
        action = biased_actions(td_["observation"], g, bias)
        td, td_ = env.step_and_maybe_reset(td_.set("action", action))
        steps += 1
        obs = td["next", "observation"].numpy()
        terminated = td["next", "terminated"].squeeze(-1)
        assert not td["next", "truncated"].any()
        for b in range(B):
            _, _, ref_terminated, _, _ = ref[b].step(int(action[b]))
            np.testing.assert_allclose(obs[b], np.asarray(ref[b].state, dtype=np.float64), rtol=0, atol=1e-9)
            assert bool(terminated[b]) == ref_terminated, f"copy {b} step {steps}"
            left_wall_hits += int(obs[b, 0] == PARAMS.min_position)
            if ref_terminated:
                episodes += 1
                ref[b].state = np.array([-0.5, 0.0])
                bias[b] = torch.rand((), generator=g)
                np.testing.assert_array_equal(td_["observation"][b].numpy(), [-0.5, 0.0])
        assert (td["next", "reward"] == -1).all()
    assert left_wall_hits > 0  # the wall rule was exercised


def test_parity_with_gymnasium_from_uniform_starts():
    env = MountainCarEnv(batch_size=B, seed=1, dtype=torch.float64, start="uniform", max_episode_steps=None)
    ref = reference_envs(B)
    td = env.reset()
    for b in range(B):
        ref[b].state = td["observation"][b].numpy().copy()
    g = torch.Generator().manual_seed(1)
    for _ in range(300):
        td["action"] = torch.randint(0, 3, (B,), generator=g)
        nxt = env.step(td)["next"]
        for b in range(B):
            ref[b].step(int(td["action"][b]))
            np.testing.assert_allclose(nxt["observation"][b].numpy(), ref[b].state, rtol=0, atol=1e-9)
        td = nxt


def test_left_wall_stops_outward_velocity_only():
    state = torch.tensor([[-1.19, -0.07], [-1.2, 0.01], [-1.2, -0.0], [0.3, 0.05]], dtype=torch.float64)
    action = torch.tensor([0, 2, 1, 2])
    nxt, reward, terminated = mountain_car_step(state, action, PARAMS)
    assert nxt[0].tolist() == [-1.2, 0.0]
    assert nxt[1, 0] > -1.2 and nxt[1, 1] > 0
    assert nxt[2, 0] >= -1.2
    assert reward.tolist() == [-1.0] * 4 and not terminated.any()


def test_hand_computed_step():
    state = torch.tensor([[-0.5, 0.0]], dtype=torch.float64)
    nxt, _, _ = mountain_car_step(state, torch.tensor([2]), PARAMS)
    v = 0.001 - 0.0025 * np.cos(-1.5)
    np.testing.assert_allclose(nxt[0].numpy(), [-0.5 + v, v], rtol=0, atol=1e-15)


def test_goal_is_terminal():
    state = torch.tensor([[0.45, 0.06], [0.43, 0.06]], dtype=torch.float64)
    _, _, terminated = mountain_car_step(state, torch.tensor([2, 2]), PARAMS)
    assert terminated.tolist() == [True, False]


def test_pure_functions_support_extra_batch_dims():
    state = mountain_car_start((2, 3), PARAMS, start="uniform", generator=torch.Generator().manual_seed(0))
    action = torch.randint(0, 3, (2, 3))
    nxt, reward, terminated = mountain_car_step(state, action, PARAMS)
    flat, _, _ = mountain_car_step(state.reshape(6, 2), action.reshape(6), PARAMS)
    assert nxt.shape == (2, 3, 2) and reward.shape == terminated.shape == (2, 3)
    assert torch.equal(nxt.reshape(6, 2), flat)
