"""The compiled backends of the torch path's tile coder, epsilon-greedy and env physics give the torch operations' bits.

``backend="auto"`` runs float64 CPU inputs as the fused engine's compiled functions (kernels/module_rows.py);
``"torch"`` is the reference. Each test draws inputs that reach the edge cases of the formulas (clipping, infinite
observations, greedy ties, the walls of Mountain Car, Cart Pole failures) and compares every output exactly.
"""
from __future__ import annotations

import dataclasses

import pytest
import torch

from pts_torchrl.envs import CartPoleEnv, MountainCar3DEnv, MountainCarEnv
from pts_torchrl.modules import EpsilonGreedy, TileCoder, epsilon_greedy

GENERATOR_SEED = 3


def observations(n: int, ranges, generator: torch.Generator, dtype=torch.float64) -> torch.Tensor:
    """Observations spread over 1.2 times each range (so clipping happens), with some rows at +-inf."""
    low = torch.tensor([lo for lo, _ in ranges], dtype=torch.float64)
    high = torch.tensor([hi for _, hi in ranges], dtype=torch.float64)
    u = torch.rand((n, len(ranges)), generator=generator, dtype=torch.float64) * 1.2 - 0.1
    x = low + u * (high - low)
    x[::17, 0] = float("inf")
    x[5::19, -1] = -float("inf")
    return x.to(dtype)


@pytest.mark.parametrize("offsets", ["uniform", "asymmetric"])
@pytest.mark.parametrize("ranges", [[(-1.2, 0.6)], [(-1.2, 0.6), (-0.07, 0.07)],
                                    [(-2.4, 2.4), (-6.0, 6.0), (-0.21, 0.21), (-6.0, 6.0)]])
def test_tile_coder_compiled_features_equal_the_torch_operations(ranges, offsets):
    generator = torch.Generator().manual_seed(GENERATOR_SEED)
    compiled, reference = (TileCoder(7, 10, ranges, offsets, backend=b) for b in ("kernels", "torch"))
    for dtype in (torch.float64, torch.float32):
        x = observations(500, ranges, generator, dtype)
        features = compiled.indices(x)
        assert features.dtype == torch.int64 and features.shape == (500, 7)
        assert torch.equal(features, reference.indices(x))
        assert int(features.min()) >= 0 and int(features.max()) < compiled.n_features


def test_tile_coder_backends_refuse_nan_alike_and_check_their_names():
    x = torch.tensor([[0.0, 0.0], [float("nan"), 0.0]], dtype=torch.float64)
    for backend in ("auto", "torch", "kernels"):
        with pytest.raises(ValueError, match=r"observation holds NaN \(rows \[1\]\)"):
            TileCoder(4, 10, [(-1.0, 1.0), (-1.0, 1.0)], backend=backend).indices(x)
    with pytest.raises(ValueError, match="unknown backend 'numba'"):
        TileCoder(4, 10, [(-1.0, 1.0)], backend="numba")
    with pytest.raises(ValueError, match=r"TileCoder\(backend='kernels'\) needs"):
        TileCoder(4, 10, [(-1.0, 1.0)], backend="kernels").indices(torch.zeros(3, 1, dtype=torch.int64))


def test_epsilon_greedy_compiled_equals_the_torch_operations_with_ties():
    generator = torch.Generator().manual_seed(GENERATOR_SEED)
    for n_actions in (1, 3, 5, 12):
        values = torch.randint(0, 3, (400, n_actions), generator=generator).to(torch.float64)  # many ties
        draws = torch.rand((400, 2, 6), generator=generator, dtype=torch.float64)[:, 1]  # strided, as the trainer's
        for epsilon in (0.0, 0.3, torch.tensor(0.5, dtype=torch.float64), 1.0):
            for dtype in (torch.float64, torch.float32):
                compiled = epsilon_greedy(values.to(dtype), draws, epsilon, backend="kernels")
                reference = epsilon_greedy(values.to(dtype), draws, epsilon, backend="torch")
                assert torch.equal(compiled[0], reference[0]) and torch.equal(compiled[1], reference[1])
    assert 0 < int(reference[1].sum()) < 400  # some actions explore off the maximisers


def test_epsilon_greedy_values_with_nan_take_the_torch_operations():
    values = torch.tensor([[0.0, float("nan"), 1.0], [2.0, 1.0, 0.0]], dtype=torch.float64)
    draws = torch.full((2, 6), 0.5, dtype=torch.float64)
    for backend in ("auto", "kernels"):
        action, greedy = epsilon_greedy(values, draws, 0.0, backend=backend)
        expected = epsilon_greedy(values, draws, 0.0, backend="torch")
        assert torch.equal(action, expected[0]) and torch.equal(greedy, expected[1])


def test_epsilon_greedy_module_passes_its_backend():
    values = torch.tensor([[0.0, 2.0, 1.0]], dtype=torch.float64)
    draws32 = torch.zeros(1, 6, dtype=torch.float32)
    with pytest.raises(ValueError, match=r"epsilon_greedy\(backend='kernels'\) needs"):
        EpsilonGreedy(0.0, backend="kernels").select(values, None, draws32)
    action, greedy = EpsilonGreedy(0.0, backend="torch").select(values, None, draws32)
    assert action.tolist() == [1] and greedy.tolist() == [True]
    with pytest.raises(ValueError, match="EpsilonGreedy: unknown backend"):
        EpsilonGreedy(0.1, backend="fast")


