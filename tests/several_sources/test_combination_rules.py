"""Each combination rule of several sources against a hand-computed step (docs/several_sources.md)."""
from __future__ import annotations

import torch

from pts_torchrl.modules import CallableSourcePolicy, EpsilonGreedy, LinearQ, PolicyTransferShaping, identity_mapping
from pts_torchrl.modules.ensemble import EnsembleLearner, EnsembleQ, EnsembleShaping
from pts_torchrl.modules.mappings import mountain_car_3d_to_2d_single
from pts_torchrl.modules.policy_library import PolicyLibraryReuse
from pts_torchrl.modules.source_set import MeanSourcePolicy
from pts_torchrl.modules.transition import Transition
from pts_torchrl.modules.voting import VotingBehaviour, majority_vote, rank_vote, sum_vote
from pts_torchrl.learners import TDLambda


def fixed(*probabilities):
    """A source giving the same action probabilities in every state."""
    row = torch.tensor([probabilities], dtype=torch.float64)
    return CallableSourcePolicy(lambda obs: row.expand(obs.shape[0], len(probabilities)), len(probabilities))


# values [K = 3, B = 1, A = 3]
VALUES = torch.tensor([[[1.0, 0.0, -2.0]], [[0.0, 5.0, 5.0]], [[2.0, 4.0, 3.0]]])


def test_majority_counts_each_learners_greedy_actions():
    # learner 0 votes a0; learner 1 votes a1 and a2 (tied); learner 2 votes a1
    assert majority_vote(VALUES).tolist() == [[1.0, 2.0, 1.0]]


def test_rank_gives_each_action_the_number_ranked_below_it():
    # learner 0: a0 > a1 > a2 -> 2, 1, 0; learner 1: a1 = a2 > a0 -> 0, 1, 1; learner 2: a1 > a2 > a0 -> 0, 2, 1
    assert rank_vote(VALUES).tolist() == [[2.0, 4.0, 2.0]]


def test_sum_adds_min_max_normalised_values():
    # learner 0: (1+2)/3, (0+2)/3, 0 = 1, 2/3, 0; learner 1: 0, 1, 1; learner 2: 0, 1, 1/2
    expected = torch.tensor([[1.0, 2 / 3 + 1 + 1, 0 + 1 + 0.5]], dtype=torch.float64)
    assert torch.allclose(sum_vote(VALUES), expected, rtol=0, atol=1e-15)
    assert sum_vote(torch.zeros(2, 1, 3)).tolist() == [[0.0, 0.0, 0.0]]  # all tied: no vote


def test_voting_behaviour_acts_on_the_vote_and_reports_each_learners_greedy_flag():
    draws = torch.zeros(1, 6)  # u_explore = 0 < epsilon would explore: epsilon 0 here
    action, greedy = VotingBehaviour(EpsilonGreedy(0.0), "rank").select(VALUES, None, draws)
    assert action.tolist() == [1] and greedy.tolist() == [[False], [True], [True]]
    action, _ = VotingBehaviour(EpsilonGreedy(0.0), "sum").select(VALUES, None, torch.zeros(1, 6))
    assert action.tolist() == [1]  # 2.667 beats 1.5 and 1


def test_mean_rule_is_one_phi_on_the_mean_secondary_reward():
    # two sources over 2 actions: R^1 = (1, 0), R^2 = (0.5, 0.5): mean (0.75, 0.25)
    mean = MeanSourcePolicy([(fixed(1.0, 0.0), identity_mapping(2)), (fixed(0.5, 0.5), identity_mapping(2))])
    pts = PolicyTransferShaping(mean, identity_mapping(2), 1, n_features=2, n_active=1, beta=0.5, gamma=1.0, lmbda=0.0)
    x, obs, no = torch.tensor([[0]]), torch.zeros(1, 1), torch.tensor([False])
    # Phi(x, a0) = 0: delta = -0.75 + 1 * Phi(x', a1) - 0 = -0.75; Phi(x, a0) <- 0.5 * -0.75 = -0.375;
    # F = Phi(x', a1) - Phi_t(x, a0) = 0 - 0 = 0 with x' = 1 (another feature)
    f = pts.shaping(x, torch.tensor([0]), obs, torch.tensor([[1]]), torch.tensor([1]), obs, no, no)
    assert f.tolist() == [0.0] and pts.phi.weight[0, 0, 0].item() == -0.375


