"""``transfer.sources`` and ``transfer.combine``: clear one-line errors for bad keys and what an engine cannot run."""
from __future__ import annotations

import pytest

from pts_torchrl.config import ConfigError, load_config

TWO = "transfer.sources=[{mapping: mountain_car_3d_to_2d_x}, {mapping: mountain_car_3d_to_2d_y}]"


def load(*overrides):
    return load_config("configs/mountain_car.yaml", "quick", ["engine.backend=torch", *overrides])


def test_two_sources_load():
    cfg = load(TWO, "transfer.combine={rule: ensemble, vote: rank}")
    assert [s.mapping for s in cfg.transfer.sources] == ["mountain_car_3d_to_2d_x", "mountain_car_3d_to_2d_y"]
    assert cfg.transfer.combine.vote == "rank" and cfg.transfer.combine.library == "prq"


@pytest.mark.parametrize("overrides, message", [
    (["transfer.sources=[{kind: tsk}]"], r"transfer\.sources\[0\]\.kind: must be one of .*did you mean 'task'"),
    (["transfer.sources=[{kind: task, path: x.npz}]"], r"transfer\.sources\[0\]\.path: is not a key of kind 'task'"),
    (["transfer.sources=[{kind: demonstrations}]"], r"transfer\.sources\[0\]\.path: must name the demonstrations"),
    (["transfer.sources=[{kind: demonstrations, path: nowhere.npz}]"], r"\.path: no such file: 'nowhere\.npz'"),
    (["transfer.sources=[{kind: random}]"], r"transfer\.sources\[0\]\.seed: must be set"),
    (["transfer.sources=[{episodes: 500}]"], r"transfer\.sources\[0\]\.episodes: must lie in \[1, source\.episodes"),
    (["transfer.sources=[{mapping: identity}]"], r"transfer\.sources\[0\]\.mapping: 'identity' connects the same env"),
    (["transfer.sources=[{epsiodes: 5}]"], r"transfer\.sources\[0\]\.epsiodes: unknown key; did you mean 'episodes'"),
    ([TWO, "transfer.combine.vote=plurality"], r"transfer\.combine\.vote: must be one of 'majority', 'rank', 'sum'"),
    ([TWO, "engine.backend=fused", "transfer.combine.rule=ensemble"],
     r"transfer\.combine\.rule: 'ensemble' .* needs engine\.backend: torch"),
    ([TWO, "transfer.combine.rule=ensemble", "transfer.pts.corrected_selection=true"], r"corrected_selection: false"),
    ([TWO, "transfer.combine.rule=ensemble", "target.learner.episode_end=authors_code"], r"episode_end: standard"),
])
def test_bad_sources_are_one_line_errors(overrides, message):
    with pytest.raises(ConfigError, match=message) as error:
        load(*overrides)
    assert "\n" not in str(error.value)


def test_one_task_source_runs_on_the_fused_engine_too():
    assert load("engine.backend=fused", "transfer.sources=[{kind: task}]").transfer.sources[0].kind == "task"


def test_an_artifact_of_another_tile_coder_is_refused_without_a_trial(tmp_path):
    import torch

    from pts_torchrl.experiments.several_sources import artifact_weights
    from pts_torchrl.modules import LinearQ, TileCoder, save_source_policy
    from pts_torchrl.modules.source_policy import GreedySourcePolicy

    cfg = load_config("configs/several_sources_mountain_car.yaml", None, ["engine.backend=torch"])
    coder = TileCoder(14, 8, [(-1.2, 0.6), (-0.07, 0.07)])  # 8 tiles per dimension, the config's 10
    policy = GreedySourcePolicy(coder, LinearQ.from_weight(torch.zeros(30, 3, coder.n_features), 14))
    path = save_source_policy(tmp_path / "other.pt", policy, source_env="mountain_car_2d", episodes=1, seed=0)
    entry = cfg.transfer.sources[0].__class__(kind="artifact", path=str(path))
    with pytest.raises(ValueError, match="not source.features'.*give the entry a trial"):
        artifact_weights(cfg, entry)
    same = TileCoder(14, 10, [(-1.2, 0.6), (-0.07, 0.07)])
    weights = torch.randn(30, 3, same.n_features, dtype=torch.float64)
    path = save_source_policy(tmp_path / "same.pt", GreedySourcePolicy(same, LinearQ.from_weight(weights, 14)),
                              source_env="mountain_car_2d", episodes=1, seed=0)
    assert torch.equal(artifact_weights(cfg, entry.__class__(kind="artifact", path=str(path))), weights)
