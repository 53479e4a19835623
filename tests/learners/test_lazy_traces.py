"""LazyTraces (batched, both backends) against the scalar reference, bit for bit; the compiled backend's refusals
and resume."""
import random

import pytest
import torch

from pts_torchrl.learners.lazy_traces import LazyTraces
from lazy_reference import LazyTraces as ScalarLazyTraces


def _random_run(seed, gamma_lambda, threshold, n_tables, backend, n_steps=500, batch=3, n_features=30, n_active=5,
                n_actions=3):
    """Random visits (distinct features, arbitrary slots), coefficients, cuts, clears, idle trials and reads;
    after every step the batched reads must equal the reference's exactly. The torch backend steps with the
    single operations, the compiled one with ``start`` / ``finish`` (whose read of ``Q(x, a)`` is checked too)."""
    rng = random.Random(seed)
    lazy = LazyTraces(batch, n_actions, n_features, n_active, gamma_lambda, threshold, n_tables, backend=backend)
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
        if backend == "torch":
            lazy.begin(active)
            lazy.visit(w, x, a, active)
            for k in range(n_tables):
                lazy.append(k, c[k], active)
            lazy.end(w, cut, active)
        else:
            q_xa = lazy.start(w, x, a, active)
            lazy.finish(w, c, cut, active)
        lazy.clear(clear)
        for b in range(batch):
            if active[b]:
                scalar[b].begin()
                scalar[b].visit(ref_w[b], x[b].tolist(), int(a[b]))
                if backend == "kernels":
                    assert q_xa[b].item() == scalar[b].value(ref_w[b][0], 0, x[b].tolist(), int(a[b]), scalar[b].now)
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


@pytest.mark.parametrize("backend", ["torch", "kernels"])
@pytest.mark.parametrize("gamma_lambda, threshold, n_tables", [(0.95, 1e-3, 1), (0.95, 1e-3, 2), (0.45, 1e-3, 1),
                                                               (0.9, 1e-6, 2), (0.0, 1e-3, 1)])
def test_lazy_traces_equal_the_scalar_reference_bit_for_bit(gamma_lambda, threshold, n_tables, backend):
    _random_run(0, gamma_lambda, threshold, n_tables, backend)


@pytest.mark.parametrize("backend", ["torch", "kernels"])
def test_lazy_traces_refuse_a_feature_twice_in_a_step_and_change_nothing(backend):
    lazy = LazyTraces(1, 2, 8, 3, 0.9, backend=backend)
    w = [torch.zeros(1, 2, 8, dtype=torch.float64)]
    before = {name: tensor.clone() for name, tensor in lazy.state_dict().items()}
    with pytest.raises(ValueError, match="distinct"):
        lazy.start(w, torch.tensor([[1, 4, 1]]), torch.tensor([0]), torch.tensor([True]))
    assert all(torch.equal(before[name], tensor) for name, tensor in lazy.state_dict().items())


def test_the_compiled_backend_refuses_out_of_range_indices_and_tables_it_cannot_take():
    lazy = LazyTraces(2, 2, 8, 2, 0.9, backend="kernels")
    w, on = [torch.zeros(2, 2, 8, dtype=torch.float64)], torch.tensor([True, True])
    with pytest.raises(RuntimeError, match="out of range"):
        lazy.start(w, torch.tensor([[1, 4], [0, 8]]), torch.tensor([0, 1]), on)
    with pytest.raises(RuntimeError, match="out of range"):
        lazy.start(w, torch.tensor([[1, 4], [0, 7]]), torch.tensor([0, 2]), on)
    with pytest.raises(ValueError, match=r"per-trial inputs must be torch.int64 \[B=2\], got torch.int32 \[2\]"):
        lazy.start(w, torch.tensor([[1, 4], [0, 7]]), torch.tensor([0, 1], dtype=torch.int32), on)
    with pytest.raises(ValueError, match=r"per-trial inputs must be torch.bool \[B=2\], got torch.int64 \[2\]"):
        lazy.finish(w, torch.zeros(1, 2, dtype=torch.float64), torch.tensor([0, 1]), on)
    with pytest.raises(ValueError, match=r"features must be int64 \[B=2, n_active=2\]"):
        lazy.values(w[0], 0, torch.tensor([[1, 4, 5], [0, 7, 6]]))
    assert int(lazy.now.sum()) == 0 and torch.equal(w[0], torch.zeros(2, 2, 8, dtype=torch.float64))
    with pytest.raises(ValueError, match=r"contiguous float64 tables \[2, 2, 8\] on the CPU"):
        lazy.values(torch.zeros(2, 2, 8), 0, torch.tensor([[1, 4], [0, 7]]))
    with pytest.raises(ValueError, match=r"tables \[2, 2, 8\] on the CPU"):
        lazy.values(torch.zeros(2, 2, 9, dtype=torch.float64), 0, torch.tensor([[1, 4], [0, 8]]))
    assert not LazyTraces(2, 2, 8, 2, 0.9).uses_kernels([torch.zeros(2, 2, 8)])  # auto: float32 runs torch ops
    with pytest.raises(ValueError, match="a step updates all 2 tables, got 1"):
        LazyTraces(2, 2, 8, 2, 0.9, n_tables=2).start(w, torch.tensor([[1, 4], [0, 7]]), torch.tensor([0, 1]), on)


@pytest.mark.parametrize("assign", [False, True])
def test_the_compiled_backend_resumes_from_a_state_dict_exactly(assign):
    """Steps, a state_dict, a new LazyTraces loaded from it (copied into its buffers or adopting them), more steps:
    equal to the uninterrupted traces bit for bit."""
    rng = torch.Generator().manual_seed(3)
    batch, n_features, n_active, on = 2, 12, 3, torch.tensor([True, True])

    def steps(lazy, w, n):
        for _ in range(n):
            x = torch.stack([torch.randperm(n_features, generator=rng)[:n_active] for _ in range(batch)])
            a = torch.randint(0, 2, (batch,), generator=rng)
            lazy.start(w, x, a, on)
            lazy.finish(w, torch.randn(1, batch, generator=rng, dtype=torch.float64),
                        torch.rand(batch, generator=rng) < 0.1, on)

    lazy, w = LazyTraces(batch, 2, n_features, n_active, 0.9), [torch.zeros(batch, 2, n_features, dtype=torch.float64)]
    steps(lazy, w, 40)
    state, saved, rng_state = {k: v.clone() for k, v in lazy.state_dict().items()}, w[0].clone(), rng.get_state()
    steps(lazy, w, 40)
    resumed = LazyTraces(batch, 2, n_features, n_active, 0.9)
    resumed.values(saved, 0, torch.zeros(batch, n_active, dtype=torch.int64))  # its views exist before the load
    resumed.load_state_dict(state, assign=assign)
    rng.set_state(rng_state)
    w2 = [saved]
    steps(resumed, w2, 40)
    assert torch.equal(resumed.materialize(w2)[0], lazy.materialize(w)[0])