def test_mean_rule_maps_each_source_through_its_own_mapping():
    obs = torch.tensor([[0.1, 0.2, 0.3, 0.4]])  # MC3D (x, vx, y, vy); actions Neutral, West, East, South, North
    left = fixed(1.0, 0.0, 0.0)  # the 2D source: always Left
    mean = MeanSourcePolicy([(left, mountain_car_3d_to_2d_single("x")), (left, mountain_car_3d_to_2d_single("y"))])
    # x: West -> Left (1); y: South -> Left (1); each 1/2
    assert mean.action_weights(obs).tolist() == [[0.0, 0.5, 0.0, 0.5, 0.0]]


def test_ensemble_learns_each_q_on_its_own_shaping_from_one_transition():
    sources = [fixed(1.0, 0.0), fixed(0.0, 1.0)]
    heads = [LinearQ(1, 2, 2, 1, 0.0, dtype=torch.float64) for _ in sources]
    learner = EnsembleLearner([TDLambda(h, "q_lambda", alpha=0.5, gamma=1.0, lmbda=0.0) for h in heads])
    shaping = EnsembleShaping([PolicyTransferShaping(s, identity_mapping(2), 1, 2, 1, beta=0.5, gamma=1.0, lmbda=0.0,
                                                     static=True) for s in sources])
    x, nx, obs, no = torch.tensor([[0]]), torch.tensor([[1]]), torch.zeros(1, 1), torch.tensor([False])
    a, na = torch.tensor([0]), torch.tensor([1])
    # static F_k = R^k(s', a') - R^k(s, a): source 0: 0 - 1 = -1; source 1: 1 - 0 = +1
    f = shaping.shaping_reward(Transition(x, a, obs, nx, na, obs, no, no, torch.tensor([True])))
    assert f.tolist() == [[-1.0], [1.0]]
    reward = torch.tensor([-1.0]) + f  # the trainer's r [B] + F [K, B]
    q = EnsembleQ(heads)
    delta = learner.update(x, a, reward, q.values(nx), na, torch.ones(2, 1, dtype=torch.bool), no, no)
    # delta_k = r_k + max Q_k(x') - Q_k(x, a0) = r_k: -2 and 0; Q_k(x, a0) += 0.5 delta_k
    assert delta.tolist() == [[-2.0], [0.0]]
    assert q.exact_weight()[0, :, 0, 0].tolist() == [-1.0, 0.0]


def test_library_reuse_prq_softmax_and_gain_by_hand():
    sources = [(fixed(1.0, 0.0), identity_mapping(2)), (fixed(0.0, 1.0), identity_mapping(2))]
    draws = torch.tensor([[0.0, 0.99, 0.0]])  # episode 0 -> source 0, episode 1 -> u = 0.99, episode 2 -> u = 0
    ppr = PolicyLibraryReuse(sources, 1, epsilon=0.0, psi=1.0, decay=0.5, selection_draws=draws, tau_step=0.5)
    assert ppr.choice.tolist() == [0]
    assert ppr.select(torch.zeros(1, 2), torch.zeros(1, 1), torch.zeros(1, 6))[0].tolist() == [0]
    ended = torch.tensor([True])
    ppr.record_returns(ended, torch.tensor([-2.0]))  # W = (-2, 0), U = (1, 0)
    ppr.end_episodes(ended)  # psi 0.5; tau = 0.5 x 1: P = softmax(-1, 0) = (0.269, 0.731); u = 0.99 -> source 1
    assert ppr.gain.tolist() == [[-2.0, 0.0]] and ppr.psi.tolist() == [0.5] and ppr.choice.tolist() == [1]
    p0 = torch.exp(torch.tensor(-1.0)) / (torch.exp(torch.tensor(-1.0)) + 1)
    ppr.record_returns(ended, torch.tensor([-4.0]))  # W = (-2, -4), U = (1, 1)
    ppr.end_episodes(ended)  # tau = 1: P(0) = e^-2 / (e^-2 + e^-4) = 0.88; u = 0 -> source 0
    assert ppr.gain.tolist() == [[-2.0, -4.0]] and ppr.choice.tolist() == [0]
    assert abs(float(p0) - 0.2689414) < 1e-6
    ppr.record_returns(ended, torch.tensor([0.0]))  # source 0 again: W_0 = (-2 * 1 + 0) / 2 = -1
    assert ppr.gain.tolist() == [[-1.0, -4.0]] and ppr.uses.tolist() == [[2.0, 1.0]]
