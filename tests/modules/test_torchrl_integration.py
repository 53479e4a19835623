"""The modules compose with TorchRL: TensorDictSequential policies, env.rollout and the Collector."""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector

from pts_torchrl.envs import MountainCar3DEnv, MountainCarEnv
from pts_torchrl.modules import (EpsilonGreedy, GreedySourcePolicy, LinearQ, PolicyReuse, TileCoder,
                                 mountain_car_3d_to_2d)

RANGES_2D = [(-1.2, 0.6), (-0.07, 0.07)]


def test_a_tile_coded_epsilon_greedy_policy_drives_rollout_and_collector():
    env = MountainCarEnv(batch_size=4, seed=0)
    coder = TileCoder(14, 10, RANGES_2D)
    q = LinearQ(4, n_actions=3, n_features=coder.n_features, n_active=14, initial_value=-250.0)
    q.weight[:, 2].add_(1.0)  # make Right greedy everywhere
    policy = TensorDictSequential(coder, q, EpsilonGreedy(0.0))
    rollout = env.rollout(30, policy, break_when_any_done=False)
    assert rollout["features"].shape == (4, 30, 14)
    assert bool((rollout["action"] == 2).all()) and bool(rollout["greedy"].all())
    assert torch.allclose(rollout["action_value"][..., 2], torch.tensor(-250.0 + 14.0), atol=1e-3)
    collector = Collector(env, policy, frames_per_batch=4 * 10, total_frames=4 * 20, auto_register_policy_transforms=False)
    batches = [batch for batch in collector]
    collector.shutdown()
    assert len(batches) == 2 and all(bool((b["action"] == 2).all()) for b in batches)


def test_policy_reuse_drives_a_mountain_car_3d_rollout_with_the_2d_source():
    env = MountainCar3DEnv(batch_size=3, seed=1)
    coder_3d = TileCoder(14, 10, RANGES_2D * 2)
    coder_2d = TileCoder(14, 10, RANGES_2D)
    source_q = LinearQ(3, n_actions=3, n_features=coder_2d.n_features, n_active=14)
    source_q.weight[:, 0].add_(1.0)  # the source always pushes Left
    q = LinearQ(3, n_actions=5, n_features=coder_3d.n_features, n_active=14)
    reuse = PolicyReuse(GreedySourcePolicy(coder_2d, source_q), mountain_car_3d_to_2d(), 3, epsilon=0.0, psi=1.0)
    rollout = env.rollout(200, TensorDictSequential(coder_3d, q, reuse), break_when_any_done=False)
    actions = rollout["action"].flatten()
    assert set(actions.tolist()) == {1, 3}  # Left maps to West or South
    assert 0.35 < float((actions == 1).double().mean()) < 0.65
