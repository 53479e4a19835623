"""LazyTraces (batched) against the scalar reference, bit for bit, and against dense traces."""
import random

import pytest
import torch

from pts_torchrl.learners.lazy_traces import LazyTraces
from lazy_reference import LazyTraces as ScalarLazyTraces


def _random_run(seed, gamma_lambda, threshold, n_tables, n_steps=500, batch=3, n_features=30, n_active=5,
                n_actions=3):
    """Random visits (distinct features, arbitrary slots), coefficients, cuts, clears, idle trials and reads;
    after every step the batched reads must equal the reference's exactly."""
    rng = random.Random(seed)
    lazy = LazyTraces(batch, n_actions, n_features, n_active, gamma_lambda, threshold, n_tables)
    scalar = [ScalarLazyTraces(n_features, n_active, gamma_lambda, threshold, n_tables) for _ in range(batch)]
    start = [[[rng.uniform(-1, 1) for _ in range(n_features)] for _ in range(n_actions)] for _ in range(n_tables)]
    ref_w = [[[row[:] for row in start[k]] for k in range(n_tables)] for _ in range(batch)]
    w = [torch.tensor(start[k], dtype=torch.float64).expand(batch, -1, -1).clone() for k in range(n_tables)]
    for _ in range(n_steps):
        active = torch.tensor([rng.random() > 0.05 for _ in range(batch)])
        x = torch.tensor([rng.sample(range(n_features), n_active) for _ in range(batch)])
        a = torch.tensor([rng.randrange(n_actions) for _ in range(batch)])
        c = torch.tensor([[rng.gauss(0, 1) * 0.1 for _ in range(batch)] for _ in range(n_tables)], dtype=torch.float64)
        cut = torch.tensor([rng.random() < 0.05 for _ in range(batch)])
        clear = torch.tensor([rng.random() < 0.01 for _ in range(batch)])
        lazy.begin(active)
        lazy.visit(w, x, a, active)
        for k in range(n_tables):
            lazy.append(k, c[k], active)
        lazy.end(w, cut, active)
        lazy.clear(clear)
        for b in range(batch):
            if active[b]:
                scalar[b].begin()
                scalar[b].visit(ref_w[b], x[b].tolist(), int(a[b]))
                for k in range(n_tables):
                    scalar[b].append(k, float(c[k, b]))
                scalar[b].end(ref_w[b], bool(cut[b]))
            if clear[b]:
                scalar[b].clear()
        reads = torch.tensor([rng.sample(range(n_features), n_active) for _ in range(batch)])
        for k in range(n_tables):
            got = lazy.values(w[k], k, reads)
            for b in range(batch):
                out = [0.0] * n_actions
                scalar[b].values(ref_w[b][k], k, reads[b].tolist(), scalar[b].now, out)
                assert got[b].tolist() == out
                act = int(a[b])
                assert lazy.value(w[k], k, reads, a)[b].item() == scalar[b].value(ref_w[b][k], k, reads[b].tolist(),
                                                                                   act, scalar[b].now)
        for k in range(n_tables):
            assert w[k].tolist() == [ref_w[b][k] for b in range(batch)]
    exact = lazy.materialize(w)
    for b in range(batch):
        scalar[b].materialize(ref_w[b])
    for k in range(n_tables):
        assert exact[k].tolist() == [ref_w[b][k] for b in range(batch)]


@pytest.mark.parametrize("gamma_lambda, threshold, n_tables", [(0.95, 1e-3, 1), (0.95, 1e-3, 2), (0.45, 1e-3, 1),
                                                               (0.9, 1e-6, 2), (0.0, 1e-3, 1)])
def test_lazy_traces_equal_the_scalar_reference_bit_for_bit(gamma_lambda, threshold, n_tables):
    _random_run(0, gamma_lambda, threshold, n_tables)


def test_lazy_traces_refuse_a_feature_twice_in_a_step():
    lazy = LazyTraces(1, 2, 8, 3, 0.9)
    w = [torch.zeros(1, 2, 8, dtype=torch.float64)]
    with pytest.raises(ValueError, match="distinct"):
        lazy.visit(w, torch.tensor([[1, 4, 1]]), torch.tensor([0]), torch.tensor([True]))
