"""PTSTransform's modes and refusals: a frozen Phi under eval(), static PTS in one call, hints that name the cause."""
from __future__ import annotations

import copy

import pytest
import torch
from torch import nn
from torchrl.collectors import Collector

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.learners import SemiGradientTD
from pts_torchrl.modules import (CallableSourcePolicy, ModulePotential, NeuralTransferShaping, PolicyTransferShaping,
                                 TileCoder, TransferShaping, identity_mapping)
from pts_torchrl.transforms import PTSTransform

RANGES = [(-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.5, 3.5)]
SOURCE = CallableSourcePolicy(lambda obs: torch.softmax(obs[:, 2:] * 20, -1).double(), 2)  # R_pi a probability


def greedy_left(td):
    return td.set("action", torch.zeros(td.shape, dtype=torch.int64))


def rollout(steps: int = 40, cap: int = 14, seed: int = 0):
    """Two copies of random play on Cart Pole: truncations at ``cap`` and falls."""
    env = CartPoleEnv(batch_size=2, seed=seed, max_episode_steps=cap, dtype=torch.float64)
    torch.manual_seed(seed)
    return env.rollout(steps, break_when_any_done=False)


def neural_phi() -> nn.Module:
    torch.manual_seed(1)
    return nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 2)).double()


def expected_f(batch, phi, gamma: float):
    """F = gamma (1 - terminated) Phi(s', a') - Phi(s, a) of a fixed Phi, a' the next step's action or, at a
    truncation, the policy's (greedy_left: 0)."""
    truncated = (batch["next", "done"] & ~batch["next", "terminated"]).squeeze(-1)[:, :-1]
    next_action = torch.where(truncated, 0, batch["action"][:, 1:])
    values = lambda key, a: phi(batch[key][:, :-1]).gather(-1, a[..., None]).squeeze(-1)  # noqa: E731
    discount = gamma * (~batch["next", "terminated"].squeeze(-1)[:, :-1]).double()
    return discount * values(("next", "observation"), next_action) - values("observation", batch["action"][:, :-1])


def test_eval_freezes_phi_and_keeps_shaping_train_resumes_learning():
    batch = rollout()
    first, second, third = batch[:, :12], batch[:, 12:26], batch[:, 26:]
    pts = PTSTransform(NeuralTransferShaping(SOURCE, identity_mapping(2), neural_phi(), 0.9,
                                             optimizer=lambda p: torch.optim.SGD(p, lr=0.5)), policy=greedy_left)
    pts(first)
    learned = copy.deepcopy(pts.shaping.phi.module)
    pts.eval()
    frozen = pts(second)["next", "shaping"].squeeze(-1)
    assert all(torch.equal(p, q) for p, q in zip(pts.shaping.phi.module.parameters(), learned.parameters()))
    assert not pts.shaping.training and frozen.ne(0).all()
    joined = torch.cat([first[:, -1:], second], 1)  # the held-back step is shaped with the second batch
    torch.testing.assert_close(frozen, expected_f(joined, learned, 0.9), rtol=0, atol=1e-12)
    pts.train()
    pts(third)
    assert not all(torch.equal(p, q) for p, q in zip(pts.shaping.phi.module.parameters(), learned.parameters()))


def test_eval_freezes_a_linear_phi_and_its_traces():
    coder = TileCoder(4, 4, RANGES)
    pts = PTSTransform(PolicyTransferShaping(SOURCE, identity_mapping(2), 2, coder.n_features, coder.n_tilings, 0.2,
                                             0.9, 0.8, encoder=coder, dtype=torch.float64), policy=greedy_left)
    batch = rollout()
    pts(batch[:, :15])
    weight, traces = pts.shaping.phi.weight.clone(), copy.deepcopy(pts.shaping.learner.traces.state_dict())
    pts.eval()
    assert pts(batch[:, 15:])["next", "shaping"].ne(0).any()
    assert torch.equal(pts.shaping.phi.weight, weight)
    assert all(torch.equal(v, traces[k]) for k, v in pts.shaping.learner.traces.state_dict().items())


def test_a_learner_passed_in_gives_the_same_f_as_the_configured_one():
    batch, phi = rollout(), neural_phi()
    configured = PTSTransform(NeuralTransferShaping(SOURCE, identity_mapping(2), copy.deepcopy(phi), 0.9,
                                                    optimizer=lambda p: torch.optim.SGD(p, lr=0.5)), policy=greedy_left)
    head = ModulePotential(copy.deepcopy(phi))
    learner = SemiGradientTD(head, "sarsa", 0.9, optimizer=lambda p: torch.optim.SGD(p, lr=0.5))
    passed = PTSTransform(TransferShaping(SOURCE, identity_mapping(2), head, learner, 0.9, phi_reads="observation"),
                          policy=greedy_left)
    assert torch.equal(configured(batch)["next", "shaping"], passed(batch)["next", "shaping"])


