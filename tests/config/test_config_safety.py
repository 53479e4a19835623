"""Config inputs that ran silently or blew up: non-finite numbers, duplicate keys, alias bombs, paths, memory."""
from __future__ import annotations

import pytest

from pts_torchrl.config import ConfigError, check_memory, estimate_memory, load_config

MC = "configs/mountain_car.yaml"


@pytest.mark.parametrize("override, key", [("source.learner.alpha=.inf", "source.learner.alpha"),
                                           ("source.learner.epsilon=.nan", "source.learner.epsilon"),
                                           ("target.features.ranges=[[-1.2, .inf], [0, 1], [0, 1], [0, 1]]",
                                            "target.features.ranges[0][1]")])
def test_non_finite_numbers_are_refused(override, key):
    with pytest.raises(ConfigError, match=rf"{key.replace('[', '.').replace(']', '.')}: must be a finite number"):
        load_config(MC, "quick", [override])


def test_duplicate_keys_are_refused(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text(open(MC).read() + "seed: 7\n")
    with pytest.raises(ConfigError, match="duplicate key 'seed'"):
        load_config(path)


def test_nested_aliases_are_refused_with_a_short_message(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, "
              f"*a{i - 1}, *a{i - 1}]" for i in range(1, 9)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines + ["experiment: *a8"]) + "\n")
    with pytest.raises(ConfigError, match="nested YAML aliases") as error:
        load_config(path)
    assert len(str(error.value)) < 300


def test_source_episodes_must_be_distinct():
    with pytest.raises(ConfigError, match=r"transfer.source_episodes: lists an episode count twice: \[2, 2\]"):
        load_config(MC, "quick", ["transfer.source_episodes=[2, 2]"])


@pytest.mark.parametrize("name", ["../../..", "a/b", "", ".hidden"])
def test_experiment_names_cannot_leave_the_results_directory(name):
    with pytest.raises(ConfigError, match="experiment: must be a name of letters"):
        load_config(MC, "quick", [f"experiment='{name}'"])


def test_a_directory_a_device_and_a_binary_file_are_named(tmp_path):
    with pytest.raises(ConfigError, match="config file is a directory"):
        load_config(tmp_path)
    with pytest.raises(ConfigError, match="config file is not a regular file"):
        load_config("/dev/null")
    (tmp_path / "bin.yaml").write_bytes(bytes(range(256)))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(tmp_path / "bin.yaml")


def test_the_memory_estimate_refuses_a_table_that_cannot_fit():
    cfg = load_config(MC, "quick", ["target.features.tiles_per_dim=100000"])
    need, largest = estimate_memory(cfg)
    n_features = 14 * 100001**4
    assert largest == f"mountain_car_3d Q table [20, 5, {n_features}]" and need >= 2 * 2 * 20 * 5 * n_features * 8
    with pytest.raises(ConfigError, match=r"needs about .* PiB of memory .* more than the 1.0 GiB available"):
        check_memory(cfg, available=2**30)
    quick = load_config(MC, "quick")
    check_memory(quick, available=2**40)  # the quick profile fits
    with pytest.raises(ConfigError, match="draw chunks"):
        check_memory(load_config(MC, "quick", ["engine.chunk_steps=1000000000"]), available=2**40)
    with pytest.raises(ConfigError, match="episodes.csv rows"):
        check_memory(load_config(MC, "quick", ["target.episodes=1000000000"]), available=2**40)


def test_the_memory_estimate_counts_every_source_and_each_ensemble_head():
    ss = "configs/several_sources_mountain_car.yaml"
    one = estimate_memory(load_config(ss, None, ["transfer.sources=[{kind: task}]", "transfer.methods=[pts]"]))[0]
    mean = estimate_memory(load_config(ss, None, ["transfer.methods=[pts]"]))[0]
    ensemble = estimate_memory(load_config(ss, "majority"))[0]
    q_table = 30 * 5 * 14 * 11**4 * 8  # the MC3D Q table of 30 trials, float64
    source_table = 30 * 3 * 14 * 11**2 * 8
    assert mean - one == 2 * source_table  # one more source table (held twice, as every table)
    assert ensemble - mean >= 2 * 2 * q_table  # Q_2 and Phi_2, twice
