"""Issue 27, item 9: inputs of the Python API that gave silently wrong numbers are refused with a clear error."""
from __future__ import annotations

import math

import pytest
import torch

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.learners.td_lambda import TDLambda
from pts_torchrl.modules import LinearQ


def _learner(batch: int = 2, actions: int = 3) -> TDLambda:
    q = LinearQ(batch, n_actions=actions, n_features=8, n_active=2, initial_value=0.0)
    return TDLambda(q, "q_lambda", alpha=0.1, gamma=1.0, lmbda=0.9)


@pytest.mark.parametrize("alpha", [math.nan, math.inf, 0.0, -0.1])
def test_a_step_size_that_is_not_a_positive_number_is_refused(alpha):
    q = LinearQ(2, n_actions=3, n_features=8, n_active=2, initial_value=0.0)
    with pytest.raises(ValueError, match="need alpha > 0"):
        TDLambda(q, "q_lambda", alpha=alpha, gamma=1.0, lmbda=0.9)


def _step(learner: TDLambda, reward: torch.Tensor, next_values: torch.Tensor) -> torch.Tensor:
    features = torch.tensor([[0, 1], [2, 3]])
    flags = torch.zeros(2, dtype=torch.bool)
    return learner.update(features, torch.tensor([0, 1]), reward, next_values, torch.tensor([0, 0]),
                          ~flags, flags, flags)


@pytest.mark.parametrize(("reward_shape", "values_shape"), [((1,), (2, 3)), ((2,), (2, 2)), ((2, 1), (2, 3))])
def test_a_reward_or_next_values_of_the_wrong_shape_are_refused_not_broadcast(reward_shape, values_shape):
    with pytest.raises(ValueError, match=r"reward must be \[B=2\] and next_action_value \[B=2, n_actions=3\]"):
        _step(_learner(), torch.ones(reward_shape), torch.zeros(values_shape))


def test_the_right_shapes_update_each_trial_with_its_own_reward():
    learner = _learner()
    delta = _step(learner, torch.tensor([1.0, -2.0]), torch.zeros(2, 3))
    assert delta.tolist() == [1.0, -2.0]


def test_features_on_another_device_than_the_weights_are_refused():
    q = LinearQ(2, n_actions=3, n_features=8, n_active=2, initial_value=0.0)
    with pytest.raises(ValueError, match="features are on meta, the weights on cpu"):
        q.values(torch.zeros(2, 2, dtype=torch.int64, device="meta"))


@pytest.mark.parametrize("mass", [-0.5, 0.0, math.nan, math.inf])
def test_a_pole_mass_that_is_not_a_positive_mass_is_refused(mass):
    with pytest.raises(ValueError, match="pole_mass must be a positive mass"):
        CartPoleEnv(batch_size=2, pole_mass=mass)
