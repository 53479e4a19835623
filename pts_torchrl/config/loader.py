"""Load an experiment YAML into an :class:`ExperimentConfig`, with profiles, overrides and checks.

Resolution order: the file's base keys, then the chosen profile's dotted-key overrides, then the
caller's ``overrides`` ("dotted.key=value", the value parsed as a YAML scalar or list). Every
failure raises :class:`ConfigError` with a one-line message naming the file, the dotted key and
what is allowed; a misspelt key gets the closest valid key as a suggestion.

Example:
    >>> cfg = load_config("configs/cart_pole.yaml", "quick", ["trials=5", "target.episodes=50"])
    >>> cfg.trials, cfg.target.episodes, cfg.target.env.pole_mass
    (5, 50, 1.0)
    >>> load_config(dump_config(cfg, "/tmp/resolved.yaml")) == cfg
    True
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

import yaml

from pts_torchrl._atomic import write_atomic
from pts_torchrl.config.checks import check_env, check_mapping, check_override_key, check_sources, check_values, \
    validate_fused
from pts_torchrl.config.schema import ExperimentConfig, TaskConfig
from pts_torchrl.config.yaml_io import ConfigError, check_size, read_yaml, safe_load, short_repr

__all__ = ["ConfigError", "available_profiles", "config_to_dict", "dump_config", "load_config",
           "parse_float"]

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBER_RE = re.compile(rf"^\s*{_NUMBER}\s*$")
_FRACTION_RE = re.compile(rf"^\s*({_NUMBER})\s*/\s*({_NUMBER})\s*$")
_DEVICE_RE = re.compile(r"^(cpu|cuda(:\d+)?)$")
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


def parse_float(value: Any) -> float:
    """A float from a number, a numeric string ("1e-3") or a fraction string ("0.1/14").

    Raises:
        ValueError: for anything else (booleans included) or a zero denominator.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        if _NUMBER_RE.match(value):
            return float(value)
        match = _FRACTION_RE.match(value)
        if match:
            denominator = float(match.group(2))
            if denominator == 0.0:
                raise ValueError(f"zero denominator in {value!r}")
            return float(match.group(1)) / denominator
    raise ValueError(f"expected a number or 'number/number', got {value!r}")


