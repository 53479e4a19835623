"""EpsilonGreedy and PolicyReuse as drop-ins for TorchRL's EGreedyModule: specs, exploration type, devices, annealing."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import GymEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import EGreedyModule

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.modules import CallableSourcePolicy, EpsilonGreedy, PolicyReuse, identity_mapping

PUSH_RIGHT = CallableSourcePolicy(lambda obs: torch.tensor([0.0, 1.0], device=obs.device).expand(obs.shape[0], 2), 2)


def q_module() -> TensorDictModule:
    linear = nn.Linear(4, 2)
    with torch.no_grad():
        linear.weight.zero_()
        linear.bias.copy_(torch.tensor([1.0, 0.0]))  # Q prefers action 0 everywhere
    return TensorDictModule(linear, in_keys=["observation"], out_keys=["action_value"])


def td(action_value: torch.Tensor) -> TensorDict:
    batch = action_value.shape[:-1]
    return TensorDict({"action_value": action_value, "observation": torch.zeros(*batch, 4, device=action_value.device)},
                      batch_size=batch, device=action_value.device)


@pytest.mark.parametrize("module", [EpsilonGreedy(1.0), PolicyReuse(PUSH_RIGHT, identity_mapping(2), epsilon=1.0)])
def test_a_deterministic_exploration_type_gives_the_argmax_of_q(module):
    action_value = torch.tensor([[0.0, 3.0], [2.0, 1.0]]).expand(5, 2, 2)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = module(td(action_value))
    assert torch.equal(out["action"], action_value.argmax(-1)) and bool(out["greedy"].all())
    explored = module(td(action_value))  # RANDOM (the default): epsilon 1 or psi 1 leave the argmax
    assert explored["action"].shape == (5, 2) and not torch.equal(explored["action"], action_value.argmax(-1))


def test_policy_reuse_acts_through_gyms_one_hot_spec_unbatched():
    env = GymEnv("CartPole-v1")
    env.set_seed(0)
    ppr = PolicyReuse(PUSH_RIGHT, identity_mapping(2), epsilon=0.0, psi=1.0, spec=env.action_spec)
    rollout = env.rollout(8, TensorDictSequential(q_module(), ppr))
    assert rollout["action"].shape == (rollout.batch_size[0], 2) and rollout["action"].dtype == env.action_spec.dtype
    assert bool((rollout["action"].argmax(-1) == 1).all())  # every step pushes right, as PPR asked
    assert bool((rollout["next", "observation"][:, 1] > rollout["observation"][:, 1]).all())  # the cart speeds up
    with pytest.raises(ValueError, match="spec has 2 actions, action_value has 3"):
        PolicyReuse(PUSH_RIGHT, identity_mapping(2), spec=env.action_spec)(td(torch.zeros(3)))


def test_epsilon_greedy_writes_the_categorical_spec_of_a_batched_env():
    env = CartPoleEnv(batch_size=3, seed=0)
    rollout = env.rollout(4, TensorDictSequential(q_module(), EpsilonGreedy(0.0, spec=env.action_spec)))
    assert rollout["action"].shape == (3, 4) and bool((rollout["action"] == 0).all())


def test_draws_follow_the_input_device():
    values = torch.zeros(6, 2, device="meta")  # a draw on any other device would fail here
    out = EpsilonGreedy(0.5, device="meta")(td(values))
    assert out["action"].device.type == "meta" and out["action"].shape == (6,)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a second device (CUDA)")
def test_policy_reuse_draws_on_the_inputs_gpu():
    ppr = PolicyReuse(PUSH_RIGHT, identity_mapping(2, device="cuda"), epsilon=0.1, device="cuda")
    out = ppr(td(torch.zeros(6, 2, device="cuda")))
    assert out["action"].device.type == "cuda" and bool((out["action"] == 1).all())


def test_epsilon_anneals_by_step_as_in_egreedy_module():
    ours = EpsilonGreedy(1.0, eps_end=0.1, annealing_num_steps=50)
    theirs = EGreedyModule(None, eps_init=1.0, eps_end=0.1, annealing_num_steps=50)
    for frames in (1, 7, 30, 40):
        ours.step(frames)
        theirs.step(frames)
        assert abs(float(ours.epsilon) - float(theirs.eps)) < 1e-6
    assert float(ours.epsilon) == pytest.approx(0.1)


@pytest.mark.parametrize("batch_size", [None, 3])
def test_psi_decays_once_per_finished_episode_inside_a_collector(batch_size):
    env = CartPoleEnv(batch_size=3, seed=0, max_episode_steps=8)
    ppr = PolicyReuse(PUSH_RIGHT, identity_mapping(2), batch_size, epsilon=0.0, psi=1.0, decay=0.9,
                      spec=env.action_spec)
    collector = Collector(env, TensorDictSequential(q_module(), ppr), frames_per_batch=30, total_frames=90,
                          auto_register_policy_transforms=False)
    ended = torch.zeros(3)
    for batch in collector:
        ppr.anneal(batch)
        ended += batch["next", "done"].reshape(3, -1).sum(-1)
    collector.shutdown()
    assert ended.sum() >= 9
    expected = 0.9 ** (ended if batch_size else ended.sum())
    torch.testing.assert_close(ppr.psi, expected.double())


@pytest.mark.parametrize("make", [lambda spec: EpsilonGreedy(1.0, eps_end=0.1, annealing_num_steps=50, spec=spec),
                                  lambda spec: PolicyReuse(PUSH_RIGHT, identity_mapping(2), epsilon=1.0, eps_end=0.1,
                                                           annealing_num_steps=50, spec=spec)])
def test_with_a_spec_epsilon_has_egreedy_modules_dtype(make):
    spec = CartPoleEnv(batch_size=2).action_spec_unbatched
    ours, theirs = make(spec), EGreedyModule(spec, eps_init=1.0, eps_end=0.1, annealing_num_steps=50)
    assert ours.epsilon.dtype == theirs.eps.dtype == torch.float32 and make(None).epsilon.dtype == torch.float64
    for frames in (1, 7, 30):
        ours.step(frames)
        theirs.step(frames)
        assert abs(float(ours.epsilon) - float(theirs.eps)) < 1e-6
