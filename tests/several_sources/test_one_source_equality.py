"""``transfer.sources: [one entry]`` is today's single-source run, bit for bit (episodes and final Q weights)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from engine_runs import target_results
from pts_torchrl.config import load_config

TINY = ["engine.backend=torch", "trials=3", "source.episodes=4", "target.episodes=3", "transfer.source_episodes=[4]",
        "source.env.max_episode_steps=300", "target.env.max_episode_steps=300", "checkpoint_every_s=0",
        "transfer.methods=[ppr,pts,pts+ppr]"]


@pytest.mark.parametrize("entry", ["{kind: task}", "{kind: task, episodes: 4, mapping: mountain_car_3d_to_2d}"])
def test_one_task_source_gives_todays_numbers(tmp_path, entry):
    today = target_results(load_config("configs/mountain_car.yaml", "quick", TINY), tmp_path / "today")
    listed = target_results(load_config("configs/mountain_car.yaml", "quick", [*TINY, f"transfer.sources=[{entry}]"]),
                            tmp_path / "listed")
    assert today.keys() == listed.keys()
    for name, (steps, returns, weights) in today.items():
        other = listed[name]
        assert np.array_equal(steps, other[0]) and np.array_equal(returns, other[1]), name
        assert torch.equal(weights, other[2]), name
