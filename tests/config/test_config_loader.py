"""Config loading: profiles, overrides, fraction parsing, round trip and every error case."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from pts_torchrl.config import (
    ConfigError,
    ExperimentConfig,
    available_profiles,
    config_to_dict,
    dump_config,
    load_config,
    parse_float,
)

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
MC = CONFIGS / "mountain_car.yaml"


def _write(tmp_path: Path, edit) -> Path:
    """A copy of the Mountain Car config with ``edit(raw)`` applied."""
    raw = yaml.safe_load(MC.read_text())
    edit(raw)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


@pytest.mark.parametrize("family", ["mountain_car", "cart_pole", "mario"])
@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_shipped_configs_load_and_round_trip(tmp_path, family, profile):
    cfg = load_config(CONFIGS / f"{family}.yaml", profile)
    assert isinstance(cfg, ExperimentConfig) and cfg.profile == profile
    again = load_config(dump_config(cfg, tmp_path / "config.yaml"))
    assert again == cfg
    assert config_to_dict(again) == config_to_dict(cfg)


def test_spec_section3_values():
    mc = load_config(MC, "paper")
    assert mc.source.learner.alpha == pytest.approx(0.1 / 14)
    assert mc.target.learner.alpha == pytest.approx(0.2 / 14)
    assert mc.transfer.pts.beta == pytest.approx(0.5 / 14)
    assert mc.source.learner.initial_value == -250.0  # a Q value, not divided by the tilings
    assert mc.target.learner.kind == "sarsa_lambda" and mc.source.learner.kind == "q_lambda"
    assert (mc.trials, mc.source.episodes, mc.target.episodes) == (100, 100, 1000)
    cp = load_config(CONFIGS / "cart_pole.yaml", "paper")
    assert cp.source.shaping.kind == "cart_pole_angle" and cp.source.shaping.scale == 100.0
    assert (cp.source.env.pole_mass, cp.target.env.pole_mass) == (0.1, 1.0)
    assert cp.target_learner("ppr").initial_value == -1.0
    assert cp.target_learner("pts+ppr").initial_value == -1.0
    assert cp.target_learner("pts").initial_value == 0.0
    assert cp.source.features.n_active == 32
    mario = load_config(CONFIGS / "mario.yaml", "paper")
    assert mario.transfer.source_episodes == (10, 100)
    assert mario.source.env.level.enemies is False and mario.target.env.level.enemies is True
    assert mario.target.features.n_active == 1 and mario.target.features.n_states == 7072


def test_quick_is_default_profile_and_listed():
    assert available_profiles(MC) == ("quick", "paper")
    cfg = load_config(MC)
    assert cfg.profile == "quick" and cfg.trials == 20 and cfg.target.episodes == 200
    assert cfg.source.episodes == 100


def test_overrides_apply_after_profile():
    cfg = load_config(MC, "paper", ["trials=3", "transfer.methods=[base, pts]", "source.learner.alpha=0.3/14",
                                    "engine.backend=torch", "transfer.initial_value_overrides.ppr=-5"])
    assert cfg.trials == 3 and cfg.transfer.methods == ("base", "pts")
    assert cfg.source.learner.alpha == pytest.approx(0.3 / 14)
    assert cfg.engine.backend == "torch" and cfg.transfer.initial_value_overrides == {"ppr": -5.0}
    assert cfg.target.episodes == 1000


def test_resolved_config_keeps_overrides(tmp_path):
    cfg = load_config(MC, "quick", ["trials=5"])
    path = dump_config(cfg, tmp_path / "config.yaml")
    assert load_config(path).trials == 5
    assert load_config(path, "quick") == cfg
    with pytest.raises(ConfigError, match="defines no profiles"):
        load_config(path, "paper")


@pytest.mark.parametrize(("text", "value"), [("0.1/14", 0.1 / 14), (" 1 / 4 ", 0.25), ("1e-3", 1e-3),
                                             (3, 3.0), (0.5, 0.5), ("-2.5/5", -0.5), ("1.5e2/3", 50.0)])
def test_parse_float(text, value):
    assert parse_float(text) == pytest.approx(value)


@pytest.mark.parametrize("text", ["0.1/0", "1/2/3", "pi/4", "abc", True, None, "1 / x"])
def test_parse_float_rejects(text):
    with pytest.raises(ValueError):
        parse_float(text)


def _error(path, *overrides, profile=None) -> str:
    with pytest.raises(ConfigError) as info:
        load_config(path, profile, overrides)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_unknown_key_in_file_suggests(tmp_path):
    path = _write(tmp_path, lambda raw: raw["source"]["learner"].update(alpah=0.1))
    message = _error(path)
    assert str(path) in message and "source.learner.alpah" in message and "did you mean 'alpha'" in message


def test_unknown_key_in_override_suggests():
    message = _error(MC, "trails=5")
    assert str(MC) in message and "trails" in message and "did you mean 'trials'" in message


def test_unknown_key_in_profile(tmp_path):
    path = _write(tmp_path, lambda raw: raw["profiles"]["quick"].update({"target.episdes": 5}))
    message = _error(path)
    assert "target.episdes" in message and "did you mean 'episodes'" in message and "profile 'quick'" in message


def test_wrong_type():
    message = _error(MC, "trials=many")
    assert "trials" in message and "an integer" in message and "override 'trials=many'" in message
    message = _error(MC, "source.learner.alpha=fast")
    assert "source.learner.alpha" in message and "number" in message
    assert "must be true/false" in _error(MC, "transfer.pts.static=3")


@pytest.mark.parametrize(("override", "key", "allowed"), [
    ("source.learner.alpha=-0.1", "source.learner.alpha", "(0.0, 1.0]"),
    ("target.learner.epsilon=1.5", "target.learner.epsilon", "[0.0, 1.0]"),
    ("target.learner.lmbda=-0.1", "target.learner.lmbda", "[0.0, 1.0]"),
    ("source.learner.gamma=0", "source.learner.gamma", "(0.0, 1.0]"),
    ("source.learner.gamma=1.01", "source.learner.gamma", "(0.0, 1.0]"),
    ("trials=0", "trials", "[1, inf)"),
])
def test_impossible_values(override, key, allowed):
    message = _error(MC, override)
    assert f"{key}:" in message and allowed in message


def test_unknown_method_env_mapping_profile():
    message = _error(MC, "transfer.methods=[base, pts_ppr]")
    assert "transfer.methods[1]" in message and "did you mean 'pts+ppr'" in message
    assert "override 'transfer.methods=[base, pts_ppr]'" in message
    message = _error(MC, "target.env.name=mountain_car_4d")
    assert "target.env.name" in message and "'mountain_car_3d'" in message
    message = _error(MC, "transfer.mapping=identiy")
    assert "transfer.mapping" in message and "did you mean 'identity'" in message
    message = _error(MC, profile="papr")
    assert "profile" in message and "did you mean 'paper'" in message and "quick, paper" in message


def test_mapping_must_fit_envs():
    message = _error(MC, "transfer.mapping=mario_drop_enemies")
    assert "transfer.mapping" in message and "mountain_car_2d -> mountain_car_3d" in message


def test_empty_methods_and_bad_source_episodes():
    assert "transfer.methods: must list at least one" in _error(MC, "transfer.methods=[]")
    assert "lists a method twice" in _error(MC, "transfer.methods=[pts, pts]")
    message = _error(MC, "transfer.source_episodes=[25, 500]")
    assert "transfer.source_episodes[1]" in message and "source.episodes = 100" in message


def test_env_specific_checks():
    assert "target.env.pole_mass" in _error(MC, "target.env.pole_mass=1.0")
    assert "source.features.ranges" in _error(MC, "source.features.ranges=[[-1.2, 0.6]]")
    assert "lo < hi" in _error(MC, "source.features.ranges=[[0.6, -1.2], [-0.07, 0.07]]")
    assert "cart_pole_angle" in _error(MC, "source.shaping.kind=cart_pole_angle")
    assert "engine.device" in _error(MC, "engine.device=tpu")


def test_missing_required_key(tmp_path):
    path = _write(tmp_path, lambda raw: raw["target"]["learner"].pop("alpha"))
    message = _error(path)
    assert "target.learner.alpha: missing required key" in message


def test_missing_file(tmp_path):
    message = _error(tmp_path / "nope.yaml")
    assert "nope.yaml" in message and "not found" in message


def test_bad_override_syntax():
    assert "expected 'dotted.key=value'" in _error(MC, "trials")


def test_frozen():
    cfg = load_config(MC)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.trials = 3  # type: ignore[misc]


def test_options_the_fused_engine_cannot_run_are_refused_in_one_line():
    message = _error(MC, "target.env.start=uniform")
    assert "target.env.start" in message and "engine.backend: torch" in message
    assert load_config(MC, None, ["target.env.start=uniform", "engine.backend=torch"]).target.env.start == "uniform"
    mario = "configs/mario.yaml"
    message = _error(mario, "transfer.mapping=identity")
    assert "transfer.mapping" in message and "engine.backend: torch" in message
    assert load_config(mario, None, ["transfer.mapping=identity", "transfer.methods=[base]"]).transfer.mapping == "identity"
