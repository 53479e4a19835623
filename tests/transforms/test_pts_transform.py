"""PTSTransform over collector batches gives exactly the online trainer's F; shapes, dtypes and clear errors."""
from __future__ import annotations

import copy

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import TransformedEnv

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.learners import WatkinsQLambda
from pts_torchrl.modules import (CallableSourcePolicy, EpsilonGreedy, LinearQ, NeuralTransferShaping,
                                 PolicyTransferShaping, TileCoder, identity_mapping)
from pts_torchrl.trainers import ClassicControlTask, OnlineTrainer
from pts_torchrl.transforms import PTSTransform

RANGES = [(-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.5, 3.5)]
TRIALS, STEPS = 4, 80
SOURCE = CallableSourcePolicy(lambda obs: torch.stack([obs[:, 2] < 0, obs[:, 2] >= 0], -1).double(), 2)


def make_shaping(kind: str, coder: TileCoder, phi: nn.Module):
    if kind == "linear":
        return PolicyTransferShaping(SOURCE, identity_mapping(2), TRIALS, coder.n_features, coder.n_tilings, 0.1, 0.99,
                                     0.9, encoder=coder, dtype=torch.float64)
    return NeuralTransferShaping(SOURCE, identity_mapping(2), copy.deepcopy(phi), 0.99,
                                 optimizer=lambda p: torch.optim.SGD(p, lr=0.05))


def online_trajectory(kind: str, coder: TileCoder, phi: nn.Module):
    """The online trainer's transitions and F, step by step, as a collector batch ``[TRIALS, STEPS]``."""
    env = CartPoleEnv(batch_size=TRIALS, seed=1, dtype=torch.float64, max_episode_steps=25)  # truncations and falls
    q = LinearQ(TRIALS, 2, coder.n_features, coder.n_tilings, dtype=torch.float64)
    shaping = make_shaping(kind, coder, phi)
    if kind == "linear":
        shaping.phi_reads, shaping.encoder = "features", None  # the trainer hands Phi the learner's tile features
    trainer = OnlineTrainer(ClassicControlTask(env, coder), q, WatkinsQLambda(q, 0.05, 0.99, 0.9), EpsilonGreedy(0.2),
                            shaping, episodes=1000, seed=0)
    records = []
    online_shaping = shaping.shaping_reward
    shaping.shaping_reward = lambda transition: records.append((transition, online_shaping(transition))) or records[-1][1]
    for _ in range(STEPS):
        trainer.step()
    stack = lambda i: torch.stack([r[0][i] for r in records], 1)  # noqa: E731
    flag = lambda i: stack(i)[..., None]  # noqa: E731
    batch = TensorDict({"observation": stack(2), "action": stack(1),
                        "next": {"observation": stack(5), "terminated": flag(6), "done": flag(7),
                                 "reward": torch.ones(TRIALS, STEPS, 1), "online_action": stack(4)}},
                       batch_size=[TRIALS, STEPS])
    assert bool((batch["next", "done"] & ~batch["next", "terminated"]).any()) and bool(batch["next", "terminated"].any())
    return batch, torch.stack([r[1] for r in records], 1)


@pytest.mark.parametrize("kind", ["linear", "neural"])
@pytest.mark.parametrize("splits", [[STEPS], [1] * STEPS, [7, 13, 1, 59], [5, 75]])
def test_the_transform_over_collector_batches_gives_the_online_f_exactly(kind, splits):
    coder = TileCoder(4, 4, RANGES)
    phi = nn.Sequential(nn.Linear(4, 8), nn.Tanh(), nn.Linear(8, 2)).double()
    batch, online_f = online_trajectory(kind, coder, phi)
    pts = PTSTransform(make_shaping(kind, coder, phi), policy=lambda td: td.set("action", td["online_action"]))
    outputs = [pts(part) for part in batch.split(splits, dim=1)]
    assert outputs[0].batch_size == (TRIALS, splits[0] - 1)
    assert all(out.batch_size == (TRIALS, size) for out, size in zip(outputs[1:], splits[1:]))
    shaped = torch.cat(outputs, 1)
    assert torch.equal(shaped["next", "shaping"].squeeze(-1), online_f[:, :-1]) and bool(online_f.ne(0).double().mean() > 0.5)
    assert torch.equal(shaped["observation"], batch["observation"][:, :-1])
    assert torch.equal(shaped["next", "unshaped_reward"], torch.ones(TRIALS, STEPS - 1, 1))


