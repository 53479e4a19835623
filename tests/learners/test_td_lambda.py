from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.learners import TDLambda, trace_length
from pts_torchrl.modules import LinearQ

from dense_reference import DenseTDLambda


def make(batch, algorithm, n_actions=3, n_tilings=3, tiles_per_tiling=6, lmbda=0.9, gamma=0.95, threshold=1e-3):
    q = LinearQ(batch, n_actions, n_tilings * tiles_per_tiling, n_tilings, initial_value=-1.5, dtype=torch.float64)
    return q, TDLambda(q, algorithm, alpha=0.1 / n_tilings, gamma=gamma, lmbda=lmbda, trace_threshold=threshold)


def random_transitions(n, batch, n_tilings=3, tiles_per_tiling=6, n_actions=3, seed=0, arbitrary_slots=False):
    """Random features, actions, rewards, next actions, greedy flags, terminations and truncations.

    Tiled: slot i holds a feature of tiling i (a tile coder); ``arbitrary_slots``: any distinct features in
    any slots (a hashed coder, a user's sparse encoder).
    """
    rng = np.random.default_rng(seed)
    base = np.arange(n_tilings) * tiles_per_tiling

    def features(*shape):
        if arbitrary_slots:
            draws = rng.random((*shape, n_tilings * tiles_per_tiling)).argsort(-1)
            return draws[..., :n_tilings]
        return rng.integers(0, tiles_per_tiling, size=(*shape, n_tilings)) + base

    feats = features(n + 1, batch)
    return dict(
        x=feats, a=rng.integers(0, n_actions, size=(n + 1, batch)), r=rng.normal(size=(n, batch)),
        x_final=features(n, batch),
        greedy=rng.random((n, batch)) < 0.8, terminated=rng.random((n, batch)) < 0.03,
        truncated=rng.random((n, batch)) < 0.03,
    )


@pytest.mark.parametrize("backend", ["kernels", "torch"])
@pytest.mark.parametrize("arbitrary_slots", [False, True])
@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
def test_lazy_traces_equal_dense_traces_over_thousands_of_transitions(algorithm, arbitrary_slots, backend):
    batch, steps = 3, 3000
    q, learner = make(batch, algorithm)
    learner.traces.backend = backend
    dense = [DenseTDLambda(3, 18, -0.5, algorithm, 0.1 / 3, 0.95, 0.9, 1e-3) for _ in range(batch)]
    data = random_transitions(steps, batch, arbitrary_slots=arbitrary_slots)
    for t in range(steps):
        done = data["terminated"][t] | data["truncated"][t]
        x_next = np.where(done[:, None], data["x_final"][t], data["x"][t + 1])
        next_values = q.values(torch.from_numpy(x_next))
        learner.update(torch.from_numpy(data["x"][t]), torch.from_numpy(data["a"][t]), torch.from_numpy(data["r"][t]),
                       next_values, torch.from_numpy(data["a"][t + 1]), torch.from_numpy(data["greedy"][t]),
                       torch.from_numpy(data["terminated"][t]), torch.from_numpy(done))
        for b, ref in enumerate(dense):
            ref.update(data["x"][t, b], data["a"][t, b], data["r"][t, b], ref.values(x_next[b]), data["a"][t + 1, b],
                       data["greedy"][t, b], data["terminated"][t, b], done[b])
        if t % 100 == 0:  # reads see the pending updates
            expected = np.stack([ref.values(x_next[b]) for b, ref in enumerate(dense)])
            np.testing.assert_allclose(q.values(torch.from_numpy(x_next)).numpy(), expected, rtol=1e-12, atol=1e-12)
    exact = q.exact_weight()
    for b, ref in enumerate(dense):
        np.testing.assert_allclose(exact[b].numpy(), ref.w, rtol=1e-12, atol=1e-12 * np.abs(ref.w).max())
    assert np.abs(dense[0].w + 0.5).max() > 0.1  # the weights really moved


def test_a_single_q_lambda_update_by_hand():
    # two tilings, 2 actions; w = 0 except w[1, 3] = 2 and w[0, 5] = 1.
    q = LinearQ(1, n_actions=2, n_features=6, n_active=2, dtype=torch.float64)
    q.weight[0, 1, 3], q.weight[0, 0, 5] = 2.0, 1.0
    learner = TDLambda(q, "q_lambda", alpha=0.5, gamma=0.9, lmbda=0.8)
    x, x_next = torch.tensor([[0, 3]]), torch.tensor([[2, 5]])
    no = torch.tensor([False])
    # step 1: Q(s, a=1) = w[1,0] + w[1,3] = 2; max Q(s') = w[0,2] + w[0,5] = 1; delta = -1 + 0.9*1 - 2 = -2.1.
    delta = learner.update(x, torch.tensor([1]), torch.tensor([-1.0]), q.values(x_next), torch.tensor([0]),
                           torch.tensor([True]), no, no)
    assert delta.item() == pytest.approx(-2.1)
    # w[1,0] = 0 + 0.5 * -2.1 = -1.05, w[1,3] = 2 - 1.05 = 0.95.
    w = q.exact_weight()
    assert w[0, 1, 0].item() == pytest.approx(-1.05) and w[0, 1, 3].item() == pytest.approx(0.95)
    # step 2 from s' with a=0, terminal with r = 10: Q(s', 0) = 1, delta = 10 - 1 = 9; the old traces
    # of features 0 and 3 under action 1 are 0.9 * 0.8 = 0.72: w[1,0] = -1.05 + 0.5*9*0.72 = 2.19.
    delta = learner.update(x_next, torch.tensor([0]), torch.tensor([10.0]), torch.zeros(1, 2), torch.tensor([0]),
                           torch.tensor([True]), torch.tensor([True]), torch.tensor([True]))
    assert delta.item() == pytest.approx(9.0)
    w = q.exact_weight()
    assert w[0, 1, 0].item() == pytest.approx(2.19)
    assert w[0, 0, 2].item() == pytest.approx(4.5) and w[0, 0, 5].item() == pytest.approx(5.5)


