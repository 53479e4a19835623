"""Checks of a built config that need more than one field's range: names, bounded overrides, the env's own
rules, fused."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pts_torchrl.config.schema import MAX_MAGNITUDE, ExperimentConfig
from pts_torchrl.config.yaml_io import ConfigError, short_repr
from pts_torchrl.facts.mario import N_STATES


def check_override_key(path: Path, dotted: str) -> None:
    """Refuse ``--set profile=...``: the profile's values were applied already, so it would only relabel them."""
    if dotted == "profile":
        raise ConfigError(f"{path}: profile: choose the profile with --profile NAME, not --set (the label must "
                          "name the values that were applied)")


def check_values(ctx: Any, cfg: ExperimentConfig, name_re: re.Pattern) -> None:
    """The profile's name (it names the results directory), the per-method initial values, Mario's states."""
    if cfg.profile is not None and not name_re.match(cfg.profile):
        raise ctx.error("profile", "must be a name of letters, digits and _ . + - (it names the results directory), "
                                   f"got {short_repr(cfg.profile)}")
    for method, value in cfg.transfer.initial_value_overrides.items():
        if not abs(value) <= MAX_MAGNITUDE:
            raise ctx.error(f"transfer.initial_value_overrides.{method}",
                            f"must lie in [{-MAX_MAGNITUDE:g}, {MAX_MAGNITUDE:g}], got {value!r}")
    for key, task in (("source", cfg.source), ("target", cfg.target)):
        if task.env.name == "mario":
            if task.features.n_states != N_STATES:
                raise ctx.error(f"{key}.features.n_states", f"must be {N_STATES} for mario (the states of its "
                                                            f"abstraction), got {task.features.n_states}")


def validate_fused(ctx: Any, cfg: ExperimentConfig) -> None:
    """Refuse what the fused engine cannot run, rather than run it differently from the torch path."""
    from pts_torchrl.envs.registry import FUSED_KERNELS  # the envs import torch: only when validating

    for key, task in (("source", cfg.source), ("target", cfg.target)):
        if task.env.name not in FUSED_KERNELS and task.env.name != "mario":
            raise ctx.error(f"{key}.env.name", f"{task.env.name!r} needs engine.backend: torch (the fused backend "
                                               f"runs {', '.join([*FUSED_KERNELS, 'mario'])})")
        if task.env.start != "fixed":
            raise ctx.error(f"{key}.env.start", f"{task.env.start!r} needs engine.backend: torch (the fused "
                                                "backend runs fixed starts)")
    transfers = set(cfg.transfer.methods) - {"base"}
    if cfg.target.env.name == "mario" and transfers and cfg.transfer.mapping != "mario_drop_enemies":
        raise ctx.error("transfer.mapping", f"{cfg.transfer.mapping!r} on Mario needs engine.backend: torch (the "
                                            "fused Mario kernel maps states by mario_drop_enemies)")


_ENV_OPTIONS = ("pole_mass", "level")
"""The optional ``env`` fields; each env names those it takes (``CONFIG_OPTIONS``, envs/registry.py)."""


def check_env(ctx: Any, env: Any, key: str) -> type:
    """The registered class of ``env`` (an :class:`~pts_torchrl.config.schema.EnvConfig` of a registered name),
    once the env's own rules hold: the optional fields it takes (``CONFIG_OPTIONS``), its starts
    (``START_MODES``)."""
    from pts_torchrl.envs.registry import ENVS  # the envs import torch: only when validating

    env_class = ENVS[env.name]
    for option in _ENV_OPTIONS:
        if (getattr(env, option) is None) == (option in env_class.CONFIG_OPTIONS):
            takers = [name for name, cls in ENVS.items() if option in cls.CONFIG_OPTIONS]
            raise ctx.error(f"{key}.env.{option}", f"must be set for {' and '.join(takers) or 'no env'} and only for "
                                                   f"{'it' if len(takers) == 1 else 'them'} (env {env.name!r})")
    if env.start not in env_class.START_MODES:
        takers = [name for name, cls in ENVS.items() if env.start in cls.START_MODES]
        raise ctx.error(f"{key}.env.start", f"{env.start!r} is an option of {', '.join(takers)}; {env.name} allows "
                                            f"{', '.join(map(repr, env_class.START_MODES))}")
    return env_class


