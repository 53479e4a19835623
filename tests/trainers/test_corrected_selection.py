"""Corrected (Q + Phi) action selection: the torch path equals the fused path too."""
from __future__ import annotations

import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.experiments.experiment import Experiment


@pytest.mark.slow  # CI: about 1.5 min; test_option_space_equality covers corrected selection on both engines
def test_corrected_selection_runs_identically_on_both_paths(tmp_path):
    torch.set_num_threads(1)
    texts = []
    for backend in ("fused", "torch"):
        cfg = load_config("configs/mountain_car.yaml", "quick", [
            "trials=2", "checkpoint_every_s=0", "source.episodes=6", "transfer.source_episodes=[6]",
            "target.episodes=2", "transfer.methods=[pts, pts+ppr]", "transfer.pts.corrected_selection=true",
            "target.env.max_episode_steps=400", "target.learner.kind=q_lambda", f"engine.backend={backend}"])
        experiment = Experiment(cfg, tmp_path / backend)
        experiment.write_header()
        texts.append(experiment.run().read_text())
    assert texts[0] == texts[1]