ENVS = [(MountainCarEnv, {}), (MountainCar3DEnv, {}), (CartPoleEnv, {}), (CartPoleEnv, {"pole_mass": 1.0})]


def pumping(env, state: torch.Tensor, step: int) -> torch.Tensor:
    """Push along the velocity (Mountain Car: reaches the walls and the goal; Cart Pole: falls); MC3D pumps x
    and y on alternate steps."""
    if isinstance(env, MountainCar3DEnv):
        return torch.where(state[:, 1] >= 0, 2, 1) if step % 2 else torch.where(state[:, 3] >= 0, 4, 3)
    return torch.where(state[:, 1] >= 0, env.n_actions - 1, 0)


@pytest.mark.parametrize("env_class, params", ENVS, ids=["mc2d", "mc3d", "cart_pole", "heavy_cart_pole"])
def test_env_physics_compiled_equals_the_torch_operations(env_class, params):
    env = env_class(batch_size=64, dtype=torch.float64, seed=1, start="uniform")
    if params:
        env.params = dataclasses.replace(env.params, **params)
    generator = torch.Generator().manual_seed(GENERATOR_SEED)
    state, ended, at_left_wall = env.start_states(), 0, 0
    for step in range(1000):
        random = torch.randint(0, env.n_actions, (64,), generator=generator)
        action = torch.where(torch.rand(64, generator=generator) < 0.3, random, pumping(env, state, step))
        env.backend = "kernels"
        compiled = env.physics(state, action)
        env.backend = "torch"
        reference = env.physics(state, action)
        for got, want in zip(compiled, reference):
            assert got.dtype == want.dtype and torch.equal(got, want)
        ended += int(compiled[2].sum())
        if env_class is not CartPoleEnv:
            at_left_wall += int((compiled[0][:, 0] == env.params.min_position).sum())
        state = torch.where(compiled[2][:, None], env.start_states(), compiled[0])
    assert ended > 0  # goals reached, poles fallen
    assert at_left_wall > 0 or env_class is CartPoleEnv  # Mountain Car's wall rule ran


def test_env_rollouts_are_identical_on_both_backends_for_any_batch_shape():
    rollouts = []
    for backend in ("auto", "torch"):
        env = MountainCar3DEnv(batch_size=(2, 3), dtype=torch.float64, seed=0, start="uniform")
        env.backend = backend
        torch.manual_seed(0)
        rollouts.append(env.rollout(50))
    assert rollouts[0].shape == (2, 3, 50)
    assert (rollouts[0] == rollouts[1]).all()


def test_env_physics_falls_back_where_the_compiled_physics_is_not_the_envs():
    state = torch.tensor([[-0.5, 0.0], [0.0, 0.01]], dtype=torch.float64)
    action = torch.tensor([0, 2])
    env = MountainCarEnv(batch_size=2, dtype=torch.float64)
    env.params = dataclasses.replace(env.params, force=0.002)  # other constants than the compiled ones
    reference = env.params.force
    next_state, _, _ = env.physics(state, action)
    assert next_state[0, 1].item() == pytest.approx(-reference - 0.0025 * torch.cos(torch.tensor(-1.5)).item())
    env.backend = "kernels"
    with pytest.raises(ValueError, match=r"MountainCarEnv\(backend='kernels'\) needs"):
        env.physics(state, action)

    class Frictionless(MountainCarEnv):
        def _physics(self, state, action):
            return state + 1.0, torch.zeros(state.shape[0]), torch.zeros(state.shape[0], dtype=torch.bool)

    assert torch.equal(Frictionless(batch_size=2, dtype=torch.float64).physics(state, action)[0], state + 1.0)
    float32 = MountainCarEnv(batch_size=2)
    float32.backend = "kernels"
    with pytest.raises(ValueError, match="float64 states"):
        float32.physics(state.float(), action)


def test_env_physics_action_out_of_range_is_the_torch_operations_error():
    env = CartPoleEnv(batch_size=2, dtype=torch.float64)
    env.backend = "kernels"
    with pytest.raises((IndexError, RuntimeError)):
        env.physics(torch.zeros(2, 4, dtype=torch.float64), torch.tensor([0, 2]))
    with pytest.raises(ValueError, match="CartPoleEnv: unknown backend"):
        env.backend = "gpu"


def test_env_physics_of_states_that_are_not_finite_is_the_torch_operations():
    env = MountainCar3DEnv(batch_size=3, dtype=torch.float64)
    state = torch.tensor([[float("nan"), 0.0, -0.5, 0.0], [-0.5, float("inf"), -0.5, 0.0], [-0.5, 0.0, -0.5, 0.0]],
                         dtype=torch.float64)
    action = torch.tensor([1, 2, 3])
    for backend in ("auto", "kernels"):
        env.backend = backend
        got = env.physics(state, action)
        env.backend = "torch"
        want = env.physics(state, action)
        for a, b in zip(got, want):
            assert torch.equal(a.nan_to_num(7.0), b.nan_to_num(7.0))
    assert bool(torch.isnan(got[0][0, 0]))  # torch's clamp keeps NaN (the compiled min/max would not)
