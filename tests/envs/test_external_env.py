"""An env from outside the package: written and registered here, run from a config on the torch path.

The whole extension is this one file (docs/architecture.md, "How to extend"): the env states its facts,
``register_env`` names it, and the config, the factories, the memory estimate and the trainer take it from there.
"""
from __future__ import annotations

import csv

import pytest
import torch

from pts_torchrl.config import ConfigError, estimate_memory, load_config
from pts_torchrl.envs import BatchedClassicControlEnv
from pts_torchrl.envs.registry import ENVS, register_env
from pts_torchrl.experiments import Experiment

STEP = 0.125  # exact in binary: eight pushes right reach the goal


class Corridor(BatchedClassicControlEnv):
    """A 1-D corridor: position ``x`` in ``[0, 1]``, actions 0 left / 1 right (``x <- clip(x -+ 1/8)``), reward -1
    per step, terminated at ``x >= 1``; start ``x = 0``."""

    N_ACTIONS = 2
    OBSERVATION_DIMS = 1
    EPISODE_CAP = 40

    def __init__(self, *, batch_size=(), seed=None, device=None, dtype=torch.float32, start="fixed",
                 max_episode_steps=EPISODE_CAP):
        super().__init__(params=None, n_actions=2, obs_low=(0.0,), obs_high=(1.0,), batch_size=batch_size, seed=seed,
                         device=device, dtype=dtype, start=start, max_episode_steps=max_episode_steps)

    def _physics(self, state, action):
        x = (state[..., 0] + torch.where(action == 1, STEP, -STEP)).clamp(0.0, 1.0)
        terminated = x >= 1.0
        return x[..., None], torch.full_like(x, -1.0), terminated

    def _start_states(self):
        return torch.zeros((*self.batch_size, 1), dtype=self.dtype, device=self.device)


@pytest.fixture
def corridor():
    register_env("corridor", Corridor)
    yield "corridor"
    ENVS.pop("corridor")


def corridor_config(*more: str):
    overrides = [f"{task}.{key}" for task in ("source", "target") for key in (
        "env.name=corridor", "env.pole_mass=null", "env.max_episode_steps=40", "features.ranges=[[0.0,1.0]]",
        "features.n_tilings=2", "features.tiles_per_dim=8", "learner.alpha=0.25", "learner.epsilon=0.1")]
    overrides += ["source.shaping.kind=none", "engine.backend=torch", "engine.dtype=float64", "trials=3",
                  "source.episodes=20", "target.episodes=10", "transfer.source_episodes=[20]",
                  "transfer.pts.beta=0.25", *more]
    return load_config("configs/cart_pole.yaml", "quick", overrides)


def test_a_registered_env_runs_every_method_from_a_config(corridor, tmp_path):
    cfg = corridor_config()
    assert estimate_memory(cfg)[0] > 0
    Experiment(cfg, tmp_path / "out").run()
    with open(tmp_path / "out" / "episodes.csv", newline="") as file:
        rows = [(r["phase"], r["method"], int(r["episode"]), int(r["steps"]), float(r["return"]))
                for r in csv.DictReader(file)]
    assert {(phase, method) for phase, method, *_ in rows} == {("source", "base")} | {
        ("target", method) for method in ("base", "ppr", "pts", "pts+ppr")}
    assert len(rows) == 3 * (20 + 4 * 10)
    assert all(ret == -steps and 8 <= steps <= 40 for *_, steps, ret in rows)  # the corridor's reward and cap
    assert min(steps for phase, _, _, steps, _ in rows if phase == "source") == 8  # its physics ran: the shortest path
    first, last = (sum(steps for phase, _, episode, steps, _ in rows if phase == "source" and episode in window)
                   for window in (range(1, 6), range(16, 21)))
    assert last < first  # Q(lambda) learned the corridor


def test_config_rules_come_from_the_env_class(corridor):
    with pytest.raises(ConfigError, match=r"source\.env\.name.*'corridor' needs engine\.backend: torch"):
        corridor_config("engine.backend=fused")
    with pytest.raises(ConfigError, match=r"target\.env\.start.*corridor allows 'fixed'"):
        corridor_config("target.env.start=uniform")
    with pytest.raises(ConfigError, match=r"source\.env\.pole_mass.*must be set for cart_pole and only for it"):
        corridor_config("source.env.pole_mass=1.0")
    with pytest.raises(ConfigError, match=r"source\.features\.ranges.*must hold 1 \[lo, hi\] pairs"):
        corridor_config("source.features.ranges=[[0.0,1.0],[0.0,1.0]]")


def test_an_unregistered_name_and_a_second_class_under_one_name_are_refused(corridor):
    with pytest.raises(ConfigError, match=r"source\.env\.name.*must be one of .*'corridor', got 'coridor'"):
        load_config("configs/cart_pole.yaml", "quick", ["source.env.name=coridor"])
    with pytest.raises(ValueError, match="'corridor' is registered already"):
        register_env("corridor", type("Other", (Corridor,), {}))
    with pytest.raises(TypeError, match="must state N_ACTIONS"):
        register_env("bare", type("Bare", (), {}))