def test_leading_shapes_are_flattened_into_copies_and_restored():
    coder = TileCoder(4, 4, RANGES)
    batch, online_f = online_trajectory("linear", coder, None)
    pts = PTSTransform(make_shaping("linear", coder, None), policy=lambda td: td.set("action", td["online_action"]))
    out = pts(batch.reshape(2, 2, STEPS))
    assert out.batch_size == (2, 2, STEPS - 1) and out["next", "reward"].shape == (2, 2, STEPS - 1, 1)
    assert torch.equal(out["next", "shaping"].reshape(TRIALS, -1), online_f[:, :-1])


def cart_pole_collector(batch_size, frames_per_batch: int, total_frames: int, postproc):
    env = CartPoleEnv(batch_size=batch_size, seed=0, max_episode_steps=20)
    return Collector(env, None, frames_per_batch=frames_per_batch, total_frames=total_frames, postproc=postproc)


@pytest.mark.parametrize("batch_size", [[], [3]])
def test_collector_postproc_keeps_the_reward_shape_and_dtype(batch_size):
    coder = TileCoder(4, 4, RANGES)
    copies = batch_size[0] if batch_size else 1
    pts = PTSTransform(PolicyTransferShaping(SOURCE, identity_mapping(2), copies, coder.n_features, coder.n_tilings,
                                             0.1, 0.99, 0.9, encoder=coder),
                       policy=lambda td: td.set("action", torch.zeros(td.shape, dtype=torch.int64)))
    collector = cart_pole_collector(batch_size, 10 * copies, 30 * copies, pts)
    batches = list(collector)
    collector.shutdown()
    assert [b.batch_size for b in batches] == [(*batch_size, n) for n in (9, 10, 10)]
    for b in batches:
        reward, unshaped = b["next", "reward"], b["next", "unshaped_reward"]
        assert reward.shape == (*b.batch_size, 1) and reward.dtype == torch.float32 and unshaped.dtype == torch.float32
        torch.testing.assert_close(reward.double(), unshaped.double() + b["next", "shaping"])
    assert bool(torch.cat([b["next", "shaping"].flatten() for b in batches]).ne(0).any())


def tiny_pts(**kwargs) -> PTSTransform:
    coder = TileCoder(1, 2, RANGES)
    return PTSTransform(PolicyTransferShaping(SOURCE, identity_mapping(2), 2, coder.n_features, 1, 0.1, 0.99, 0.9,
                                              encoder=coder), **{"truncates": False, **kwargs})


def rollout_batch(max_episode_steps: int = 20) -> TensorDict:
    env = CartPoleEnv(batch_size=2, seed=0, max_episode_steps=max_episode_steps)
    return env.rollout(12, break_when_any_done=False)


def test_misuse_is_a_clear_error():
    with pytest.raises(ValueError, match="policy=.*truncates=False"):
        tiny_pts(truncates=True)  # refused at construction, not at the first truncation
    with pytest.raises(RuntimeError, match="postproc"):
        TransformedEnv(CartPoleEnv(batch_size=2), tiny_pts())
    with pytest.raises(RuntimeError, match="replay buffer"):
        ReplayBuffer(storage=LazyTensorStorage(10), transform=tiny_pts())
    batch = rollout_batch()
    with pytest.raises(KeyError, match="'next', 'reward'"):
        tiny_pts()(batch.exclude(("next", "reward")))
    with pytest.raises(ValueError, match="not trajectories in time order"):
        tiny_pts()(batch.reshape(-1)[torch.randperm(24, generator=torch.Generator().manual_seed(0))].reshape(2, 12))
    with pytest.raises(KeyError, match="policy="):
        tiny_pts()(rollout_batch(max_episode_steps=4))
    pts = tiny_pts()
    pts(batch)
    with pytest.raises(ValueError, match="copies"):
        pts(batch[:1])
    with pytest.raises(ValueError, match="last dimension is time"):
        tiny_pts()(batch[:, 0][0])


@pytest.mark.parametrize("encoding", ["next_action", "one_hot"])
def test_given_next_actions_and_one_hot_actions_give_the_same_f(encoding):
    coder = TileCoder(4, 4, RANGES)
    batch, online_f = online_trajectory("linear", coder, None)
    if encoding == "next_action":  # a' of every step given: no policy needed at truncations
        batch.set(("next", "action"), batch["next", "online_action"])
        pts = PTSTransform(make_shaping("linear", coder, None), truncates=False)
    else:
        batch.set("action", nn.functional.one_hot(batch["action"], 2).to(torch.int64))
        pts = PTSTransform(make_shaping("linear", coder, None),
                           policy=lambda td: td.set("action", nn.functional.one_hot(td["online_action"], 2)))
    assert torch.equal(pts(batch)["next", "shaping"].squeeze(-1), online_f[:, :-1])
