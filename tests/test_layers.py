"""The package's layers (docs/architecture.md, "Layers"): pyproject.toml's import-linter contracts hold.

facts at the bottom (torch- and numba-free), compiled kernels a leaf above them reached through one facade,
envs / learners, modules, trainers / transforms, config, analysis, experiments, executors, cli on top; nothing
imports upward.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

importlinter_cli = pytest.importorskip("importlinter.cli")

ROOT = Path(__file__).resolve().parent.parent


def lint(root: Path) -> int:
    """lint-imports on the project at ``root`` (its pyproject.toml), in this process."""
    return importlinter_cli.lint_imports(config_filename=str(root / "pyproject.toml"), no_cache=True, no_logo=True)


def test_the_import_contracts_hold(monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.syspath_prepend(str(ROOT))
    assert lint(ROOT) == 0


@pytest.mark.parametrize("module, line", [
    ("trainers/task.py", "from pts_torchrl.config import schema"),  # a loop reading the config: upward
    ("kernels/physics.py", "from pts_torchrl.envs import registry"),  # compiled code reading an env: upward
    ("facts/envs.py", "import torch"),  # a fact needing torch
    ("modules/tile_coder.py", "from pts_torchrl.kernels import tiles"),  # past the facade
])
def test_a_forbidden_import_breaks_a_contract(monkeypatch, tmp_path, module, line):
    copy = tmp_path / "project"
    shutil.copytree(ROOT / "pts_torchrl", copy / "pts_torchrl", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    with open(copy / "pts_torchrl" / module, "a") as out:
        out.write(f"\n{line}  # noqa\n")
    monkeypatch.chdir(copy)
    monkeypatch.syspath_prepend(str(copy))
    for name in [m for m in sys.modules if m == "pts_torchrl" or m.startswith("pts_torchrl.")]:
        monkeypatch.delitem(sys.modules, name)  # so the copy, not the imported package, is analysed
    assert lint(copy) == 1