class _Context:
    """The file being loaded and where each overridden key came from, for error messages."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.origins: dict[str, str] = {}

    def error(self, key: str, problem: str) -> ConfigError:
        origin = next((o for k, o in self.origins.items() if key == k or key.startswith((k + ".", k + "["))), None)
        suffix = f" (set by {origin})" if origin else ""
        return ConfigError(f"{self.path}: {key or '<top level>'}: {problem}{suffix}")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _suggest(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _unwrap_optional(tp: Any) -> tuple[Any, bool]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0], len(args) < len(typing.get_args(tp))
    return tp, False


def _describe(tp: Any) -> str:
    tp, optional = _unwrap_optional(tp)
    origin = typing.get_origin(tp)
    if origin is Literal:
        text = "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    elif origin is tuple:
        args = typing.get_args(tp)
        inner = _describe(args[0])
        text = f"a list of {inner}" if args[-1] is Ellipsis else f"a list of {len(args)} x {inner}"
    elif origin is dict:
        text = f"a mapping {_describe(typing.get_args(tp)[0])} -> {_describe(typing.get_args(tp)[1])}"
    elif dataclasses.is_dataclass(tp):
        text = "a mapping with keys " + ", ".join(f.name for f in dataclasses.fields(tp))
    else:
        text = {int: "an integer", float: "a number (or 'a/b')", bool: "true/false", str: "a string"}[tp]
    return text + (" or null" if optional else "")


def _check_range(ctx: _Context, key: str, value: float, spec: tuple[Any, ...]) -> None:
    lo, hi, lo_open, hi_open = spec
    too_low = lo is not None and (value <= lo if lo_open else value < lo)
    too_high = hi is not None and (value >= hi if hi_open else value > hi)
    if too_low or too_high:
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        interval = f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"
        raise ctx.error(key, f"must lie in {interval}, got {value!r}")


def _build(ctx: _Context, tp: Any, value: Any, key: str) -> Any:
    """Coerce ``value`` to type ``tp`` (dataclass, Literal, tuple, dict, scalar), or raise."""
    tp, optional = _unwrap_optional(tp)
    if value is None:
        if optional:
            return None
        raise ctx.error(key, f"must be {_describe(tp)}, got null")
    origin = typing.get_origin(tp)
    wrong = ctx.error(key, f"must be {_describe(tp)}, got {short_repr(value)}")
    if dataclasses.is_dataclass(tp):
        return _build_dataclass(ctx, tp, value, key)
    if origin is Literal:
        allowed = typing.get_args(tp)
        if value not in allowed or isinstance(value, bool):
            raise ctx.error(key, f"must be {_describe(tp)}, got {short_repr(value)}{_suggest(str(value)[:80], allowed)}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise wrong
        args = typing.get_args(tp)
        if args[-1] is Ellipsis:
            return tuple(_build(ctx, args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise wrong
        return tuple(_build(ctx, a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise wrong
        key_tp, value_tp = typing.get_args(tp)
        return {_build(ctx, key_tp, k, _join(key, str(k))): _build(ctx, value_tp, v, _join(key, str(k)))
                for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise wrong
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise wrong
        return value
    if tp is float:
        try:
            number = parse_float(value)
        except ValueError:
            raise wrong from None
        if not math.isfinite(number):
            raise ctx.error(key, f"must be a finite number, got {number!r}")
        return number
    if tp is str:
        if not isinstance(value, str):
            raise wrong
        return value
    raise TypeError(f"unsupported config type {tp!r}")


def _build_dataclass(ctx: _Context, cls: type, value: Any, key: str) -> Any:
    if not isinstance(value, Mapping):
        raise ctx.error(key, f"must be {_describe(cls)}, got {short_repr(value)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in value:
        if name not in fields:
            raise ctx.error(_join(key, short_repr(name) if not isinstance(name, str) else name[:80]),
                            f"unknown key{_suggest(str(name), fields)} (allowed: {', '.join(fields)})")
    hints = _hints(cls)
    kwargs = {}
    for name, f in fields.items():
        sub = _join(key, name)
        if name not in value:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.error(sub, f"missing required key ({_describe(hints[name])})")
            continue
        built = _build(ctx, hints[name], value[name], sub)
        if "range" in f.metadata and built is not None:
            _check_range(ctx, sub, built, f.metadata["range"])
        kwargs[name] = built
    return cls(**kwargs)


def _check_dotted(ctx: _Context, dotted: str, label: str) -> None:
    """Refuse an override whose dotted key is not in the schema (suggesting the closest key)."""
    tp: Any = ExperimentConfig
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        here = ".".join(parts[: i + 1])
        tp, _ = _unwrap_optional(tp)
        if dataclasses.is_dataclass(tp):
            names = [f.name for f in dataclasses.fields(tp)]
            if part not in names:
                raise ConfigError(f"{ctx.path}: {here}: unknown key{_suggest(part, names)} "
                                  f"(allowed: {', '.join(names)}; in {label})")
            tp = _hints(tp)[part]
        elif typing.get_origin(tp) is dict and i == len(parts) - 1:
            return
        else:
            raise ConfigError(f"{ctx.path}: {here}: {'.'.join(parts[:i])} has no sub-keys (in {label})")


def _set_dotted(raw: dict[str, Any], dotted: str, value: Any) -> None:
    node = raw
    parts = dotted.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[parts[-1]] = value


def _profiles(ctx: _Context, raw: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    profiles = raw.get("profiles", {})
    if not isinstance(profiles, Mapping) or not all(isinstance(p, Mapping) for p in profiles.values()):
        raise ConfigError(f"{ctx.path}: profiles: must map profile names to dotted-key overrides")
    return {str(name): dict(body) for name, body in profiles.items()}


def available_profiles(path: str | Path) -> tuple[str, ...]:
    """The profile names a config file defines, in file order."""
    path = Path(path)
    return tuple(_profiles(_Context(path), read_yaml(path)))


def _parse_override(ctx: _Context, text: str) -> tuple[str, Any]:
    dotted, sep, value_text = text.partition("=")
    dotted = dotted.strip()
    if not sep or not dotted:
        raise ConfigError(f"{ctx.path}: override {text!r}: expected 'dotted.key=value'")
    try:
        value = safe_load(value_text) if value_text.strip() else None
        check_size(ctx.path, value)
    except yaml.YAMLError:
        raise ConfigError(f"{ctx.path}: {dotted}: cannot parse value {value_text!r} "
                          f"(override {text!r})") from None
    return dotted, value


def load_config(path: str | Path, profile: str | None = None,
                overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Load, resolve and check an experiment config.

    Args:
        path: the YAML file.
        profile: a name from the file's ``profiles``; ``None`` picks the file's ``profile`` key,
            else ``quick``. A resolved file (no ``profiles`` section, as written by
            :func:`dump_config`) accepts only ``None`` or the profile it records.
        overrides: ``"dotted.key=value"`` strings applied after the profile.

    Raises:
        ConfigError: naming the file, the dotted key and the allowed values.
    """
    path = Path(path)
    ctx = _Context(path)
    raw = read_yaml(path)
    profiles = _profiles(ctx, raw)
    raw.pop("profiles", None)
    recorded = raw.get("profile")
    if profiles:
        chosen = profile or recorded or "quick"
        if chosen not in profiles:
            raise ConfigError(f"{path}: profile: unknown profile {chosen!r}{_suggest(chosen, profiles)} "
                              f"(allowed: {', '.join(profiles)})")
        for dotted, value in profiles[chosen].items():
            label = f"profile '{chosen}'"
            _check_dotted(ctx, str(dotted), label)
            _set_dotted(raw, str(dotted), value)
            ctx.origins[str(dotted)] = label
        raw["profile"] = chosen
    elif profile is not None and profile != recorded:
        raise ConfigError(f"{path}: profile: unknown profile {profile!r}; the file defines no profiles"
                          f" (it is a resolved config{f' of profile {recorded!r}' if recorded else ''})")
    for text in overrides:
        dotted, value = _parse_override(ctx, text)
        check_override_key(path, dotted)
        _check_dotted(ctx, dotted, f"override {text!r}")
        _set_dotted(raw, dotted, value)
        ctx.origins[dotted] = f"override {text!r}"
    cfg = _build_dataclass(ctx, ExperimentConfig, raw, "")
    _validate(ctx, cfg)
    return cfg


