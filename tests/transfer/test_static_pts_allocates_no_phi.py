"""Static PTS (``Phi = R_pi``, Brys et al. 2015 Eq. 2) allocates no Phi table and no traces on the torch path, and
shapes as before: ``F = gamma R_pi(s', a') - R_pi(s, a)``."""
from __future__ import annotations

import torch

from pts_torchrl.config import load_config
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.experiment import plan_runs
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.experiments.run_setup import RunSetup
from pts_torchrl.modules import CallableSourcePolicy, PolicyTransferShaping, identity_mapping

N_FEATURES = 10_000


def _pts(static: bool) -> PolicyTransferShaping:
    source = CallableSourcePolicy(lambda obs: torch.stack([obs[:, 0] < 0, obs[:, 0] >= 0], -1).double(), 2)
    return PolicyTransferShaping(source, identity_mapping(2), 3, N_FEATURES, 4, beta=0.1, gamma=0.9, lmbda=0.5,
                                 static=static, dtype=torch.float64)


def _stored(module: torch.nn.Module) -> int:
    return sum(t.numel() for t in [*module.parameters(), *module.buffers()])


def test_static_pts_holds_no_phi_table_or_traces():
    static, dynamic = _pts(True), _pts(False)
    assert static.phi is None and static.learner is None
    assert _stored(static) < 100 < 2 * 3 * N_FEATURES <= _stored(dynamic)  # dynamic: Phi [3, 2, F] and its traces


def test_static_pts_shapes_with_the_source_s_advice():
    pts = _pts(True)
    obs, next_obs = torch.tensor([[-1.0], [1.0], [1.0]]), torch.tensor([[1.0], [1.0], [-1.0]])
    action, next_action = torch.tensor([0, 0, 1]), torch.tensor([1, 0, 1])
    terminated = torch.tensor([False, False, True])
    f = pts.shaping(None, action, obs, None, next_action, next_obs, terminated, terminated)
    r_pi = torch.tensor([1.0, 0.0, 1.0], dtype=torch.float64)  # the source pushes 0 for x < 0, else 1
    r_pi_next = torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)
    assert torch.equal(f, 0.9 * r_pi_next * (~terminated) - r_pi)


def test_a_static_pts_run_of_the_config_allocates_no_phi():
    cfg = load_config("configs/mountain_car.yaml", "quick", [
        "trials=2", "source.episodes=2", "target.episodes=2", "transfer.source_episodes=[2]", "engine.backend=torch",
        "transfer.pts.static=true", "transfer.methods=[pts]", "source.features.tiles_per_dim=3",
        "target.features.tiles_per_dim=3"])
    spec = next(s for s in plan_runs(cfg) if s.phase == "target")
    source = torch.zeros(2, 3, cfg.source.features.n_tilings * 4 ** 2, dtype=torch.float64)
    run = TorchRun(describe(RunSetup(cfg.target, cfg.target_learner("pts"), spec, cfg, source)))
    shaping = run.trainer.shaping
    assert shaping.static and shaping.phi is None and shaping.learner is None