def test_a_single_sarsa_update_uses_the_next_action_and_truncation_bootstraps():
    q = LinearQ(1, n_actions=2, n_features=2, n_active=1, dtype=torch.float64)
    q.weight[0, 0, 1], q.weight[0, 1, 1] = 4.0, 1.0
    learner = TDLambda(q, "sarsa_lambda", alpha=0.5, gamma=0.5, lmbda=0.0)
    # truncated (done, not terminated): delta = 0 + 0.5 * Q(s', a'=1) - Q(s, 0) = 0.5 * 1 - 0 = 0.5.
    delta = learner.update(torch.tensor([[0]]), torch.tensor([0]), torch.tensor([0.0]), q.values(torch.tensor([[1]])),
                           torch.tensor([1]), torch.tensor([False]), torch.tensor([False]), torch.tensor([True]))
    assert delta.item() == pytest.approx(0.5) and q.exact_weight()[0, 0, 0].item() == pytest.approx(0.25)


@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
def test_a_batch_of_trials_equals_separate_single_trials(algorithm):
    batch, steps = 4, 400
    data = random_transitions(steps, batch, seed=3)
    q, learner = make(batch, algorithm)
    singles = [make(1, algorithm) for _ in range(batch)]
    active = torch.tensor([True, True, False, True])
    for t in range(steps):
        done = data["terminated"][t] | data["truncated"][t]
        x_next = np.where(done[:, None], data["x_final"][t], data["x"][t + 1])
        args = [torch.from_numpy(v) for v in (data["x"][t], data["a"][t], data["r"][t])]
        rest = [torch.from_numpy(v) for v in (data["a"][t + 1], data["greedy"][t], data["terminated"][t], done)]
        learner.update(*args, q.values(torch.from_numpy(x_next)), *rest, active=active)
        for b, (qb, lb) in enumerate(singles):
            if active[b]:
                lb.update(*[v[b:b + 1] for v in args], qb.values(torch.from_numpy(x_next[b:b + 1])),
                          *[v[b:b + 1] for v in rest])
    exact = q.exact_weight()
    for b, (qb, _) in enumerate(singles):
        assert torch.equal(exact[b], qb.exact_weight()[0])
    assert torch.equal(exact[2], torch.full_like(exact[2], -0.5))


def test_trace_length_counts_the_decays_a_trace_survives():
    assert trace_length(0.95, 1e-3) == 135  # 0.95^134 = 1.03e-3 >= 1e-3 > 0.95^135
    assert trace_length(0.45, 1e-3) == 9
    assert trace_length(0.0, 1e-3) == 1
    with pytest.raises(ValueError, match="trace_threshold"):
        trace_length(1.0, 1e-3)


def test_a_trace_lives_exactly_to_its_threshold_age_on_both_paths():
    """gamma lambda = 0.5, threshold 0.125: a trace adds 1, 0.5, 0.25, 0.125 (age 3 = threshold), then nothing."""
    from pts_torchrl.kernels.buffers import allocate_traces
    from pts_torchrl.kernels.traces import append, begin, end, materialize, trial_traces, visit
    from pts_torchrl.learners.lazy_traces import LazyTraces

    steps, n_features = 9, 10
    traces = LazyTraces(1, 1, n_features, 1, gamma_lambda=0.5, threshold=0.125)
    weight = torch.zeros(1, 1, n_features, dtype=torch.float64)
    w = np.zeros((1, n_features))
    lazy = trial_traces(allocate_traces(1, n_features, 1, 0.5, 0.125), 0)
    added, yes = [], torch.tensor([True])
    for k in range(steps):  # feature k at step k: feature 0's trace only ages
        before = traces.value(weight, 0, torch.tensor([[0]]), torch.tensor([0])).item()
        traces.begin(yes)
        traces.visit([weight], torch.tensor([[k]]), torch.tensor([0]), yes)
        traces.append(0, torch.tensor([1.0], dtype=torch.float64), yes)
        traces.end([weight], torch.tensor([False]), yes)
        added.append(traces.value(weight, 0, torch.tensor([[0]]), torch.tensor([0])).item() - before)
        begin(lazy)
        visit(lazy, w, w, np.array([k]), 0)
        append(lazy, 0, 1.0)
        end(lazy, w, w, False)
    assert added == [1.0, 0.5, 0.25, 0.125] + [0.0] * (steps - 4)
    materialize(lazy, w, w)
    assert w[0, 0] == weight[0, 0, 0].item() == 1.875 and lazy.powers.shape[0] == 4  # 4 updates per visit
