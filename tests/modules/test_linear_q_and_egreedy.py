from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from pts_torchrl.modules import EpsilonGreedy, LinearQ, TabularEncoder, epsilon_greedy, greedy_action
from pts_torchrl.modules.egreedy import N_DRAWS, U_ACTION, U_EXPLORE, U_TIE


def test_linear_q_sums_the_weights_of_the_active_features_per_trial():
    q = LinearQ(2, n_actions=3, n_features=10, n_active=2, dtype=torch.float64)
    q.weight.copy_(torch.arange(60, dtype=torch.float64).view(2, 3, 10))
    features = torch.tensor([[1, 4], [0, 9]])
    expected = torch.tensor([[1 + 4, 11 + 14, 21 + 24], [30 + 39, 40 + 49, 50 + 59]], dtype=torch.float64)
    assert torch.equal(q.values(features), expected)
    assert torch.equal(q.value(features, torch.tensor([2, 0])), torch.tensor([45.0, 69.0], dtype=torch.float64))
    td = q(TensorDict({"features": features}, batch_size=[2]))
    assert torch.equal(td["action_value"], expected)


def test_linear_q_initial_value_is_spread_over_the_active_features():
    q = LinearQ(3, n_actions=5, n_features=100, n_active=14, initial_value=-250.0, dtype=torch.float64)
    assert torch.allclose(q.weight, torch.tensor(-250.0 / 14, dtype=torch.float64))
    assert torch.allclose(q.values(torch.zeros(3, 14, dtype=torch.int64)), torch.tensor(-250.0, dtype=torch.float64))


def test_linear_q_refuses_a_batch_mismatch():
    q = LinearQ(4, n_actions=2, n_features=8, n_active=1)
    with pytest.raises(ValueError, match="B=4"):
        q.values(torch.zeros(3, 1, dtype=torch.int64))


def test_greedy_breaks_ties_uniformly_by_rank():
    values = torch.tensor([[1.0, 3.0, 3.0, 0.0, 3.0]]).expand(3, 5)
    assert greedy_action(values, torch.tensor([0.0, 0.5, 0.99])).tolist() == [1, 2, 4]


def test_epsilon_greedy_explores_with_probability_epsilon_and_flags_greedy_actions():
    g = torch.Generator().manual_seed(1)
    values = torch.tensor([[0.0, 1.0, 0.5, 0.2]]).expand(20000, 4)
    draws = torch.rand((20000, N_DRAWS), generator=g, dtype=torch.float64)
    action, greedy = epsilon_greedy(values, draws, 0.2)
    explored = draws[:, U_EXPLORE] < 0.2
    assert torch.equal(action[~explored], torch.ones(int((~explored).sum()), dtype=torch.int64))
    counts = torch.bincount(action[explored], minlength=4).double() / explored.sum()
    assert torch.allclose(counts, torch.full((4,), 0.25, dtype=torch.float64), atol=0.02)
    assert torch.equal(greedy, action == 1)
    assert torch.equal(action[explored], torch.floor(draws[explored, U_ACTION] * 4).long())


def test_epsilon_greedy_module_reads_shared_draws_and_validates_epsilon():
    draws = torch.zeros(2, N_DRAWS, dtype=torch.float64)
    draws[:, U_EXPLORE] = torch.tensor([0.01, 0.9])
    draws[:, U_ACTION] = 0.0
    draws[:, U_TIE] = 0.0
    td = TensorDict({"action_value": torch.tensor([[0.0, 5.0], [0.0, 5.0]]), "draws": draws}, batch_size=[2])
    EpsilonGreedy(0.05)(td)
    assert td["action"].tolist() == [0, 1] and td["greedy"].tolist() == [False, True]
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        EpsilonGreedy(1.5)


def test_tabular_encoder_checks_the_state_range():
    encoder = TabularEncoder(10)
    assert encoder.indices(torch.tensor([0, 9])).tolist() == [[0], [9]]
    with pytest.raises(ValueError, match="out of range"):
        encoder.indices(torch.tensor([10]))


def test_from_weight_adopts_the_table_without_copying_it():
    weight = torch.arange(24, dtype=torch.float64).view(2, 3, 4)
    q = LinearQ.from_weight(weight, n_active=1)
    assert q.weight.data_ptr() == weight.data_ptr() and q.n_features == 4
    assert torch.equal(q.values(torch.tensor([[1], [3]])), torch.tensor([[1.0, 5, 9], [15, 19, 23]], dtype=torch.float64))
    with pytest.raises(ValueError, match="n_features"):
        LinearQ.from_weight(torch.zeros(2, 3), n_active=1)


def test_values_are_summed_left_to_right_in_tiling_order_as_the_kernels_sum():
    # torch.sum adds in vectorised partial sums, which differ from the kernels' sequential float64 sum in the
    # last bit; one such bit later flips a tie and parts the two engines (issue 12)
    generator = torch.Generator().manual_seed(0)
    q = LinearQ(50, n_actions=2, n_features=200, n_active=32, dtype=torch.float64)
    q.weight.copy_(torch.rand(q.weight.shape, generator=generator, dtype=torch.float64) - 0.6)
    features = torch.randint(0, 200, (50, 32), generator=generator)
    action = torch.randint(0, 2, (50,), generator=generator)
    gathered = q.weight.gather(2, features[:, None, :].expand(-1, 2, -1))
    sequential = torch.zeros(50, 2, dtype=torch.float64)
    for k in range(32):
        sequential = sequential + gathered[..., k]
    assert not torch.equal(gathered.sum(-1), sequential)  # the reference is sensitive to the order
    assert torch.equal(q.values(features), sequential)
    assert torch.equal(q.value(features, action), sequential.gather(1, action[:, None]).squeeze(1))
