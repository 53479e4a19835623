"""The torch path and the fused path are the same agent; runs are deterministic and resumable."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.modules import load_source_policy
from pts_torchrl.trainers.checkpoint import load_checkpoint
from pts_torchrl.experiments.experiment import Experiment, plan_runs
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.fused_run import FusedRun
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec


def tiny(config: str, *overrides: str):
    return load_config(f"configs/{config}", "quick", ["trials=3", "checkpoint_every_s=0", *overrides])


def run_experiment(cfg, out):
    experiment = Experiment(cfg, out)
    experiment.write_header()
    return (experiment.run()).read_text()


@pytest.mark.parametrize("config, overrides", [
    pytest.param("mountain_car.yaml", ["source.episodes=12", "transfer.source_episodes=[4, 12]", "target.episodes=3",
                                       "source.env.max_episode_steps=400", "target.env.max_episode_steps=300"],
                 marks=pytest.mark.slow),  # CI: about 1.5 min; the option-space test covers MC on both engines
    ("cart_pole.yaml", ["source.episodes=15", "transfer.source_episodes=[15]", "target.episodes=6",
                        "source.env.max_episode_steps=200", "target.env.max_episode_steps=200"]),
])
def test_fused_and_torch_paths_write_identical_results(tmp_path, config, overrides):
    torch.set_num_threads(1)
    # bit-identical in float64; in float32 the fused path sums and updates in float64 and rounds once
    fused = run_experiment(tiny(config, *overrides, "engine.backend=fused", "engine.dtype=float64"), tmp_path / "fused")
    plain = run_experiment(tiny(config, *overrides, "engine.backend=torch", "engine.dtype=float64"), tmp_path / "torch")
    assert fused == plain
    assert fused.count("\n") > 3 * 12


def test_the_same_seed_is_bit_identical_and_another_seed_differs(tmp_path):
    overrides = ["source.episodes=10", "transfer.source_episodes=[10]", "target.episodes=2", "transfer.methods=[pts]",
                 "target.env.max_episode_steps=500"]
    first = run_experiment(tiny("mountain_car.yaml", *overrides), tmp_path / "a")
    again = run_experiment(tiny("mountain_car.yaml", *overrides), tmp_path / "b")
    other = run_experiment(tiny("mountain_car.yaml", *overrides, "seed=1"), tmp_path / "c")
    assert first == again and first != other


def test_source_runs_of_different_lengths_share_their_prefix(tmp_path):
    cfg = tiny("mountain_car.yaml", "source.episodes=12", "transfer.source_episodes=[5, 12]", "target.episodes=1",
               "transfer.methods=[base]")
    experiment = Experiment(cfg, tmp_path)
    experiment.write_header()
    experiment.run()
    short = load_checkpoint(tmp_path / "runs" / "source-5.pt")
    long = load_checkpoint(tmp_path / "runs" / "source-12.pt")
    assert torch.equal(short["steps"], long["steps"][:, :5])
    policy_5, metadata = load_source_policy(experiment.policy_path(5), expected_env="mountain_car_2d")
    policy_12, _ = load_source_policy(experiment.policy_path(12))
    assert metadata["episodes"] == 5 and metadata["seed"] == plan_runs(cfg)[0].seed
    assert policy_5.q.weight.shape == (3, 3, 1694) and not torch.equal(policy_5.q.weight, policy_12.q.weight)


@pytest.mark.parametrize("backend", ["fused", "torch"])
def test_a_run_restored_from_its_state_finishes_like_an_uninterrupted_one(backend):
    torch.set_num_threads(1)
    # 100-step chunks: the torch path (64 steps per advance) is interrupted inside a chunk, at row 28
    cfg = tiny("mountain_car.yaml", "engine.chunk_steps=100", f"engine.backend={backend}", "source.env.max_episode_steps=300")
    spec = RunSpec("source", 0, "base", 7, 6)
    make = FusedRun if backend == "fused" else TorchRun
    reference = make(describe(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None)))
    while not reference.finished:
        reference.advance(10.0)
    interrupted = make(describe(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None)))
    interrupted.advance(0.0)
    interrupted.advance(0.0)
    assert not interrupted.finished
    state = interrupted.state_dict()
    assert backend == "fused" or state["draws"]["row"] == 28
    resumed = make(describe(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None)))
    resumed.load_state_dict(state)
    while not resumed.finished:
        resumed.advance(10.0)
    for got, want in zip(resumed.results(), reference.results()):
        assert np.array_equal(np.asarray(got), np.asarray(want))


@pytest.mark.parametrize("backend", ["fused", "torch"])
def test_an_interrupted_advance_stops_after_its_first_chunk(backend):
    cfg = tiny("mountain_car.yaml", "engine.chunk_steps=100", f"engine.backend={backend}")
    spec = RunSpec("source", 0, "base", 7, 6)
    make = FusedRun if backend == "fused" else TorchRun
    one, interrupted = (make(describe(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None))) for _ in range(2))
    steps = one.advance(0.0)  # one chunk (fused: 100 steps per trial; torch: 64)
    assert steps == 3 * (100 if backend == "fused" else 64)
    assert interrupted.advance(60.0, lambda: True) == steps and not interrupted.finished


def test_the_plan_relearns_the_source_and_runs_every_method_per_transfer_length():
    cfg = load_config("configs/cart_pole.yaml", "quick")
    plan = plan_runs(cfg)
    assert [s.name for s in plan[:2]] == ["source-25", "source-100"]
    assert {s.seed for s in plan[:2]} == {plan[0].seed}
    targets = plan[2:]
    assert len(targets) == 8 and len({s.seed for s in targets}) == 8
    assert cfg.target_learner("ppr").initial_value == -1.0 and cfg.target_learner("pts").initial_value == 0.0