def _validate_task(ctx: _Context, task: TaskConfig, key: str) -> None:
    """The env's own rules (:func:`~pts_torchrl.config.checks.check_env`), then the features'."""
    from pts_torchrl.envs.registry import ENVS  # the envs import torch: only when validating

    env, features = task.env, task.features
    if env.name not in ENVS:
        allowed = tuple(ENVS)
        raise ctx.error(f"{key}.env.name", f"must be one of {', '.join(map(repr, allowed))}, got "
                                           f"{short_repr(env.name)}{_suggest(str(env.name)[:80], allowed)}")
    env_class = check_env(ctx, env, key)
    wanted = env_class.FEATURES
    if features.kind != wanted:
        raise ctx.error(f"{key}.features.kind", f"must be {wanted!r} for env {env.name!r}")
    if features.kind == "tabular":
        if features.n_states is None:
            raise ctx.error(f"{key}.features.n_states", "must be set for tabular features")

    else:
        if features.n_states is not None:
            raise ctx.error(f"{key}.features.n_states", "is for tabular features only; use null")
        dims = env_class.OBSERVATION_DIMS
        if len(features.ranges) != dims:
            raise ctx.error(f"{key}.features.ranges",
                            f"must hold {dims} [lo, hi] pairs for {env.name}, got {len(features.ranges)}")
        for i, (lo, hi) in enumerate(features.ranges):
            if not lo < hi:
                raise ctx.error(f"{key}.features.ranges[{i}]", f"must have lo < hi, got [{lo}, {hi}]")
    if task.shaping.kind == "cart_pole_angle" and env.name != "cart_pole":
        raise ctx.error(f"{key}.shaping.kind", f"'cart_pole_angle' needs env cart_pole, not {env.name!r}")


def _validate(ctx: _Context, cfg: ExperimentConfig) -> None:
    if not _DEVICE_RE.match(cfg.engine.device):
        raise ctx.error("engine.device", f"must be 'cpu', 'cuda' or 'cuda:N', got {cfg.engine.device!r}")
    if cfg.engine.device != "cpu" and cfg.engine.backend == "fused":
        raise ctx.error("engine.device", f"{cfg.engine.device!r} needs engine.backend: torch (the fused numba "
                                         "backend runs on the CPU)")
    check_values(ctx, cfg, _NAME_RE)
    if not _NAME_RE.match(cfg.experiment):
        raise ctx.error("experiment", "must be a name of letters, digits and _ . + - (it names the results "
                                      f"directory), got {short_repr(cfg.experiment)}")
    _validate_task(ctx, cfg.source, "source")
    _validate_task(ctx, cfg.target, "target")
    transfer = cfg.transfer
    if cfg.engine.backend == "fused":
        validate_fused(ctx, cfg)
    if not transfer.methods:
        raise ctx.error("transfer.methods", "must list at least one of 'base', 'ppr', 'pts', 'pts+ppr'")
    if len(set(transfer.methods)) != len(transfer.methods):
        raise ctx.error("transfer.methods", f"lists a method twice: {list(transfer.methods)}")
    if not transfer.source_episodes:
        raise ctx.error("transfer.source_episodes", "must list at least one episode count")
    if len(set(transfer.source_episodes)) != len(transfer.source_episodes):
        raise ctx.error("transfer.source_episodes", f"lists an episode count twice: {list(transfer.source_episodes)}")
    for i, n in enumerate(transfer.source_episodes):
        if not 1 <= n <= cfg.source.episodes:
            raise ctx.error(f"transfer.source_episodes[{i}]",
                            f"must lie in [1, source.episodes = {cfg.source.episodes}], got {n}")
    check_mapping(ctx, "transfer.mapping", transfer.mapping, (cfg.source.env.name, cfg.target.env.name))
    check_sources(ctx, cfg)


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def config_to_dict(cfg: ExperimentConfig) -> dict[str, Any]:
    """The resolved config as plain YAML-ready data; loading it back gives an equal config."""
    return _plain(cfg)


def dump_config(cfg: ExperimentConfig, path: str | Path) -> Path:
    """Write the resolved config as YAML (e.g. a run's ``config.yaml``) and return the path."""
    path = Path(path)
    write_atomic(path, yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    return path
