"""The trials' split over threads: contiguous ranges balanced on the running trials, the same numbers on any split."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from pts_torchrl.config import load_config
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.fused_run import FusedRun
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec
from pts_torchrl.kernels.trial_threads import trial_ranges


def test_all_running_trials_split_evenly():
    assert trial_ranges(100, 2) == [(0, 50), (50, 100)]
    assert trial_ranges(5, 8) == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]


@pytest.mark.parametrize("n_threads", [1, 2, 3, 8])
def test_ranges_cover_the_trials_and_hold_equal_counts_of_running_ones(n_threads):
    rng = np.random.default_rng(0)
    for _ in range(200):
        batch = int(rng.integers(1, 40))
        active = rng.random(batch) < rng.random()
        ranges = trial_ranges(batch, n_threads, active)
        assert ranges[0][0] == 0 and ranges[-1][1] == batch
        assert all(hi == lo for (_, hi), (lo, _) in zip(ranges[:-1], ranges[1:]))
        counts = [int(active[lo:hi].sum()) for lo, hi in ranges]
        assert max(counts) - min(counts) <= 1
        assert len(ranges) == max(1, min(n_threads, int(active.sum())))


def test_late_in_a_run_the_threads_share_the_trials_still_running():
    active = np.zeros(100, bool)
    active[[3, 10, 60, 61, 62, 99]] = True  # the first half has finished but two trials
    assert trial_ranges(100, 2, active) == [(0, 61), (61, 100)]


def test_a_run_gives_the_same_numbers_on_one_thread_and_on_two():
    cfg = load_config("configs/cart_pole.yaml", "quick", ["trials=5", "checkpoint_every_s=0", "engine.chunk_steps=64",
                                                         "source.env.max_episode_steps=150"])
    spec = RunSpec("source", 0, "base", 7, 12)  # trials end their 12 episodes at different chunks: splits move
    results, threads = [], numba.get_num_threads()
    try:
        for n in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(n)
            run = FusedRun(describe(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None)))
            while not run.finished:
                run.advance(0.0)
            results.append(run.results())
    finally:
        numba.set_num_threads(threads)
    for one, two in zip(*results):
        assert np.array_equal(np.asarray(one), np.asarray(two))
    assert len(set(results[0][0].sum(axis=1).tolist())) > 1  # the trials took different numbers of steps
