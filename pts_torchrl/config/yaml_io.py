"""Reading a config file safely: UTF-8 text, YAML without duplicate keys, bounded alias expansion.

PyYAML's ``safe_load`` keeps the last of two equal keys and expands nested aliases without limit
(a 3 KB file of nested aliases holds hundreds of millions of values); :func:`read_yaml` refuses both
with a one-line :class:`ConfigError`, as it does a missing file, a directory, a device or a binary file.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

MAX_VALUES = 100_000  # values of a config with every alias expanded (a few hundred in practice)


class ConfigError(ValueError):
    """An experiment config is missing, malformed, or holds a value that is not allowed."""


def short_repr(value: Any) -> str:
    """``repr(value)``, cut to 80 characters for an error message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping with a key given twice (YAML would keep the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:  # an unhashable key: SafeLoader refuses it itself
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {short_repr(key)}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` that refuses duplicate keys."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 (a SafeLoader)


def check_size(path: Path, value: Any) -> None:
    """Refuse a config that expands (through nested aliases) to more than ``MAX_VALUES`` values."""
    stack, count = [value], 0
    while stack:
        item = stack.pop()
        count += 1
        if count > MAX_VALUES:
            raise ConfigError(f"{path}: expands to more than {MAX_VALUES} values (nested YAML aliases?); "
                              "write the config out plainly")
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)


def read_yaml(path: Path) -> dict[str, Any]:
    """The top-level mapping of a config file, or a :class:`ConfigError` naming the file and the problem."""
    if not path.is_file():
        problem = "is a directory" if path.is_dir() else "is not a regular file" if path.exists() else "not found"
        raise ConfigError(f"{path}: config file {problem}; pass a YAML file such as configs/mountain_car.yaml")
    try:
        raw = safe_load(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a YAML text file (not UTF-8)") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {' '.join(str(exc).split())[:300]}") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply to read (a config is a few levels deep)") from None
    check_size(path, raw)
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: <top level>: must be a mapping of config keys")
    return raw
