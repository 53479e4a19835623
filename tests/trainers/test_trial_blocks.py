"""A trial's numbers depend only on (seed, run, trial index): one batch equals blocks of it, on both engines."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.envs import MountainCar3DEnv, MountainCarEnv
from pts_torchrl.envs.trial_generators import ENV_STREAM, LEARNER_STREAM, TrialGenerators, trial_seed, trial_seeds
from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec


def test_trial_seeds_are_distinct_per_trial_and_stream_and_stable():
    seeds = {trial_seed(s, b, k) for s in (0, 1) for b in range(50) for k in (LEARNER_STREAM, ENV_STREAM)}
    assert len(seeds) == 200 and all(0 <= x < 2**63 for x in seeds)
    assert trial_seeds(3, 2, 2, 0) == [trial_seed(3, 2, 0), trial_seed(3, 3, 0)]


def test_draw_stream_columns_are_the_trials_own_streams():
    whole = DrawStream(11, 5, chunk_steps=4)
    block = DrawStream(11, 3, chunk_steps=4, first_trial=2)
    assert torch.equal(whole.initial()[2:], block.initial())
    for _ in range(3):
        assert torch.equal(whole.next_chunk()[:, 2:], block.next_chunk())
    state = block.state_dict()
    want = block.next_chunk()
    block.load_state_dict(state)
    assert torch.equal(block.next_chunk(), want)


def test_per_copy_env_seeds_draw_only_for_the_copies_that_restart():
    seeds = trial_seeds(4, 0, 3, ENV_STREAM)
    env, alone = MountainCarEnv(batch_size=3, seed=seeds, start="uniform"), MountainCarEnv(batch_size=1, seed=seeds[2:],
                                                                                          start="uniform")
    first, first_alone = env.start_states(), alone.start_states()
    assert torch.equal(first[2], first_alone[0])
    env.start_states(torch.tensor([True, True, False]))  # copy 2 does not restart: its stream does not move
    assert torch.equal(env.start_states()[2], alone.start_states()[0])
    offsets = MountainCar3DEnv(batch_size=3, seed=seeds).start_offset
    assert torch.equal(offsets[1:], MountainCar3DEnv(batch_size=2, seed=seeds[1:]).start_offset)
    with pytest.raises(ValueError, match="one seed per copy"):
        MountainCarEnv(batch_size=2, seed=seeds)
    with pytest.raises(ValueError, match="cannot be loaded"):
        TrialGenerators([1, 2]).set_state(TrialGenerators([1]).get_state())


def run_trials(cfg, spec, first, n, source_weights=None):
    block_cfg = dataclasses.replace(cfg, trials=n)
    task, learner = (cfg.source, cfg.source.learner) if spec.phase == "source" else (cfg.target,
                                                                                    cfg.target_learner(spec.method))
    weights = None if source_weights is None else source_weights[first:first + n]
    run = make_run(RunSetup(task, learner, spec, block_cfg, weights, first))
    while not run.finished:
        run.advance(10.0)
    return run.results()


@pytest.mark.parametrize("backend", ["fused", "torch"])
@pytest.mark.parametrize("config, overrides", [
    pytest.param("mountain_car.yaml", ["source.env.max_episode_steps=300", "target.env.max_episode_steps=200"],
                 marks=pytest.mark.slow),  # CI: about 50 s on the torch path; Cart Pole below stays
    ("cart_pole.yaml", ["source.env.max_episode_steps=150", "target.env.max_episode_steps=150"]),
])
def test_one_batch_equals_its_blocks(backend, config, overrides):
    torch.set_num_threads(1)
    cfg = load_config(f"configs/{config}", "quick", ["trials=5", "engine.chunk_steps=64", "engine.dtype=float64",
                                                     f"engine.backend={backend}", *overrides])
    source = RunSpec("source", 0, "base", 7, 4)
    steps, returns, weights = run_trials(cfg, source, 0, 5)
    parts = [run_trials(cfg, source, 0, 2), run_trials(cfg, source, 2, 3)]
    assert np.array_equal(np.concatenate([p[0] for p in parts]), steps)
    assert np.array_equal(np.concatenate([p[1] for p in parts]), returns)
    assert torch.equal(torch.cat([p[2] for p in parts]), weights)
    target = RunSpec("target", 4, "pts+ppr", 9, 3)  # MC3D draws per-car start offsets from the env stream
    whole = run_trials(cfg, target, 0, 5, weights)
    for first, n in ((0, 1), (1, 4)):
        part = run_trials(cfg, target, first, n, weights)
        assert np.array_equal(part[0], whole[0][first:first + n]) and np.array_equal(part[1], whole[1][first:first + n])
        assert torch.equal(part[2], whole[2][first:first + n])
    assert not torch.equal(weights[0], weights[1])  # the trials differ from each other


def test_uniform_starts_on_the_torch_path_are_independent_of_the_batch():
    torch.set_num_threads(1)
    cfg = load_config("configs/mountain_car.yaml", "quick", ["trials=4", "engine.backend=torch", "source.env.start=uniform",
                                                             "source.env.max_episode_steps=200"])
    source = RunSpec("source", 0, "base", 3, 3)
    whole = run_trials(cfg, source, 0, 4)
    part = run_trials(cfg, source, 3, 1)
    assert np.array_equal(part[0], whole[0][3:]) and torch.equal(part[2], whole[2][3:])
