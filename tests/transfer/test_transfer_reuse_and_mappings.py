"""PPR (Fernandez & Veloso 2006) and ambiguous inter-task mappings (Brys et al. 2015 section 4.1)."""
from __future__ import annotations

import pytest
import torch
from transfer_mdp import RandomMDP

from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import (GreedySourcePolicy, LinearQ, PolicyReuse, PolicyTransferShaping, TileCoder,
                                 epsilon_greedy, identity_mapping, is_greedy, mountain_car_3d_to_2d)
from pts_torchrl.modules.mappings import mario_drop_enemies
from pts_torchrl.trainers.online import OnlineTrainer

MC_RANGES = [(-1.2, 0.6), (-0.07, 0.07)]
LEFT, NEUTRAL, RIGHT = 0, 1, 2  # Mountain Car 2D
WEST, EAST, SOUTH, NORTH = 1, 2, 3, 4  # Mountain Car 3D (0 Neutral)


def hand_source(batch: int) -> GreedySourcePolicy:
    """One tiling of 2 x 2 tiles (3 x 3 intervals with the offset grid) over (x, v); feature = c_x + 3 c_v.

    (x, v) = (-0.5, -0.01) -> feature 0, where Left is greedy; (0.2, 0.03) -> feature 4, where Right is
    greedy; every other feature has all-zero weights, so every action is (tied) greedy there.
    """
    coder = TileCoder(1, 2, MC_RANGES)
    q = LinearQ(batch, 3, coder.n_features, 1)
    q.weight[:, LEFT, 0] = 1.0
    q.weight[:, RIGHT, 4] = 1.0
    return GreedySourcePolicy(coder, q)


def random_source(batch: int, seed: int = 0) -> GreedySourcePolicy:
    coder = TileCoder(2, 4, MC_RANGES)
    q = LinearQ(batch, 3, coder.n_features, 2)
    q.weight.copy_(torch.randn((3, coder.n_features), generator=torch.Generator().manual_seed(seed)).expand_as(q.weight))
    return GreedySourcePolicy(coder, q)


