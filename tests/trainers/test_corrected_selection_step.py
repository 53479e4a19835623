"""One hand-computed step of each engine's corrected selection and Watkins cut, and the fused TD target at
gamma != 1 (issue 27: what only the engine comparison and one reference case caught)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.blocks import Block, block_setup
from pts_torchrl.experiments.experiment import plan_runs
from pts_torchrl.experiments.factories import make_encoder
from pts_torchrl.experiments.runs import TorchRun

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "kernels"))
from test_kernel_updates import GREEDY, one_step  # noqa: E402  (the hand-computed fused set-up)

Q = torch.tensor([2.0, 1.0, 0.0, -1.0, -2.0])  # Q(s, .) in every state: greedy on Q is action 0
PHI = torch.tensor([0.0, 0.0, 5.0, 0.0, 0.0])  # Q + Phi = (2, 1, 5, -1, -2): greedy on Q + Phi is action 2


def _torch_step(corrected: bool) -> dict:
    cfg = load_config("configs/mountain_car.yaml", None, [
        "trials=2", "source.episodes=2", "transfer.source_episodes=[2]", "target.episodes=2", "engine.backend=torch",
        "transfer.methods=[pts]", "target.learner.kind=q_lambda", "target.learner.epsilon=0.0",
        "source.features.tiles_per_dim=3", "target.features.tiles_per_dim=3",
        f"transfer.pts.corrected_selection={str(corrected).lower()}"])
    spec = next(s for s in plan_runs(cfg) if s.phase == "target")
    n_source = make_encoder(cfg.source.features, "cpu").n_features
    run = TorchRun(describe(block_setup(cfg, Block(spec, 0, cfg.trials), torch.zeros(cfg.trials, 3, n_source))))
    trainer, seen = run.trainer, {}
    n_active = trainer.q.n_active
    with torch.no_grad():
        trainer.q.weight.copy_((Q / n_active)[None, :, None].expand_as(trainer.q.weight))
        trainer.shaping.phi.weight.copy_((PHI / n_active)[None, :, None].expand_as(trainer.shaping.phi.weight))
    update = trainer.learner.update

    def spy(features, action, reward, next_values, next_action, next_greedy, *rest):
        seen.update(next_action=next_action.tolist(), next_greedy=next_greedy.tolist(), next_values=next_values)
        return update(features, action, reward, next_values, next_action, next_greedy, *rest)

    trainer.learner.update = spy
    trainer.step()
    return seen


def test_torch_path_corrected_selection_acts_on_q_plus_phi_and_watkins_cuts_on_q():
    seen = _torch_step(corrected=True)
    torch.testing.assert_close(seen["next_values"], Q.to(seen["next_values"].dtype).expand(2, 5))
    assert seen["next_action"] == [2, 2]  # argmax (Q + Phi), epsilon 0
    assert seen["next_greedy"] == [False, False]  # not greedy on Q: Watkins cuts Q's traces


def test_torch_path_without_correction_acts_and_cuts_on_q():
    seen = _torch_step(corrected=False)
    assert seen["next_action"] == [0, 0] and seen["next_greedy"] == [True, True]


def test_fused_td_target_discounts_the_next_value():
    """test_kernel_updates' set-up (Q(x, a) = -1, r = -1, max q' = 3, one older trace) at gamma 0.9, lambda 0.9:
    delta = r + gamma max q' - Q(x, a) = -1 + 2.7 + 1 = 2.7, alpha delta = 0.27; the older trace is
    (gamma lambda) = 0.81 at the update and every trace decays by 0.81 after it."""
    gamma, gl = 0.9, 0.81
    _, theta, live, _, _ = one_step("q_lambda", GREEDY, gamma=gamma)
    step = 0.1 * (-1.0 + gamma * 3.0 - (-1.0))
    expected = np.zeros_like(theta[0])
    expected[:, 58] = [1.0, 0.5, -1.0 + step]
    expected[:, 180] = [2.0, 0.5, step]
    expected[1, 7] = gl * step
    np.testing.assert_allclose(theta[0], expected, rtol=0, atol=1e-12)
    assert live == pytest.approx({(58, 2): gl, (180, 2): gl, (7, 1): gl * gl})
