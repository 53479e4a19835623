"""The numba physics equal gymnasium's MountainCar-v0 and CartPole-v1 (masspole changed), float64."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import torch

from pts_torchrl.envs import CartPoleEnv, CartPoleParams, MountainCar3DEnv, MountainCarEnv
from pts_torchrl.kernels.physics import cart_pole_params, cart_pole_step, mc2d_step, mc3d_step

CP, HEAVY = CartPoleParams(pole_mass=0.1), CartPoleParams(pole_mass=1.0)


def test_mountain_car_2d_equals_gymnasium():
    rng = np.random.default_rng(0)
    for episode in range(3):
        env = gym.make("MountainCar-v0").unwrapped
        env.reset(seed=episode)
        env.state = np.array([-0.5, 0.0])
        s = np.array([-0.5, 0.0])
        # Episode 0 random actions; 1 and 2 a bang-bang policy that reaches the goal and the left wall.
        for t in range(5000):
            a = int(rng.integers(3)) if episode == 0 else (2 if s[1] >= 0 else 0)
            obs, r_ref, term_ref, _, _ = env.step(a)
            r, term = mc2d_step(s, a)
            np.testing.assert_allclose(s, np.asarray(env.state, dtype=np.float64), rtol=0, atol=1e-9)
            assert (r, term) == (r_ref, term_ref)
            if term:
                break
        assert term or episode == 0


@pytest.mark.parametrize("masspole", [0.1, 1.0])
def test_cart_pole_equals_gymnasium(masspole):
    rng = np.random.default_rng(1)
    p = cart_pole_params(CartPoleParams(pole_mass=masspole))
    for episode in range(20):
        env = gym.make("CartPole-v1", sutton_barto_reward=True).unwrapped
        env.masspole = masspole
        env.total_mass = env.masspole + env.masscart
        env.polemass_length = env.masspole * env.length
        env.reset(seed=episode)
        s = np.asarray(env.state, dtype=np.float64).copy() * (episode % 2)  # half from zeros, half from gym's start
        env.state = s.copy()
        for t in range(1000):
            a = int(rng.integers(2))
            _, r_ref, term_ref, _, _ = env.step(a)
            r, term = cart_pole_step(s, a, p)
            ref = np.asarray(env.state, dtype=np.float64)
            assert np.all(np.abs(s[[1, 3]]) <= 6.0)
            if np.all(np.abs(ref[[1, 3]]) <= 6.0):  # ours clip velocities to +-6, gymnasium's do not
                np.testing.assert_allclose(s, ref, rtol=0, atol=1e-9)
            else:
                env.state = s.copy()
            assert r == (-1.0 if term else 0.0) and r_ref == r and term == term_ref
            if term:
                break
        assert term


def test_cart_pole_clips_velocities():
    s = np.array([0.0, 5.999, 0.0, -5.999])
    cart_pole_step(s, 1, cart_pole_params(CP))
    assert s[1] == 6.0 and abs(s[3]) <= 6.0
    s = np.array([0.0, 0.0, -0.2, -5.999])
    cart_pole_step(s, 1, cart_pole_params(HEAVY))
    assert s[3] == -6.0


def test_mountain_car_3d_axes_follow_the_2d_law():
    rng = np.random.default_rng(2)
    walls = 0
    for _ in range(2000):
        s = rng.uniform([-1.2, -0.07, -1.2, -0.07], [0.6, 0.07, 0.6, 0.07])  # up to the east and north walls
        a = int(rng.integers(5))
        push_x = {1: 0, 2: 2}.get(a, 1)  # 2D action index with the same push along x
        push_y = {3: 0, 4: 2}.get(a, 1)
        sx, sy = s[:2].copy(), s[2:].copy()
        mc2d_step(sx, push_x)
        mc2d_step(sy, push_y)
        r, term = mc3d_step(s, a)
        for pos_vel, ref in ((s[:2], sx), (s[2:], sy)):
            if ref[0] == 0.6:  # the 2D task has no right wall (it ends first); 3D stops outward velocity
                assert pos_vel[0] == 0.6 and pos_vel[1] == 0.0
                walls += 1
            else:
                np.testing.assert_array_equal(pos_vel, ref)
        assert r == -1.0 and term == (s[0] >= 0.5 and s[2] >= 0.5)
    assert walls > 20


def test_mountain_car_3d_goal_needs_both_axes():
    s = np.array([0.49, 0.02, 0.2, 0.0])
    assert not mc3d_step(s, 2)[1] and s[0] >= 0.5
    s = np.array([0.49, 0.02, 0.499, 0.01])
    assert mc3d_step(s, 4)[1]
    s = np.array([-math.pi / 6, 0.0, -math.pi / 6, 0.0])
    mc3d_step(s, 0)
    assert s[1] == s[3] and abs(s[1]) < 1e-6  # valley floor: (almost) no acceleration


@pytest.mark.parametrize("env, step, low, high", [
    (MountainCarEnv(), lambda s, a: mc2d_step(s, a), [-1.2, -0.07], [0.6, 0.07]),
    (MountainCar3DEnv(), lambda s, a: mc3d_step(s, a), [-1.2, -0.07, -1.2, -0.07], [0.6, 0.07, 0.6, 0.07]),
    (CartPoleEnv(pole_mass=0.1), lambda s, a: cart_pole_step(s, a, cart_pole_params(CP)), [-2.4, -6, -0.21, -6],
     [2.4, 6, 0.21, 6]),
    (CartPoleEnv(pole_mass=1.0), lambda s, a: cart_pole_step(s, a, cart_pole_params(HEAVY)), [-2.4, -6, -0.21, -6],
     [2.4, 6, 0.21, 6]),
])
def test_the_torch_envs_step_equals_the_kernel_bit_for_bit_in_float64(env, step, low, high):
    """The torch path's physics (vectorised over 64 copies, libm's cos/sin) is the kernel's, walls included."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        states = rng.uniform(low, high, (64, len(low)))
        states[:8] = np.clip(states[:8] * 1.2, low, high)  # some copies at the walls and limits
        actions = rng.integers(env.n_actions, size=64)
        got, reward, terminated = env.physics(torch.from_numpy(states), torch.from_numpy(actions))
        for b in range(64):
            row = states[b].copy()
            r, term = step(row, int(actions[b]))
            assert np.array_equal(row, got[b].numpy()) and (r, term) == (reward[b].item(), terminated[b].item())


def test_the_envs_cos_and_sin_are_libms_as_in_the_kernels():
    from pts_torchrl.envs import _libm

    x = torch.linspace(-4.0, 4.0, 20001, dtype=torch.float64)
    for fn, ref in ((_libm.cos, math.cos), (_libm.sin, math.sin)):
        assert fn(x).tolist() == [ref(v) for v in x.tolist()]
        assert fn(x[::3]).tolist() == [ref(v) for v in x[::3].tolist()]  # strided views too