def test_static_pts_is_one_call():
    batch = rollout()
    pts = PTSTransform.static(SOURCE, identity_mapping(2), 0.9, policy=greedy_left)
    r_pi = lambda obs: SOURCE.action_weights(obs.reshape(-1, 4)).reshape(*obs.shape[:-1], 2)  # noqa: E731
    assert batch["next", "terminated"].any() and bool((batch["next", "done"] & ~batch["next", "terminated"]).any())
    assert torch.equal(pts(batch)["next", "shaping"].squeeze(-1), expected_f(batch, r_pi, 0.9))
    with pytest.raises(ValueError, match="policy="):
        PTSTransform.static(SOURCE, identity_mapping(2), 0.9)


def collector(**kwargs):
    return Collector(CartPoleEnv(batch_size=2, seed=0, max_episode_steps=6), None, frames_per_batch=8, total_frames=24,
                     auto_register_policy_transforms=False, **kwargs)


@pytest.mark.filterwarnings("ignore:split_trajs=True produces:UserWarning")  # torchrl's advice, beside the point
@pytest.mark.parametrize("option, hint", [("split_trajs", "split_trajs=False"),
                                          ("reset_at_each_iter", "does not continue the held-back step")])
def test_collector_options_that_break_trajectories_are_named(option, hint):
    coder = TileCoder(1, 2, RANGES)
    pts = PTSTransform(PolicyTransferShaping(SOURCE, identity_mapping(2), 2, coder.n_features, 1, 0.1, 0.99, 0.9,
                                             encoder=coder), policy=greedy_left)
    with pytest.raises(ValueError, match=hint):
        for _ in collector(postproc=pts, **{option: True}):
            pass


def test_a_plain_dqn_loop_with_one_frame_per_batch_runs_with_the_guard():
    from tensordict.nn import TensorDictSequential
    from torchrl.data import LazyTensorStorage, ReplayBuffer
    from torchrl.envs import GymEnv
    from torchrl.modules import MLP, EGreedyModule, QValueActor
    from torchrl.objectives import DQNLoss, SoftUpdate

    torch.manual_seed(0)
    env = GymEnv("CartPole-v1", max_episode_steps=8)
    spec = env.action_spec_unbatched
    actor = QValueActor(MLP(in_features=4, out_features=2, num_cells=[8]), in_keys=["observation"], spec=spec)
    policy = TensorDictSequential(actor, EGreedyModule(spec, 0.5, 0.1, 30))
    pts = PTSTransform(NeuralTransferShaping(SOURCE, identity_mapping(2), MLP(in_features=4, out_features=2,
                                                                              num_cells=[8]), 0.99), policy=policy)
    collector = Collector(env, policy, frames_per_batch=1, total_frames=30, postproc=pts,
                          auto_register_policy_transforms=False)
    buffer = ReplayBuffer(storage=LazyTensorStorage(100), batch_size=4)
    loss = DQNLoss(actor, action_space=spec, delay_value=True)
    optimizer, target = torch.optim.Adam(loss.parameters(), lr=1e-2), SoftUpdate(loss, tau=0.1)
    before, empty = [p.clone() for p in actor.parameters()], 0
    for batch in collector:
        if batch.shape[-1] == 0:  # the first batch (T = 1) is empty; batch.numel() would say 1
            empty += 1
            continue
        buffer.extend(batch.reshape(-1))
        optimizer.zero_grad()
        loss(buffer.sample())["loss"].backward()
        optimizer.step()
        target.step()
    collector.shutdown()
    assert empty == 1 and len(buffer) == 29 and buffer[:]["next", "done"].any()
    assert not all(torch.equal(p, q) for p, q in zip(actor.parameters(), before))


def test_a_collector_that_extends_its_own_buffer_is_refused_with_what_to_do():
    from torchrl.data import LazyTensorStorage, ReplayBuffer

    pts = PTSTransform.static(SOURCE, identity_mapping(2), 0.9, policy=greedy_left)
    with pytest.raises(ValueError, match=r"extend the buffer yourself"):
        for _ in collector(postproc=pts, replay_buffer=ReplayBuffer(storage=LazyTensorStorage(50))):
            pass
