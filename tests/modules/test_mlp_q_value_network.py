"""BatchedMLPQ as a TorchRL value network: any batch, QValueActor, DQNLoss(delay_value=True) and SoftUpdate."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.modules import QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.modules import BatchedMLPQ, EpsilonGreedy

PIPELINE_DOC = Path(__file__).resolve().parents[2] / "docs" / "torchrl_pipeline.md"
RANGES = [(-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.0, 3.0)]


def mlp_q(trials: int, seed: int = 0) -> BatchedMLPQ:
    return BatchedMLPQ(trials, 4, 2, hidden=(8, 8), ranges=RANGES, dtype=torch.float64,
                       generator=torch.Generator().manual_seed(seed))


def collected(trials: int, frames: int = 64):
    """A ``[4, 16]`` collector batch of a 4-copy Cart Pole, acting epsilon-greedily on ``mlp_q(trials)``."""
    env = CartPoleEnv(batch_size=4, seed=0, dtype=torch.float64, start="uniform")
    spec = env.action_spec_unbatched
    actor = QValueActor(mlp_q(trials), spec=spec)
    policy = TensorDictSequential(actor, EpsilonGreedy(0.3, spec=spec, generator=torch.Generator().manual_seed(1)))
    collector = Collector(env, policy, frames_per_batch=frames, total_frames=frames,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    collector.shutdown()
    return actor, spec, batch


def leaves(params) -> dict:
    return {key: value.data for key, value in params.items(True, True)}


def distance(a, b) -> float:
    """The largest elementwise difference of two parameter TensorDicts of one structure."""
    a, b = leaves(a), leaves(b)
    assert a.keys() == b.keys()
    return max(float((a[k] - b[k]).abs().max()) for k in a)


def test_a_shared_network_serves_any_batch_as_its_per_step_calls():
    q, generator = mlp_q(1), torch.Generator().manual_seed(2)
    obs = torch.randn((3, 5, 4), generator=generator, dtype=torch.float64)
    per_step = torch.stack([torch.stack([q.values(obs[i, t][None])[0] for t in range(5)]) for i in range(3)])
    torch.testing.assert_close(q.values(obs), per_step)
    torch.testing.assert_close(q.values(obs.reshape(15, 4)), per_step.reshape(15, 2))
    torch.testing.assert_close(q.values(obs[1, 2]), per_step[1, 2])  # unbatched
    action = torch.randint(0, 2, (3, 5), generator=generator)
    torch.testing.assert_close(q.value(obs, action), per_step.gather(-1, action[..., None])[..., 0])


def test_per_trial_networks_over_a_collector_batch_equal_the_per_step_calls():
    actor, _, batch = collected(4)
    q = actor[0]
    assert batch.batch_size == (4, 16) and batch["action_value"].shape == (4, 16, 2)
    per_step = torch.stack([q.values(batch["observation"][:, t]) for t in range(16)], 1)
    torch.testing.assert_close(q.values(batch["observation"]), per_step)
    torch.testing.assert_close(batch["action_value"], per_step)  # what the collector's per-step policy wrote
    single = mlp_q(1)
    for p, p_all in zip(single.parameters(), q.parameters()):
        p.data.copy_(p_all.data[2:3])
    torch.testing.assert_close(single.values(batch["observation"][2]), per_step[2])  # trial 2 is its own network
    with pytest.raises(ValueError, match=r"observations must be \[4, \*rest, 4\], got \[64, 4\].*batch_size=1"):
        q.values(batch["observation"].reshape(64, 4))
    with pytest.raises(ValueError, match=r"observations must be \[\*batch, 4\], got \[64, 3\]"):
        single.values(torch.zeros(64, 3, dtype=torch.float64))


@pytest.mark.parametrize("trials", [1, 4])
def test_a_dqn_loss_step_on_a_replay_sample_reaches_the_parameters_and_lowers_the_loss(trials):
    actor, spec, batch = collected(trials)
    q = actor[0]
    buffer = ReplayBuffer(storage=LazyTensorStorage(1000), batch_size=32)
    if trials == 1:
        buffer.extend(batch.reshape(-1))
    else:
        buffer.extend(batch.transpose(0, 1))  # one step of every copy per item
    torch.manual_seed(3)
    sample = buffer.sample() if trials == 1 else buffer.sample().transpose(0, 1)
    assert sample.batch_size == ((32,) if trials == 1 else (4, 32))
    loss = DQNLoss(actor, action_space=spec, delay_value=True)
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-2)
    losses = []
    for _ in range(30):
        optimizer.zero_grad()
        value = loss(sample)["loss"]
        value.backward()
        if not losses:
            grads = [p.grad for p in q.parameters()]
            assert all(g is not None and bool((g.flatten(1) != 0).any(1).all()) for g in grads)  # every trial's
        losses.append(value.item())
        optimizer.step()
    assert losses[-1] < 0.75 * losses[0]


def test_the_target_network_is_a_distinct_copy_that_soft_update_moves():
    actor, spec, batch = collected(1)
    q, tau = actor[0], 0.25
    loss = DQNLoss(actor, action_space=spec, delay_value=True)
    updater = SoftUpdate(loss, tau=tau)
    online, target = loss.value_network_params, loss.target_value_network_params
    start = target.clone()
    assert distance(online, target) == 0.0
    assert not {v.data_ptr() for v in leaves(online).values()} & {v.data_ptr() for v in leaves(target).values()}
    optimizer = torch.optim.SGD(loss.parameters(), lr=0.1)
    loss(batch.reshape(-1))["loss"].backward()
    optimizer.step()
    assert distance(start, target) == 0.0 and distance(online, target) > 1e-4  # learning moves the online net only
    updater.step()
    expected = start.apply(lambda t, o: (1 - tau) * t + tau * o, online.data)
    assert distance(target, expected) < 1e-12 and distance(online, target) > 1e-4
    assert q.weights[0].data_ptr() == online["module", "0", "weights", "0"].data_ptr()
    with target.to_module(actor):  # the target's values are the copy's, not the online network's
        target_values = actor(batch.clone())["action_value"]
    with expected.to_module(actor):
        torch.testing.assert_close(target_values, actor(batch.clone())["action_value"])
    assert not torch.allclose(target_values, actor(batch.clone())["action_value"])


def test_the_pipeline_doc_example_runs_and_learns():
    torch.set_num_threads(1)
    text = PIPELINE_DOC.read_text()
    block = re.search(r"## `BatchedMLPQ` as the value network.*?```python\n(.*?)```", text, flags=re.S).group(1)
    namespace: dict = {}
    exec(compile(block, str(PIPELINE_DOC), "exec"), namespace)
    net, buffer, loss = namespace["net"], namespace["buffer"], namespace["loss"]
    assert len(buffer) == 640 and buffer.sample().batch_size == (64,)
    assert all(p.grad is not None and bool(p.grad.any()) for p in net.parameters())
    assert distance(loss.value_network_params, loss.target_value_network_params) > 0.0
