"""A memory estimate of an experiment, checked before anything is allocated or written.

Runs are sequential, so the peak is the largest run: its Q table ``[B, A, F]`` (and Phi's, for
PTS; one of each per source for the ensemble of ``transfer.sources``) and the loaded source tables, twice (the checkpoint copies them), the lazily applied traces (one
live visit per feature and table, 8 bytes, plus the rings ``[B, L, n_active]`` of visits and the per-step
prefix sums and cuts, ``L`` the updates until ``(gamma lambda)^L`` falls under the threshold), two draw
chunks ``[T, B, 2, N_DRAWS]`` float64 and the ``[B, episodes]`` results; plus, at the end, the
``episodes.csv`` rows of every run (about 300 bytes each in Python).
"""
from __future__ import annotations

import math
import os

from pts_torchrl.config.schema import ExperimentConfig, FeaturesConfig, LearnerConfig, TaskConfig
from pts_torchrl.config.yaml_io import ConfigError
from pts_torchrl.facts.draw_slots import N_DRAWS
from pts_torchrl.facts.traces import trace_length

__all__ = ["available_memory", "check_memory", "estimate_memory"]

_ROW_BYTES = 300
_TRIAL_BYTES = 4096  # env state, specs, per-trial counters


def _features(features: FeaturesConfig, n_dims: int) -> int:
    if features.kind == "tabular":
        return features.n_states or 1
    return features.n_tilings * (features.tiles_per_dim + 1) ** n_dims


def _trace_steps(learner: LearnerConfig) -> int:
    """``L``, the updates one trace visit receives (the engines' own :func:`~pts_torchrl.facts.traces.trace_length`;
    its longest, 10,000, where the traces would live longer: the config refuses those elsewhere)."""
    try:
        return trace_length(learner.gamma * learner.lmbda, learner.trace_threshold)
    except ValueError:
        return 10_000


def _table(task: TaskConfig, batch: int, itemsize: int) -> tuple[int, str]:
    n_features = _features(task.features, len(task.features.ranges) or 1)
    from pts_torchrl.envs.registry import ENVS  # the envs import torch: only when estimating

    shape = [batch, ENVS[task.env.name].N_ACTIONS, n_features]
    return math.prod(shape) * itemsize, f"{task.env.name} Q table {shape}"


def estimate_memory(cfg: ExperimentConfig) -> tuple[int, str]:
    """Bytes at the peak of the experiment and the largest item, e.g. ``(6.6e12, "mountain_car_3d Q table [...]")``."""
    batch, itemsize = cfg.trials, 4 if cfg.engine.dtype == "float32" else 8
    draws = 2 * cfg.engine.chunk_steps * batch * 2 * N_DRAWS * 8
    source, source_name = _table(cfg.source, batch, itemsize)
    target, target_name = _table(cfg.target, batch, itemsize)
    transfer = any(m != "base" for m in cfg.transfer.methods)
    pts = any(m.startswith("pts") for m in cfg.transfer.methods)

    def run(task: TaskConfig, learner: LearnerConfig, tables: int, structures: int) -> int:
        steps = _trace_steps(learner)
        per_feature = _features(task.features, len(task.features.ranges) or 1) * 8
        traces = batch * structures * (per_feature + steps * (task.features.n_active + 4) * 8)
        return 2 * tables + traces + draws + batch * (task.episodes * 16 + _TRIAL_BYTES)

    n_sources = max(1, len(cfg.transfer.sources))
    heads = n_sources if n_sources > 1 and cfg.transfer.combine.rule == "ensemble" and pts else 1  # Q_k, Phi_k
    peak_source = run(cfg.source, cfg.source.learner, source, 1)
    peak_target = run(cfg.target, cfg.target.learner,
                      target * (2 if pts else 1) * heads + (source * n_sources if transfer else 0),
                      (2 if pts else 1) * heads)
    rows = batch * (cfg.source.episodes + len(cfg.transfer.source_episodes) * len(cfg.transfer.methods)
                    * cfg.target.episodes) * _ROW_BYTES
    largest = max((source, source_name), (target, target_name), (draws, f"draw chunks [{cfg.engine.chunk_steps}, "
                  f"{batch}, 2, {N_DRAWS}]"), (rows, "the episodes.csv rows"))
    return max(peak_source, peak_target, rows), largest[1]


def available_memory() -> int | None:
    """Bytes of memory available now (``MemAvailable``), or ``None`` where the system does not say."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} PiB"


def check_memory(cfg: ExperimentConfig, available: int | None = None) -> None:
    """Refuse, with the numbers, a config whose estimate exceeds the available memory."""
    available = available_memory() if available is None else available
    need, largest = estimate_memory(cfg)
    if available is not None and need > available:
        raise ConfigError(f"{cfg.experiment}: needs about {_size(need)} of memory (largest: {largest}), more than "
                          f"the {_size(available)} available; lower trials, features.tiles_per_dim, "
                          "engine.chunk_steps or the episodes")
