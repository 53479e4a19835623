"""The torch path runs on the configured ``engine.device`` and allocates nothing anywhere else.

Without a GPU the check is made with PyTorch's ``meta`` device: while it is the default device, every
tensor created without an explicit device is a meta tensor, which holds no data and cannot meet a CPU
tensor in an op. A run on ``engine.device=cpu`` that finishes under that default therefore created
every tensor on the device it was given, the property that lets the same code run on ``cuda``. The
CUDA tests run where a GPU is present (skipped here).
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.config import ConfigError, load_config
from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.experiment import Experiment
from pts_torchrl.experiments.factories import make_encoder
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

SOURCE_ACTIONS = {"mountain_car.yaml": 3, "cart_pole.yaml": 2, "mario.yaml": 12}
SHORT = ["source.env.max_episode_steps=40", "target.env.max_episode_steps=40"]
CASES = [("mountain_car.yaml", "base"), ("mountain_car.yaml", "pts+ppr"), ("cart_pole.yaml", "base"),
         ("cart_pole.yaml", "pts"), ("mario.yaml", "base"), ("mario.yaml", "pts+ppr")]
needs_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


def setup_of(config: str, method: str, *overrides: str) -> RunSetup:
    """A 3-trial run of 3 short episodes; ``base`` is the source phase, other methods target runs."""
    cfg = load_config(f"configs/{config}", "quick",
                      ["trials=3", "checkpoint_every_s=0", "engine.backend=torch", *SHORT, *overrides])
    if method == "base":
        return RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 7, 3), cfg, None)
    n_source_features = make_encoder(cfg.source.features).n_features
    weights = torch.rand((3, SOURCE_ACTIONS[config], n_source_features), dtype=torch.float64, device="cpu",
                         generator=torch.Generator().manual_seed(1))
    return RunSetup(cfg.target, cfg.target_learner(method), RunSpec("target", 1, method, 7, 3), cfg, weights)


def finish(run: TorchRun) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
    while not run.finished:
        run.advance(10.0)
    return run.results()


@pytest.fixture
def meta_default_device():
    torch.set_default_device("meta")
    try:
        yield
    finally:
        torch.set_default_device(None)


@pytest.mark.parametrize("config, method", CASES)
def test_a_run_under_a_meta_default_device_equals_a_plain_run(config, method, meta_default_device):
    with torch.device("cpu"):
        reference = finish(TorchRun(describe(setup_of(config, method))))
    interrupted = TorchRun(describe(setup_of(config, method)))
    interrupted.advance(0.0)
    state = interrupted.state_dict()
    resumed = TorchRun(describe(setup_of(config, method)))
    resumed.load_state_dict(state)
    steps, returns, weights = finish(resumed)
    assert weights.device.type == "cpu" and (steps > 0).all()
    np.testing.assert_array_equal(steps, reference[0])
    np.testing.assert_array_equal(returns, reference[1])
    assert torch.equal(weights, reference[2])


def test_the_fused_backend_refuses_a_gpu_device():
    with pytest.raises(ConfigError, match="engine.device: 'cuda' needs engine.backend: torch"):
        load_config("configs/mountain_car.yaml", "quick", ["engine.device=cuda"])


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")
def test_a_cuda_run_without_a_gpu_is_a_clear_error(tmp_path):
    cfg = load_config("configs/mountain_car.yaml", "quick", ["engine.device=cuda", "engine.backend=torch"])
    with pytest.raises(ConfigError, match="no CUDA device on this machine; run with --set engine.device=cpu"):
        Experiment(cfg, tmp_path)


@needs_cuda
def test_draws_are_the_same_on_every_device():
    cpu, gpu = DrawStream(3, 4, 8), DrawStream(3, 4, 8, "cuda")
    assert torch.equal(cpu.initial(), gpu.initial().cpu())
    for _ in range(10):
        step = gpu.next_step()
        assert step.device.type == "cuda" and torch.equal(cpu.next_step(), step.cpu())


@needs_cuda
@pytest.mark.parametrize("config, method", CASES)
def test_a_run_on_cuda_keeps_its_tensors_there_and_resumes(config, method):
    interrupted = TorchRun(describe(setup_of(config, method, "engine.device=cuda")))
    assert interrupted.trainer.q.weight.device.type == "cuda"
    interrupted.advance(0.0)
    resumed = TorchRun(describe(setup_of(config, method, "engine.device=cuda")))
    resumed.load_state_dict(interrupted.state_dict())
    steps, returns, weights = finish(resumed)
    assert (steps > 0).all() and np.isfinite(returns).all() and torch.isfinite(weights).all()


@needs_cuda
def test_mountain_car_learns_on_cuda():
    cfg = load_config("configs/mountain_car.yaml", "quick", ["trials=20", "engine.backend=torch", "engine.device=cuda"])
    run = TorchRun(describe(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 0, 40), cfg, None)))
    steps, _, _ = finish(run)
    assert steps[:, :5].mean() > 2 * steps[:, -5:].mean() and steps[:, -5:].mean() < 400


def test_the_torch_mario_physics_allocates_on_the_state_device(meta_default_device):
    from pts_torchrl.envs.mario import MarioEnv
    from pts_torchrl.trainers.mario_task import MarioTask

    def play(backend: str) -> list[torch.Tensor]:
        env = MarioEnv(batch_size=3, device="cpu", backend=backend, level_length=40, time_limit=30)
        task, actions = MarioTask(env), torch.Generator(device="cpu").manual_seed(0)
        state, trace = task.initial(), []
        for _ in range(80):
            action = torch.randint(0, task.n_actions, (3,), generator=actions, device="cpu")
            state, reward, terminated = task.step(state, action)
            state = task.reset(state, terminated)
            trace += [task.features(state), reward, terminated]
        return trace

    played = play("torch")
    with torch.device("cpu"):
        reference = play("numba")
    assert all(torch.equal(a, b) for a, b in zip(played, reference)) and bool(torch.cat(played[2::3]).any())
