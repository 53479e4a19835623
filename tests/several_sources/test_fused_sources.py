"""Several sources on the fused engine: the torch path's numbers, bit for bit (episodes and final Q weights)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from engine_runs import target_results
from pts_torchrl.config import ConfigError, load_config

MOUNTAIN_CAR = ["trials=3", "source.episodes=4", "target.episodes=4", "transfer.source_episodes=[4]",
                "source.env.max_episode_steps=300", "target.env.max_episode_steps=300", "checkpoint_every_s=0",
                "transfer.methods=[ppr,pts,pts+ppr]", "transfer.combine.tau_step=0.5"]
CART_POLE = ["trials=3", "source.episodes=6", "target.episodes=5", "transfer.source_episodes=[6]",
             "source.env.max_episode_steps=200", "target.env.max_episode_steps=200", "checkpoint_every_s=0",
             "engine.dtype=float64", "transfer.methods=[ppr,pts,pts+ppr]"]
DEMOS = "configs/demonstrations/mountain_car_2d_scripted_5.npz"


def assert_engines_agree(tmp_path, config, overrides):
    torch_path = target_results(load_config(config, None, [*overrides, "engine.backend=torch"]), tmp_path / "torch")
    fused = target_results(load_config(config, None, [*overrides, "engine.backend=fused"]), tmp_path / "fused")
    assert torch_path.keys() == fused.keys() and torch_path
    for name, (steps, returns, weights) in torch_path.items():
        other = fused[name]
        assert np.array_equal(steps, other[0]) and np.array_equal(returns, other[1]), name
        assert torch.equal(weights.to(torch.float64), other[2]), name


@pytest.mark.parametrize("library", ["prq", "uniform"])
def test_two_mappings_as_two_sources_match_the_torch_path(tmp_path, library):
    assert_engines_agree(tmp_path, "configs/several_sources_mountain_car.yaml",
                         [*MOUNTAIN_CAR, f"transfer.combine.library={library}"])


def test_demonstrations_and_a_learned_source_match_the_torch_path(tmp_path):
    assert_engines_agree(tmp_path, "configs/demonstrations_mountain_car.yaml", [
        *MOUNTAIN_CAR, f"transfer.sources=[{{kind: demonstrations, path: {DEMOS}}}, {{kind: task, episodes: 2}}]"])


def test_one_demonstration_source_matches_the_torch_path(tmp_path):
    assert_engines_agree(tmp_path, "configs/demonstrations_mountain_car.yaml",
                         [*MOUNTAIN_CAR, "transfer.methods=[ppr,pts]", "transfer.pts.static=true"])


def test_three_sources_with_a_random_one_match_the_torch_path(tmp_path):
    assert_engines_agree(tmp_path, "configs/several_sources_cart_pole.yaml", [
        *CART_POLE, "transfer.sources=[{kind: task, episodes: 2}, {kind: random, seed: 1}, {kind: task, episodes: 6}]"])


@pytest.mark.parametrize("overrides, key", [
    (["transfer.combine.rule=ensemble"], "transfer.combine.rule"),
    (["transfer.sources=[{kind: artifact, path: configs/mountain_car.yaml}]"], "transfer.sources[0]"),
])
def test_what_the_fused_engine_refuses_is_named(overrides, key):
    with pytest.raises(ConfigError, match=key.replace("[", r"\[")):
        load_config("configs/several_sources_mountain_car.yaml", None, ["engine.backend=fused", *overrides])