def random_mc3d_states(n: int, seed: int) -> torch.Tensor:
    u = torch.rand((n, 4), generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return torch.stack([u[:, 0] * 1.8 - 1.2, u[:, 1] * 0.14 - 0.07, u[:, 2] * 1.8 - 1.2, u[:, 3] * 0.14 - 0.07], -1)


def r_pi(source: GreedySourcePolicy, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    pts = PolicyTransferShaping(source, mountain_car_3d_to_2d(), observation.shape[0], n_features=1, n_active=1,
                                beta=0.1, gamma=1.0, lmbda=0.0)
    return pts.secondary_reward(observation, action)


# R_pi under the ambiguous chi_S of Mountain Car 3D -> 2D ------------------------------------------------------
def test_mc3d_r_pi_takes_exactly_the_values_0_half_1():
    n = 3000
    observation = random_mc3d_states(n, seed=1)
    action = torch.randint(5, (n,), generator=torch.Generator().manual_seed(2))
    values = r_pi(random_source(n), observation, action)
    assert sorted(values.unique().tolist()) == [0.0, 0.5, 1.0]
    counts = torch.stack([(values == v).sum() for v in (0.0, 0.5, 1.0)])
    assert bool((counts > n // 20).all()), counts


def test_mc3d_r_pi_by_hand_where_the_x_and_y_parts_disagree():
    disagree = [-0.5, -0.01, 0.2, 0.03]  # x-part: Left greedy; y-part: Right greedy
    agree = [-0.5, -0.01, -0.5, -0.01]  # both parts: Left greedy
    tied = [0.2, -0.03, 0.2, -0.03]  # feature 1 in both parts: all actions tied greedy
    observation = torch.tensor([disagree, agree, tied], dtype=torch.float64).repeat_interleave(5, 0)
    action = torch.arange(5).repeat(3)  # Neutral, West, East, South, North
    values = r_pi(hand_source(15), observation, action).view(3, 5)
    assert values.tolist() == [[0.0, 0.5, 0.5, 0.5, 0.5], [0.0, 1.0, 0.0, 1.0, 0.0], [1.0] * 5]


# PPR -------------------------------------------------------------------------------------------------------
def test_ppr_psi_one_always_takes_the_mapped_source_action_with_ambiguous_rho():
    n = 4000
    observation = torch.tensor([[-0.5, -0.01, 0.2, 0.03]], dtype=torch.float64).expand(n, 4)
    ppr = PolicyReuse(hand_source(n), mountain_car_3d_to_2d(), n, epsilon=0.3, psi=1.0, decay=0.9)
    draws = torch.rand((n, 6), generator=torch.Generator().manual_seed(5), dtype=torch.float64)
    action_value = torch.randn((n, 5), generator=torch.Generator().manual_seed(6), dtype=torch.float64)
    action, greedy = ppr.select(action_value, observation, draws)
    x_part, first_alternative = draws[:, 1] < 0.5, draws[:, 2] < 0.5  # u_chi, u_rho
    expected = torch.where(x_part, torch.where(first_alternative, WEST, SOUTH), torch.where(first_alternative, EAST, NORTH))
    assert torch.equal(action, expected)
    assert torch.equal(greedy, is_greedy(action_value, action))
    for target in (WEST, EAST, SOUTH, NORTH):  # x/y part 1/2 each, rho_A alternative 1/2 each: 1/4, sd 0.007
        assert abs(float((action == target).double().mean()) - 0.25) < 0.03
    random_states = random_mc3d_states(n, seed=7)
    action, _ = PolicyReuse(random_source(n), mountain_car_3d_to_2d(), n, 0.3).select(action_value, random_states, draws)
    source = random_source(n)
    source_action = torch.where(x_part, source.sample(random_states[:, :2], draws[:, 5]),
                                source.sample(random_states[:, 2:], draws[:, 5]))
    rho = torch.tensor([[WEST, SOUTH], [0, 0], [EAST, NORTH]])
    assert torch.equal(action, rho[source_action, (~first_alternative).long()])
    moved = source_action != NEUTRAL
    x_axis = (action == WEST) | (action == EAST)
    assert abs(float(x_axis[moved].double().mean()) - 0.5) < 0.04


def test_ppr_psi_zero_equals_epsilon_greedy_with_the_same_draws():
    n = 2000
    draws = torch.rand((n, 6), generator=torch.Generator().manual_seed(8), dtype=torch.float64)
    action_value = torch.randn((n, 5), generator=torch.Generator().manual_seed(9)).round(decimals=1)  # with ties
    ppr = PolicyReuse(random_source(n), mountain_car_3d_to_2d(), n, epsilon=0.2, psi=0.0)
    action, greedy = ppr.select(action_value, random_mc3d_states(n, seed=10), draws)
    expected_action, expected_greedy = epsilon_greedy(action_value, draws, 0.2)
    assert torch.equal(action, expected_action) and torch.equal(greedy, expected_greedy)


@pytest.mark.parametrize("decay", [0.9, 0.5])
def test_ppr_psi_decays_once_per_finished_episode_of_each_trial(decay):
    trials, episodes = 6, 4
    mdp = RandomMDP(3, trials, n_actions=2, p_terminal=0.3)
    q = LinearQ(trials, 2, mdp.n_features, 1, dtype=torch.float64)
    ppr = PolicyReuse(mdp.onehot_policy(torch.zeros(mdp.n_states, dtype=torch.int64)), identity_mapping(2), trials,
                      epsilon=0.1, psi=1.0, decay=decay)
    trainer = OnlineTrainer(mdp, q, TDLambda(q, "q_lambda", 0.1, 0.9, 0.0), ppr, episodes=episodes, seed=4)
    seen, differed = set(), False
    while not trainer.finished:
        trainer.step()
        assert torch.allclose(ppr.psi, decay ** trainer.episode.to(torch.float64), rtol=1e-12, atol=0.0)
        seen.update(trainer.episode.tolist())
        differed |= bool((ppr.psi != ppr.psi[0]).any())
    assert seen == set(range(episodes + 1)) and differed  # every count reached; trials out of step
    assert torch.allclose(ppr.psi, torch.full((trials,), decay ** episodes, dtype=torch.float64), rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("factory", [lambda: identity_mapping(3), mountain_car_3d_to_2d, mario_drop_enemies])
def test_a_mapping_moved_with_to_has_every_tensor_on_the_new_device(factory):
    mapping = factory()
    tensors = dict(mapping.named_buffers())
    assert {"action_map", "reuse_actions", "reuse_probabilities", "state_cumulative"} <= set(tensors)
    moved = mapping.to("meta")
    assert moved is mapping and all(t.device.type == "meta" for _, t in mapping.named_buffers())
    assert len(dict(mapping.named_buffers())) == len(tensors)
    assert mapping.state_dict() == {}  # constants, not checkpointed state


def test_the_fused_translation_refuses_a_state_map_it_cannot_run():
    from pts_torchrl.modules import InterTaskMapping
    from pts_torchrl.modules.mappings import kernel_mapping

    one = torch.ones(1, dtype=torch.float64)
    custom = InterTaskMapping(state_maps=(lambda obs: obs.flip(-1),), state_probabilities=one,
                              action_map=torch.arange(3), reuse_actions=torch.arange(3)[:, None],
                              reuse_probabilities=torch.ones(3, 1, dtype=torch.float64))
    with pytest.raises(ValueError, match="SelectDims or IdentityState, not CallableStateMap"):
        kernel_mapping(custom, 2)
    assert kernel_mapping(identity_mapping(3), 2).chi_dims.tolist() == [[0, 1]]
    assert kernel_mapping(mountain_car_3d_to_2d(), 2).chi_dims.tolist() == [[0, 1], [2, 3]]
