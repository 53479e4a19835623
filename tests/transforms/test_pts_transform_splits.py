"""PTSTransform in a user's collector: the same shaped rewards and trajectories for any ``frames_per_batch``.

The collector's exploring policy draws from torch's global generator at every step; the transform draws nothing
(a' at a truncation is the policy's greedy action), so where a batch ends cannot move a draw. Before that choice,
16 vs 5 frames per batch gave 69 of 95 differing F on ``GymEnv`` and 32 of 94 on ``SerialEnv(2)`` here.
"""
from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.envs import GymEnv, SerialEnv
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import MLP, EGreedyModule, QValueActor

from pts_torchrl.modules import (ActorSourcePolicy, NeuralTransferShaping, PolicyTransferShaping, TileCoder,
                                 identity_mapping)
from pts_torchrl.transforms import PTSTransform

CAP, FRAMES = 12, 96  # episodes truncated at 12 steps; random actions also end some by a fall
RANGES = [(-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.5, 3.5)]


def make_env(kind: str):
    if kind == "gym":
        return GymEnv("CartPole-v1", max_episode_steps=CAP)
    return SerialEnv(2, lambda: GymEnv("CartPole-v1", max_episode_steps=CAP))


def q_actor(spec) -> QValueActor:
    return QValueActor(MLP(in_features=4, out_features=2, num_cells=[16]), in_keys=["observation"], spec=spec)


def make_shaping(phi: str, source, copies: int):
    if phi == "neural":
        return NeuralTransferShaping(source, identity_mapping(2), MLP(in_features=4, out_features=2, num_cells=[16]),
                                     0.99, optimizer=lambda p: torch.optim.SGD(p, lr=0.1))
    coder = TileCoder(4, 4, RANGES)
    return PolicyTransferShaping(source, identity_mapping(2), copies, coder.n_features, coder.n_tilings, 0.1, 0.99,
                                 0.9, encoder=coder, dtype=torch.float64)


def collect(kind: str, phi: str, frames_per_batch: int):
    """Every shaped batch of one run, concatenated along time, with the same seeds whatever the split."""
    torch.manual_seed(0)
    env = make_env(kind)
    env.set_seed(0)
    spec = env.action_spec_unbatched
    source = ActorSourcePolicy(q_actor(spec), n_actions=2)
    policy = TensorDictSequential(q_actor(spec), EGreedyModule(spec, 0.5, 0.5, 1))  # explores: global draws
    pts = PTSTransform(make_shaping(phi, source, 1 if kind == "gym" else 2), policy=policy)
    collector = Collector(env, policy, frames_per_batch=frames_per_batch, total_frames=FRAMES, postproc=pts,
                          auto_register_policy_transforms=False)
    batches = list(collector)
    collector.shutdown()
    return torch.cat(batches, -1)


@pytest.mark.parametrize("phi", ["neural", "linear"])
@pytest.mark.parametrize("kind, splits", [("gym", [16, 3, 1, 32]), ("serial", [16, 6, 2])])
def test_shaped_rewards_and_trajectories_are_the_same_for_any_frames_per_batch(kind, splits, phi):
    runs = [collect(kind, phi, frames) for frames in splits]
    first = runs[0]
    steps = FRAMES // (1 if kind == "gym" else 2) - 1  # the last step waits for an a' that never comes
    assert first.shape[-1] == steps
    truncated = first["next", "truncated"] & ~first["next", "terminated"]
    assert bool(truncated.any()) and bool(first["next", "terminated"].any())  # both kinds of episode end
    assert first["next", "shaping"].ne(0).double().mean() > 0.5
    for run in runs[1:]:
        assert run.shape == first.shape
        for key in ("observation", "action", ("next", "observation"), ("next", "shaping"), ("next", "reward"),
                    ("next", "unshaped_reward"), ("next", "done")):
            assert torch.equal(run[key], first[key]), key


def test_a_prime_at_a_truncation_is_the_policys_greedy_action():
    seen = []

    def policy(td):
        seen.append(exploration_type())
        return td.set("action", td["observation"][..., 0].gt(0).long())

    env = GymEnv("CartPole-v1", max_episode_steps=3)
    env.set_seed(0)
    torch.manual_seed(0)
    source = ActorSourcePolicy(q_actor(env.action_spec_unbatched), n_actions=2)
    batch = env.rollout(10, break_when_any_done=False)
    pts = PTSTransform(make_shaping("neural", source, 1), policy=policy)
    expected = PTSTransform(make_shaping("neural", source, 1), truncates=False)
    expected.shaping.load_state_dict(pts.shaping.state_dict())
    given = batch.clone()
    next_action = torch.cat([batch["action"][1:], batch["action"][-1:]])
    truncated = batch["next", "truncated"].squeeze(-1)
    greedy = batch["next", "observation"][..., 0].gt(0).long()
    given.set(("next", "action"), torch.where(truncated[:, None], torch.nn.functional.one_hot(greedy, 2), next_action))
    assert truncated[:-1].any()
    assert torch.equal(pts(batch)["next", "shaping"], expected(given)["next", "shaping"])
    assert seen == [ExplorationType.DETERMINISTIC]  # one call for the batch, greedy
