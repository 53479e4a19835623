"""Source policies from a TorchRL actor or any action-value module, and from a saved artifact, for any batch."""
from __future__ import annotations

import pytest
import torch
from torch import nn
from torchrl.data import Categorical
from torchrl.modules import QValueActor

from pts_torchrl.modules import (ActorSourcePolicy, GreedySourcePolicy, LinearQ, PolicyReuse, TileCoder,
                                 artifact_source_policy, identity_mapping, save_source_policy)


def test_a_qvalue_actor_is_a_greedy_source_policy():
    net = nn.Sequential(nn.Linear(4, 16), nn.Tanh(), nn.Linear(16, 3))
    actor = QValueActor(net, in_keys=["observation"], spec=Categorical(3))
    policy = ActorSourcePolicy(actor, n_actions=3)
    obs = torch.randn(64, 4, generator=torch.Generator().manual_seed(0))
    greedy = net(obs).argmax(-1)
    assert torch.equal(policy.action_weights(obs), nn.functional.one_hot(greedy, 3).double())
    assert torch.equal(policy.sample(obs, torch.rand(64)), greedy)
    ppr = PolicyReuse(policy, identity_mapping(3), epsilon=0.0, psi=1.0)
    assert torch.equal(ppr.select(torch.zeros(64, 3), obs, torch.rand(64, 6))[0], greedy)


def test_ties_of_a_plain_module_all_count_and_bad_shapes_are_refused():
    policy = ActorSourcePolicy(lambda obs: torch.zeros(obs.shape[0], 2), n_actions=2)
    assert torch.equal(policy.action_weights(torch.zeros(3, 1)), torch.ones(3, 2, dtype=torch.float64))
    with pytest.raises(ValueError, match=r"action values \[B, 3\]"):
        ActorSourcePolicy(lambda obs: torch.zeros(obs.shape[0], 2), n_actions=3).action_weights(torch.zeros(3, 1))


def test_an_artifact_trial_acts_as_the_saved_policy_on_any_batch(tmp_path):
    coder = TileCoder(4, 5, [(-1.0, 1.0), (-2.0, 2.0)])
    q = LinearQ(3, n_actions=2, n_features=coder.n_features, n_active=4)
    q.weight.normal_(generator=torch.Generator().manual_seed(1))
    saved = GreedySourcePolicy(coder, q)
    path = save_source_policy(tmp_path / "source.pt", saved, source_env="toy", episodes=2, seed=0)
    obs = torch.rand(10, 2, generator=torch.Generator().manual_seed(2)) * 2 - 1
    for trial in range(3):
        loaded = artifact_source_policy(path, trial, expected_env="toy")
        every_trial = torch.stack([saved.action_weights(row.expand(3, 2))[trial] for row in obs])
        assert torch.equal(loaded.action_weights(obs), every_trial)
    with pytest.raises(ValueError, match="trials 0..2"):
        artifact_source_policy(path, 3)
