"""The Python API refuses, naming the argument, inputs that silently wrote another trial or gave wrong values."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from pts_torchrl.envs import CartPoleEnv, MarioEnv, MountainCar3DEnv, MountainCarEnv
from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import LinearQ, TileCoder


def test_an_out_of_range_action_cannot_write_another_trials_weights():
    q = LinearQ(2, n_actions=3, n_features=4, n_active=2, dtype=torch.float64)
    learner = TDLambda(q, "q_lambda", alpha=0.5, gamma=0.9, lmbda=0.8)
    features, no = torch.tensor([[0, 3], [1, 2]]), torch.tensor([False, False])
    before = q.weight.clone()
    with pytest.raises(ValueError, match=r"action must lie in \[0, n_actions=3\), got \[0, 3\]"):
        # action 3 of trial 0 addresses weight[1, 0]: trial 1's table
        learner.update(features, torch.tensor([3, 0]), torch.ones(2), torch.zeros(2, 3), torch.tensor([0, 0]),
                       torch.tensor([True, True]), no, no)
    assert torch.equal(q.weight, before)
    with pytest.raises(ValueError, match=r"features must lie in \[0, n_features=4\), got values in \[-1, 3\]"):
        q.value(torch.tensor([[0, 3], [-1, 2]]), torch.tensor([0, 0]))
    with pytest.raises(ValueError, match=r"features must lie in \[0, n_features=4\), got values in \[0, 4\]"):
        q.values(torch.tensor([[0, 4], [1, 2]]))


def test_linear_q_checks_shapes_and_sizes():
    q = LinearQ(2, n_actions=3, n_features=1694, n_active=14)
    with pytest.raises(ValueError, match=r"features must be int64 \[B=2, n_active=14\], got torch.int64 \[2, 5\]"):
        q.values(torch.zeros(2, 5, dtype=torch.int64))  # gave a sum over 5 of the 14 tilings
    with pytest.raises(ValueError, match=r"action must be int64 \[B=2\], got torch.int32 \[2\]"):
        q.value(torch.zeros(2, 14, dtype=torch.int64), torch.zeros(2, dtype=torch.int32))
    with pytest.raises(ValueError, match="n_actions must be an int >= 1, got 0"):
        LinearQ(2, n_actions=0, n_features=4, n_active=1)
    with pytest.raises(ValueError, match="initial_value must be finite"):
        LinearQ(2, n_actions=3, n_features=4, n_active=1, initial_value=float("nan"))


def test_tile_coder_refuses_nan_observations_and_infinite_ranges():
    coder = TileCoder(14, 10, [(-1.2, 0.6), (-0.07, 0.07)])
    with pytest.raises(ValueError, match=r"observation holds NaN \(rows \[1\]\)"):
        coder.indices(torch.tensor([[-0.5, 0.0], [float("nan"), 0.0]]))
    clipped = coder.indices(torch.tensor([[float("inf"), -float("inf")]]))  # +-inf clip into the range
    assert torch.equal(clipped, coder.indices(torch.tensor([[0.6, -0.07]])))
    for ranges in ([(-1.2, float("inf")), (0.0, 1.0)], [(0.0, 1e-320), (0.0, 1.0)]):
        with pytest.raises(ValueError, match="ranges must be finite"):
            TileCoder(14, 10, ranges)


@pytest.mark.parametrize("make", [MountainCarEnv, MountainCar3DEnv, CartPoleEnv, MarioEnv])
def test_envs_refuse_empty_batches_and_int32_actions(make):
    with pytest.raises(ValueError, match="batch_size must be a positive int"):
        make(batch_size=0)
    env = make(batch_size=2)
    td = env.reset()
    td["action"] = torch.zeros(2, dtype=torch.int32)
    with pytest.raises(TypeError, match=r"torch.int64 tensor, got torch.int32 \(convert it with .long\(\)\)"):
        env.step(td)
    td["action"] = torch.tensor([0, 99])
    with pytest.raises(ValueError, match="action out of range: got \\[99\\]"):
        env.step(td)


def test_a_nan_observation_is_refused_instead_of_an_endless_episode():
    env = MountainCarEnv(batch_size=2, max_episode_steps=None)
    td = env.reset()
    td["observation"][1, 0] = float("nan")
    td["action"] = torch.tensor([0, 0])
    with pytest.raises(ValueError, match="observation holds NaN or inf"):
        env.step(TensorDict(td.to_dict(), batch_size=[2]))