def check_mapping(ctx: Any, key: str, name: str, pair: tuple[str, str]) -> None:
    """Refuse a mapping that does not connect the (source env, target env) ``pair``."""
    from pts_torchrl.envs.registry import MAPPING_ENVS  # the envs import torch: only when validating

    envs = MAPPING_ENVS[name]
    if (envs is None and pair[0] != pair[1]) or (envs is not None and envs != pair):
        expected = "the same env for source and target" if envs is None else f"{envs[0]} -> {envs[1]}"
        raise ctx.error(key, f"{name!r} connects {expected}, not {pair[0]} -> {pair[1]}")


_SOURCE_KEYS = {"task": ("episodes",), "artifact": ("path", "trial"), "demonstrations": ("path",), "random": ("seed",)}
"""The keys of a ``transfer.sources`` entry each kind takes (``mapping`` is every kind's)."""


def check_fused_sources(ctx: Any, cfg: ExperimentConfig) -> None:
    """What the fused engine runs of ``transfer.sources``: task, random and demonstrations entries, combined by
    ``mean`` (one Phi on the mean R_pi; PPR's library), on tile-coded classic control."""
    transfer = cfg.transfer
    if len(transfer.sources) == 1 and transfer.sources[0].kind == "task":
        return
    for i, entry in enumerate(transfer.sources):
        if entry.kind == "artifact":
            raise ctx.error(f"transfer.sources[{i}]", "artifact sources need engine.backend: torch")
    if cfg.target.env.name == "mario":
        raise ctx.error("transfer.sources", "several sources on Mario need engine.backend: torch")
    if len(transfer.sources) > 1 and transfer.combine.rule == "ensemble":
        raise ctx.error("transfer.combine.rule", "'ensemble' (one Q and one Phi per source) needs "
                                                 "engine.backend: torch; 'mean' runs on the fused engine")


def check_sources(ctx: Any, cfg: ExperimentConfig) -> None:
    """``transfer.sources`` and ``transfer.combine``: each entry's keys, files and mapping; what the engines run."""
    transfer, pair = cfg.transfer, (cfg.source.env.name, cfg.target.env.name)
    for i, entry in enumerate(transfer.sources):
        key = f"transfer.sources[{i}]"
        for name in ("episodes", "path", "trial", "seed"):
            wanted = name in _SOURCE_KEYS[entry.kind]
            if getattr(entry, name) is not None and not wanted:
                raise ctx.error(f"{key}.{name}", f"is not a key of kind {entry.kind!r} (it takes "
                                                 f"{', '.join([*_SOURCE_KEYS[entry.kind], 'mapping'])})")
        if entry.kind in ("artifact", "demonstrations") and entry.path is None:
            raise ctx.error(f"{key}.path", f"must name the {entry.kind} file")
        if entry.path is not None and not Path(entry.path).is_file():
            raise ctx.error(f"{key}.path", f"no such file: {entry.path!r} (relative paths start in the working "
                                           "directory)")
        if entry.kind == "random" and entry.seed is None:
            raise ctx.error(f"{key}.seed", "must be set for a random source (its weights are drawn from it)")
        if entry.episodes is not None and entry.episodes > cfg.source.episodes:
            raise ctx.error(f"{key}.episodes", f"must lie in [1, source.episodes = {cfg.source.episodes}], got "
                                               f"{entry.episodes}")
        check_mapping(ctx, f"{key}.mapping", entry.mapping or transfer.mapping, pair)
    if cfg.engine.backend == "fused" and transfer.sources:
        check_fused_sources(ctx, cfg)
    if len(transfer.sources) > 1 and transfer.combine.rule == "ensemble":
        if cfg.target.learner.episode_end != "standard":
            raise ctx.error("transfer.combine.rule", "'ensemble' runs target.learner.episode_end: standard")
        if transfer.pts.corrected_selection:
            raise ctx.error("transfer.combine.rule", "'ensemble' chooses actions by its vote: set "
                                                     "transfer.pts.corrected_selection: false")
