"""A changed ``*Params`` default reaches both engines: the fused path reads it, or refuses to run."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.envs import CartPoleParams, MountainCarParams
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.fused_run import FusedRun
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

TINY = ["trials=2", "checkpoint_every_s=0", "engine.dtype=float64", "source.episodes=4", "transfer.source_episodes=[4]",
        "source.env.max_episode_steps=150", "source.features.n_tilings=4", "source.features.tiles_per_dim=4"]


def change_default(monkeypatch, params: type, **defaults) -> None:
    """Edit the dataclass's defaults, as an edit of its source would (every later ``params()`` sees them)."""
    names = [f.name for f in dataclasses.fields(params)]
    values = list(params.__init__.__defaults__)
    for name, value in defaults.items():
        values[names.index(name)] = value
    monkeypatch.setattr(params.__init__, "__defaults__", tuple(values))


def source_steps(make, family: str) -> np.ndarray:
    cfg = load_config(f"configs/{family}", "quick", TINY)
    run = make(describe(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 3, 4), cfg, None)))
    while not run.finished:
        run.advance(60.0)
    return run.results()[0]


def test_a_changed_cart_pole_default_runs_alike_on_both_engines(monkeypatch):
    torch.set_num_threads(1)
    before = source_steps(FusedRun, "cart_pole.yaml")
    change_default(monkeypatch, CartPoleParams, gravity=14.0, force_mag=6.0)
    assert CartPoleParams(pole_mass=1.0).gravity == 14.0
    fused = source_steps(FusedRun, "cart_pole.yaml")
    assert np.array_equal(fused, source_steps(TorchRun, "cart_pole.yaml"))
    assert not np.array_equal(fused, before)


def test_a_mountain_car_default_the_kernels_compiled_otherwise_is_refused(monkeypatch):
    change_default(monkeypatch, MountainCarParams, force=0.0015)
    with pytest.raises(ValueError, match=r"compiled Mountain Car's constants in at import, and "
                                         r"force=0\.0015 \(compiled: 0\.001\).*engine\.backend=torch"):
        source_steps(FusedRun, "mountain_car.yaml")
    assert source_steps(TorchRun, "mountain_car.yaml").shape == (2, 4)
