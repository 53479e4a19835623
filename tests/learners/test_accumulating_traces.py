"""``learner.traces: accumulating`` on the torch path: ``TDLambda(traces="accumulating")`` equals dense float64
accumulating traces and, table for table, the fused engine's building block (kernels/accumulating_traces.py); by
hand; the config's key reaches Q's and Phi's learners, a bad value is a config error, the fused engine refuses it."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.config.yaml_io import ConfigError
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.fused_run import agent_options
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.kernels.accumulating_traces import (
    allocate_accumulating_traces, append, begin, end, trial_traces, visit,
)
from pts_torchrl.learners import TDLambda
from pts_torchrl.learners.accumulating_traces import AccumulatingTraces
from pts_torchrl.modules import LinearQ

from dense_reference import DenseTDLambda
from test_config_reaches_agent import SMALL, _setup
from test_td_lambda import random_transitions

TORCH = ["engine.backend=torch", "target.learner.traces=accumulating"]


@pytest.mark.parametrize("arbitrary_slots", [False, True])
@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
def test_accumulating_traces_equal_dense_traces_and_the_fused_building_block(algorithm, arbitrary_slots):
    batch, steps, gl = 3, 3000, 0.95 * 0.9
    q = LinearQ(batch, 3, 18, 3, initial_value=-1.5, dtype=torch.float64)
    learner = TDLambda(q, algorithm, alpha=0.1 / 3, gamma=0.95, lmbda=0.9, traces="accumulating")
    dense = [DenseTDLambda(3, 18, -0.5, algorithm, 0.1 / 3, 0.95, 0.9, 1e-3, "accumulating") for _ in range(batch)]
    kernel_traces, kernel_w = allocate_accumulating_traces(batch, 18, 3, gl, 1e-3), q.weight.numpy().copy()
    data = random_transitions(steps, batch, arbitrary_slots=arbitrary_slots)
    for t in range(steps):
        done = data["terminated"][t] | data["truncated"][t]
        x_next = np.where(done[:, None], data["x_final"][t], data["x"][t + 1])
        delta = learner.update(torch.from_numpy(data["x"][t]), torch.from_numpy(data["a"][t]),
                               torch.from_numpy(data["r"][t]), q.values(torch.from_numpy(x_next)),
                               torch.from_numpy(data["a"][t + 1]), torch.from_numpy(data["greedy"][t]),
                               torch.from_numpy(data["terminated"][t]), torch.from_numpy(done))
        for b, ref in enumerate(dense):
            ref.update(data["x"][t, b], data["a"][t, b], data["r"][t, b], ref.values(x_next[b]), data["a"][t + 1, b],
                       data["greedy"][t, b], data["terminated"][t, b], done[b])
            tr = trial_traces(kernel_traces, b)  # the same step on the fused engine's structure, torch's delta
            begin(tr)
            visit(tr, kernel_w[b], kernel_w[b], data["x"][t, b], data["a"][t, b])
            append(tr, 0, learner.alpha * float(delta[b]))
            cut = done[b] or (algorithm == "q_lambda" and not data["greedy"][t, b])
            end(tr, kernel_w[b], kernel_w[b], cut)
        assert np.array_equal(q.weight.numpy(), kernel_w), "the fused building block's tables, bit for bit"
    for b, ref in enumerate(dense):
        np.testing.assert_allclose(q.weight[b].numpy(), ref.w, rtol=1e-12, atol=1e-12 * np.abs(ref.w).max())
    assert np.abs(dense[0].w + 0.5).max() > 0.1  # the weights really moved
    assert not np.array_equal(dense[0].w, _replacing_weights(algorithm, data, batch)[0])  # a different rule


def _replacing_weights(algorithm, data, batch):
    dense = [DenseTDLambda(3, 18, -0.5, algorithm, 0.1 / 3, 0.95, 0.9, 1e-3) for _ in range(batch)]
    for t in range(data["r"].shape[0]):
        done = data["terminated"][t] | data["truncated"][t]
        x_next = np.where(done[:, None], data["x_final"][t], data["x"][t + 1])
        for b, ref in enumerate(dense):
            ref.update(data["x"][t, b], data["a"][t, b], data["r"][t, b], ref.values(x_next[b]), data["a"][t + 1, b],
                       data["greedy"][t, b], data["terminated"][t, b], done[b])
    return [ref.w for ref in dense]


def test_three_sarsa_updates_by_hand():
    # one feature per state, 2 actions, alpha 0.5, gamma 1, lambda 0.5 (gl 0.5), weights 0, rewards 1, Q(s', a') 0
    q = LinearQ(1, n_actions=2, n_features=3, n_active=1, dtype=torch.float64)
    learner = TDLambda(q, "sarsa_lambda", alpha=0.5, gamma=1.0, lmbda=0.5, traces="accumulating")
    no = torch.tensor([False])

    def step(feature, action, done=False):
        return learner.update(torch.tensor([[feature]]), torch.tensor([action]), torch.tensor([1.0]), torch.zeros(1, 2),
                              torch.tensor([0]), torch.tensor([True]), no, torch.tensor([done])).item()

    assert step(0, 0) == 1.0  # e(0, 0) = 1: w[0, 0] = 0.5; then e = 0.5
    assert step(0, 0) == 0.5  # e(0, 0) = 1.5 (replacing: 1): w[0, 0] = 0.5 + 0.25 * 1.5 = 0.875; then e = 0.75
    assert step(0, 1, done=True) == 1.0  # e(0, 1) = 1, e(0, 0) = 0.75 untouched (replacing: 0)
    assert q.weight[0, :, 0].tolist() == [0.875 + 0.5 * 0.75, 0.5]
    assert (learner.traces.feature == -1).all()  # the episode end cut every trace


@pytest.mark.parametrize(("episode_end", "expected"), [("framework", 0.546875), ("mario_code", 0.109375)])
def test_the_authors_episode_end_by_hand(episode_end, expected):
    # one state, alpha 0.5, gamma 1, lambda 0.5, rewards 1, Q(s', a') read as 0: w = 0.5 (e 1), then e = 1.5:
    # w = 0.5 + 0.25 * 1.5 = 0.875; no cut at done, e decays to 0.75; delta_end = 0 - 0.875 along e = 0.75
    # (framework: no visit) or 1.75 (mario_code's end visit adds 1; replacing would set it to 1)
    q = LinearQ(1, n_actions=2, n_features=1, n_active=1, dtype=torch.float64)
    learner = TDLambda(q, "sarsa_lambda", alpha=0.5, gamma=1.0, lmbda=0.5, episode_end=episode_end,
                       traces="accumulating")
    x, a, no = torch.tensor([[0]]), torch.tensor([0]), torch.tensor([False])
    for done in (no, torch.tensor([True])):
        learner.update(x, a, torch.tensor([1.0]), torch.zeros(1, 2), a, torch.tensor([True]), no, done)
    assert q.weight[0, 0, 0].item() == 0.875 and learner.traces.trace[0, 0].item() == 0.75
    assert learner.end_episodes(x, a, torch.zeros(1, dtype=torch.float64), torch.tensor([True])).item() == -0.875
    assert q.weight[0, 0, 0].item() == expected and (learner.traces.feature == -1).all()


def test_the_threshold_drops_each_trace_on_its_own_value():
    # gl 0.5, threshold 0.3, visits {0, 2} then {0, 1} under action 0: e(0) 1.5, e(1) 1, e(2) 0.5, decayed to
    # .75, .5 and .25 (dropped); one more decay keeps e(0) = .375 and drops e(1) = .25, visited one step later
    traces = AccumulatingTraces(1, 2, 4, 2, 0.5, 0.3)
    weights, on, no = [torch.zeros(1, 2, 4, dtype=torch.float64)], torch.tensor([True]), torch.tensor([False])
    zero = torch.zeros(1, 1, dtype=torch.float64)
    for features in ([0, 2], [0, 1]):
        traces.start(weights, torch.tensor([features]), torch.tensor([0]), on)
        traces.finish(weights, zero, no, on)
    live = traces.feature[0] >= 0
    assert sorted(zip(traces.feature[0][live].tolist(), traces.trace[0][live].tolist())) == [(0, 0.75), (1, 0.5)]
    traces.finish(weights, zero, no, on)  # a step without a visit
    live = traces.feature[0] >= 0
    assert traces.feature[0][live].tolist() == [0] and traces.trace[0][live].tolist() == [0.375]


def test_repeated_features_are_refused():
    traces = AccumulatingTraces(1, 2, 4, 2, 0.5, 1e-3)
    with pytest.raises(ValueError, match="distinct"):
        traces.visit(torch.tensor([[1, 1]]), torch.tensor([0]), torch.tensor([True]))


def test_the_config_key_reaches_q_and_phi_and_replacing_stays_the_default():
    default = TorchRun(describe(_setup(["engine.backend=torch"], "pts"))).trainer
    assert type(default.learner.traces).__name__ == "LazyTraces" == type(default.shaping.learner.traces).__name__
    trainer = TorchRun(describe(_setup(TORCH, "pts+ppr"))).trainer
    assert isinstance(trainer.learner.traces, AccumulatingTraces)
    assert isinstance(trainer.shaping.learner.traces, AccumulatingTraces)  # PTS's Phi takes the learner's rule
    trainer.run()
    assert (trainer.steps > 0).all() and torch.isfinite(trainer.q.weight).all()
    authors = TorchRun(describe(_setup([*TORCH, "target.learner.episode_end=authors_code"], "pts"))).trainer
    authors.run()  # the framework's ending with accumulating traces for Q and Phi
    assert (authors.steps > 0).all() and torch.isfinite(authors.shaping.phi.weight).all()


def test_a_run_resumes_exactly_from_its_state():
    whole, first = TorchRun(describe(_setup(TORCH, "pts"))), TorchRun(describe(_setup(TORCH, "pts")))
    first.advance(0.0)  # 64 steps
    resumed = TorchRun(describe(_setup(TORCH, "pts")))
    resumed.load_state_dict(copy.deepcopy(first.state_dict()))
    for run in (whole, resumed):
        run.trainer.run()
    for a, b in zip(whole.results(), resumed.results()):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_a_bad_value_is_a_config_error_and_the_fused_engine_takes_accumulating():
    with pytest.raises(ConfigError, match=r"target\.learner\.traces.*'replacing', 'accumulating'.*dutch"):
        load_config("configs/cart_pole.yaml", None, [*SMALL, "engine.backend=torch", "target.learner.traces=dutch"])
    cfg = load_config("configs/cart_pole.yaml", None, [*SMALL, "source.learner.traces=accumulating"])
    assert cfg.engine.backend == "fused" and cfg.source.learner.traces == "accumulating"
    assert agent_options(describe(_setup(TORCH, "base")), None).traces == "accumulating"
