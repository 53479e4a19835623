"""Reading a LinearQ's weights gives its weights: ``q.weight`` and ``q.state_dict()`` are exact mid-episode.

The lazily applied traces keep most of an update pending; ``applied_weight`` holds the rest. Against the dense-trace
reference ``q.weight`` is exact, a saved head loads into a fresh ``LinearQ`` with the learner's values, and a head
saved with its learner resumes bit for bit.
"""
from __future__ import annotations

import io

import numpy as np
import pytest
import torch
from torch import nn

from pts_torchrl.modules import LinearQ

from dense_reference import DenseTDLambda
from test_td_lambda import make, random_transitions

BATCH = 3


def learn(q, learner, data, steps: range, dense=None):
    """Apply ``data``'s transitions ``steps`` to ``learner`` (and to the dense references, one per trial)."""
    for t in steps:
        done = data["terminated"][t] | data["truncated"][t]
        x_next = np.where(done[:, None], data["x_final"][t], data["x"][t + 1])
        learner.update(torch.from_numpy(data["x"][t]), torch.from_numpy(data["a"][t]), torch.from_numpy(data["r"][t]),
                       q.values(torch.from_numpy(x_next)), torch.from_numpy(data["a"][t + 1]),
                       torch.from_numpy(data["greedy"][t]), torch.from_numpy(data["terminated"][t]),
                       torch.from_numpy(done))
        for b, ref in enumerate(dense or []):
            ref.update(data["x"][t, b], data["a"][t, b], data["r"][t, b], ref.values(x_next[b]), data["a"][t + 1, b],
                       data["greedy"][t, b], data["terminated"][t, b], done[b])


def mid_episode(data, steps: int) -> int:
    """The first step from ``steps`` on after which no trial's episode ends (traces pending in every trial)."""
    ended = data["terminated"] | data["truncated"]
    while ended[steps - 3:steps].any():
        steps += 1
    return steps


@pytest.mark.parametrize("backend", ["kernels", "torch"])
@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
def test_weight_and_a_saved_head_are_exact_mid_episode(algorithm, backend):
    q, learner = make(BATCH, algorithm)
    learner.traces.backend = backend
    dense = [DenseTDLambda(3, 18, -0.5, algorithm, 0.1 / 3, 0.95, 0.9, 1e-3) for _ in range(BATCH)]
    data = random_transitions(700, BATCH)
    steps = mid_episode(data, 600)
    learn(q, learner, data, range(steps), dense)
    reference = np.stack([ref.w for ref in dense])
    np.testing.assert_allclose(q.weight.numpy(), reference, rtol=1e-12, atol=1e-12)
    stale = np.abs(q.applied_weight.numpy() - reference).max()
    assert stale > 1e-3  # the applied part alone is not the weights
    buffer = io.BytesIO()
    torch.save(q.state_dict(), buffer)
    fresh = LinearQ(BATCH, 3, 18, 3, dtype=torch.float64)
    buffer.seek(0)
    fresh.load_state_dict(torch.load(buffer))
    assert torch.equal(fresh.weight, q.weight) and torch.equal(fresh.applied_weight, q.weight)
    x = torch.from_numpy(data["x"][steps])
    torch.testing.assert_close(fresh.values(x), q.values(x), rtol=0, atol=1e-13)


@pytest.mark.parametrize("backend", ["kernels", "torch"])
def test_a_head_saved_with_its_learner_resumes_bit_for_bit(backend):
    data = random_transitions(400, BATCH, seed=1)
    steps = mid_episode(data, 200)
    runs = []
    for resume in (False, True):
        q, learner = make(BATCH, "q_lambda")
        learner.traces.backend = backend
        learn(q, learner, data, range(steps))
        if resume:
            state = learner.state_dict()
            q, learner = make(BATCH, "q_lambda")
            learner.traces.backend = backend
            learner.load_state_dict(state)
        learn(q, learner, data, range(steps, 400))
        runs.append(q.weight)
    assert torch.equal(runs[0], runs[1])


def test_a_head_held_twice_saves_one_exact_copy_and_writes_work_while_nothing_is_pending():
    q, learner = make(BATCH, "sarsa_lambda")
    q.weight[0, 1, 3] = 2.0  # nothing pending: weight is the applied buffer itself
    assert q.applied_weight[0, 1, 3] == 2.0 and q.weight is q.applied_weight
    learn(q, learner, random_transitions(50, BATCH), range(50))
    parent = nn.Module()
    parent.q, parent.learner = q, learner
    state = parent.state_dict()
    assert state["q.weight"] is state["learner.q.weight"] and not torch.equal(state["q.weight"], state["q.applied_weight"])
    assert list(LinearQ(1, 2, 4, 1).state_dict()) == ["applied_weight", "weight"]


def test_a_state_dict_with_weight_alone_loads_as_the_applied_part():
    """A checkpoint written before ``applied_weight`` existed (its ``weight`` was the applied part) resumes."""
    q, learner = make(BATCH, "q_lambda")
    data = random_transitions(100, BATCH)
    learn(q, learner, data, range(60))
    old = {k.replace("q.applied_weight", "q.weight"): v for k, v in learner.state_dict().items() if k != "q.weight"}
    q2, learner2 = make(BATCH, "q_lambda")
    learner2.load_state_dict(old)
    assert torch.equal(q2.applied_weight, q.applied_weight) and torch.equal(q2.weight, q.weight)
