"""Cart Pole and Heavy Cart Pole: step-by-step parity with gymnasium's CartPole-v1 physics."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from pts_torchrl.envs import CartPoleEnv, CartPoleParams, cart_pole_start, cart_pole_step

B = 8


def reference_envs(n: int, pole_mass: float):
    envs = [gym.make("CartPole-v1").unwrapped for _ in range(n)]
    for i, env in enumerate(envs):
        env.masspole = pole_mass
        env.total_mass = env.masspole + env.masscart
        env.polemass_length = env.masspole * env.length
        env.reset(seed=i)
        env.state = np.zeros(4)
    return envs


@pytest.mark.parametrize("pole_mass", [0.1, 1.0])
def test_parity_with_gymnasium_cart_pole(pole_mass):
    # Compares physics and termination only: gymnasium's reward, start and step limit differ.
    env = CartPoleEnv(batch_size=B, seed=0, dtype=torch.float64, pole_mass=pole_mass)
    ref = reference_envs(B, pole_mass)
    g = torch.Generator().manual_seed(0)
    td_ = env.reset()
    episodes, lengths, length = 0, [], torch.zeros(B, dtype=torch.int64)
    while episodes < 40:
        # random actions, biased per copy so that episode lengths vary
        p_right = torch.linspace(0.2, 0.8, B)
        action = (torch.rand(B, generator=g) < p_right).long()
        td, td_ = env.step_and_maybe_reset(td_.set("action", action))
        length += 1
        obs = td["next", "observation"].numpy()
        terminated = td["next", "terminated"].squeeze(-1)
        assert not td["next", "truncated"].any()
        np.testing.assert_array_equal(td["next", "reward"].squeeze(-1).numpy(), -terminated.double().numpy())
        for b in range(B):
            _, _, ref_terminated, _, _ = ref[b].step(int(action[b]))
            ref_state = np.asarray(ref[b].state)
            assert abs(ref_state[1]) <= 6 and abs(ref_state[3]) <= 6  # our velocity clip is inactive here
            np.testing.assert_allclose(obs[b], ref_state, rtol=0, atol=1e-9)
            assert bool(terminated[b]) == ref_terminated, f"copy {b}"
            if ref_terminated:
                episodes += 1
                lengths.append(int(length[b]))
                length[b] = 0
                ref[b].reset()
                ref[b].state = np.zeros(4)
                np.testing.assert_array_equal(td_["observation"][b].numpy(), np.zeros(4))
    assert len(set(lengths)) > 5  # episodes of varied lengths


def test_velocities_clipped_after_euler_update():
    params = CartPoleParams()
    state = torch.tensor([[0.0, 5.99, 0.0, 5.999], [0.0, -5.99, 0.0, -5.999]], dtype=torch.float64)
    nxt, _, _ = cart_pole_step(state, torch.tensor([1, 0]), params)
    assert nxt[0, 1] == 6.0 and nxt[1, 1] == -6.0
    assert nxt[0, 3] <= 6.0 and nxt[1, 3] >= -6.0
    # positions integrate the old (clipped) velocities
    np.testing.assert_allclose(nxt[:, 0].numpy(), [0.02 * 5.99, -0.02 * 5.99], rtol=0, atol=1e-15)


def test_hand_computed_first_step():
    # from rest: temp = F / m, thacc = -temp / (l (4/3 - m_p / m)), xacc = temp - m_p l thacc / m
    params = CartPoleParams(pole_mass=1.0)
    nxt, reward, terminated = cart_pole_step(torch.zeros(1, 4, dtype=torch.float64), torch.tensor([1]), params)
    m = 2.0
    temp = 10.0 / m
    thacc = -temp / (0.5 * (4.0 / 3.0 - 1.0 / m))
    xacc = temp - 0.5 * thacc / m
    np.testing.assert_allclose(nxt[0].numpy(), [0.0, 0.02 * xacc, 0.0, 0.02 * thacc], rtol=0, atol=1e-14)
    assert reward.item() == 0.0 and not terminated.item()


def test_failure_thresholds_and_reward():
    th = 12 * 2 * math.pi / 360
    state = torch.tensor(
        [[2.39, 1.0, 0.0, 0.0], [-2.39, -1.0, 0.0, 0.0], [0.0, 0.0, th - 1e-4, 0.5], [0.0, 0.0, 0.0, 0.0]],
        dtype=torch.float64,
    )
    _, reward, terminated = cart_pole_step(state, torch.tensor([1, 0, 1, 1]), CartPoleParams())
    assert terminated.tolist() == [True, True, True, False]
    assert reward.tolist() == [-1.0, -1.0, -1.0, 0.0]
    assert not torch.signbit(reward[3])  # a plain 0, not -0


def test_heavy_pole_changes_dynamics():
    state = torch.zeros(1, 4, dtype=torch.float64)
    light, _, _ = cart_pole_step(state, torch.tensor([1]), CartPoleParams())
    heavy, _, _ = cart_pole_step(state, torch.tensor([1]), CartPoleParams(pole_mass=1.0))
    assert heavy[0, 1] < light[0, 1]
    assert CartPoleEnv(pole_mass=1.0).params.pole_mass == 1.0


def test_pure_functions_support_extra_batch_dims():
    params = CartPoleParams()
    state = cart_pole_start((2, 3), params, start="uniform", generator=torch.Generator().manual_seed(0))
    action = torch.randint(0, 2, (2, 3))
    nxt, reward, terminated = cart_pole_step(state, action, params)
    flat, _, _ = cart_pole_step(state.reshape(6, 4), action.reshape(6), params)
    assert nxt.shape == (2, 3, 4) and reward.shape == terminated.shape == (2, 3)
    torch.testing.assert_close(nxt.reshape(6, 4), flat, rtol=0, atol=1e-7)
