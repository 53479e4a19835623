"""No host syncs in a step: every module's forward and update run on the ``meta`` device.

A meta tensor has no data, so anything that reads a value on the host (``.item()``, ``bool()``, ``.tolist()``,
``.cpu()``, ``torch.equal``, masked indexing) raises there: a step that runs on ``meta`` runs on a GPU without
stalling it. Off the CPU the value checks are device-side asserts; on the CPU (tests/modules/test_api_checks.py)
they keep their messages.
"""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import (EpsilonGreedy, GreedySourcePolicy, LinearQ, NeuralTransferShaping, PolicyReuse,
                                 PolicyTransferShaping, TabularEncoder, TileCoder, identity_mapping)
from pts_torchrl.transforms import PTSTransform

B, A = 3, 2
RANGES = [(-2.4, 2.4), (-3.0, 3.0), (-0.21, 0.21), (-3.5, 3.5)]
META = torch.device("meta")


def meta(*shape, dtype=torch.float32) -> torch.Tensor:
    return torch.empty(*shape, dtype=dtype, device=META)


def test_meta_tensors_refuse_host_reads():
    x = meta(3)
    for read in (lambda: x.sum().item(), lambda: bool(x.any()), lambda: x.tolist(), lambda: x.cpu(),
                 lambda: torch.equal(x, x), lambda: x[x > 0]):
        with pytest.raises((RuntimeError, NotImplementedError)):
            read()


def coder_and_source():
    coder = TileCoder(4, 4, RANGES)
    source = GreedySourcePolicy(coder, LinearQ(B, A, coder.n_features, coder.n_tilings, dtype=torch.float64))
    return coder, source


def test_tile_coder_linear_q_and_its_td_update_run_on_meta():
    coder, _ = coder_and_source()
    q = LinearQ(B, A, coder.n_features, coder.n_tilings, dtype=torch.float64)
    learner = TDLambda(q, "q_lambda", alpha=0.1, gamma=0.99, lmbda=0.9)
    coder, learner = coder.to(META), learner.to(META)
    features, next_features = coder.indices(meta(B, 4)), coder.indices(meta(B, 4))
    assert features.device == META and features.shape == (B, 4)
    values = q.values(next_features)
    action, no = torch.zeros(B, dtype=torch.int64, device=META), torch.zeros(B, dtype=torch.bool, device=META)
    delta = learner.update(features, action, meta(B), values, action, ~no, no, no)
    assert delta.device == META and q.value(features, action).shape == (B,)
    assert TabularEncoder(7).indices(torch.zeros(B, dtype=torch.int64, device=META)).device == META


@pytest.mark.parametrize("make", ["egreedy", "ppr"])
def test_exploration_runs_on_meta(make):
    _, source = coder_and_source()
    module = EpsilonGreedy(0.1) if make == "egreedy" else PolicyReuse(source, identity_mapping(A), epsilon=0.1, psi=0.5)
    module = module.to(META)
    td = module(TensorDict({"action_value": meta(B, A), "observation": meta(B, 4)}, batch_size=[B], device=META))
    assert td["action"].device == META and td["greedy"].shape == (B,)
    if make == "ppr":
        module.end_episodes(torch.ones(B, dtype=torch.bool, device=META))
        module.anneal(TensorDict({"next": {"done": torch.ones(B, 1, dtype=torch.bool, device=META)}}, batch_size=[B]))
    module.step(5)


def shaping_module(kind: str):
    coder, source = coder_and_source()
    if kind == "linear":
        return PolicyTransferShaping(source, identity_mapping(A), B, coder.n_features, coder.n_tilings, 0.1, 0.99, 0.9,
                                     encoder=coder, dtype=torch.float64)
    return NeuralTransferShaping(source, identity_mapping(A), nn.Linear(4, A), 0.99,
                                 optimizer=lambda p: torch.optim.SGD(p, lr=0.1))


@pytest.mark.parametrize("kind", ["linear", "neural"])
def test_pts_shaping_and_phi_update_run_on_meta(kind):
    pts = shaping_module(kind).to(META)
    action, no = torch.zeros(B, dtype=torch.int64, device=META), torch.zeros(B, dtype=torch.bool, device=META)
    shaping = pts.shaping(None, action, meta(B, 4), None, action, meta(B, 4), no, no)
    assert shaping.device == META and shaping.shape == (B,)


@pytest.mark.parametrize("kind", ["linear", "neural"])
def test_the_transform_runs_on_meta(kind):
    pts = PTSTransform(shaping_module(kind), policy=lambda td: td.set("action", torch.zeros(td.shape, dtype=torch.int64,
                                                                                             device=td.device)))
    pts = pts.to(META)

    def batch(steps: int) -> TensorDict:
        flags = torch.zeros(B, steps, 1, dtype=torch.bool, device=META)
        return TensorDict({"observation": meta(B, steps, 4), "action": torch.zeros(B, steps, dtype=torch.int64, device=META),
                           "next": {"observation": meta(B, steps, 4), "reward": meta(B, steps, 1), "terminated": flags,
                                    "done": flags}}, batch_size=[B, steps], device=META)

    first, second = pts(batch(4)), pts(batch(4))
    assert first.batch_size == (B, 3) and second.batch_size == (B, 4)
    assert second["next", "shaping"].device == META and second["next", "reward"].shape == (B, 4, 1)
