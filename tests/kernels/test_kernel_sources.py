"""The numba cache's source stamp covers every file whose code or globals a kernel compiles in, found from the
kernels' imports (not a hand list): an edit of a constant in any of them, or in a module a constant moves to,
changes the stamp and so the build directory (a rebuild)."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from pts_torchrl.kernels import _numba_cache
from pts_torchrl.kernels._numba_cache import build_directory_name, kernel_sources, source_stamp

PACKAGE = Path(_numba_cache.__file__).resolve().parent.parent


@pytest.fixture
def package(tmp_path) -> Path:
    copy = tmp_path / "pts_torchrl"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def _relative(files, root: Path) -> set[str]:
    return {path.relative_to(root).as_posix() for path in files}


def _edit_a_constant(path: Path) -> None:
    text = path.read_text()
    digit = re.search(r"(?<![\w.])(\d)", text)
    if digit is None:
        path.write_text(text + "\n_EDITED = 1\n")
    else:
        new = "7" if digit.group(1) != "7" else "8"
        path.write_text(text[:digit.start()] + new + text[digit.end():])


def test_the_stamped_files_are_what_the_kernels_read():
    files = _relative(_numba_cache.SOURCES, PACKAGE)
    kernels = {f"kernels/{p.name}" for p in (PACKAGE / "kernels").glob("*.py")}
    compiled_in = {"facts/draw_slots.py", "facts/mario.py", "facts/mountain_car.py", "facts/mountain_car_3d.py",
                   "facts/cart_pole.py", "facts/envs.py", "facts/traces.py", "facts/mappings.py"}
    assert kernels | compiled_in <= files
    # the layers (pyproject.toml's import-linter contract): the kernels read facts/ only
    assert {path.split("/")[0] for path in files} == {"kernels", "facts"}
    assert not files & {"cli.py", "analysis/report.py", "experiments/experiment.py", "envs/mountain_car.py"}


def test_an_edited_constant_in_any_stamped_file_changes_the_build(package):
    files = kernel_sources(package)
    assert _relative(files, package) == _relative(_numba_cache.SOURCES, PACKAGE)
    stamps = [source_stamp(files, package)]
    for path in files:
        _edit_a_constant(path)
        stamps.append(source_stamp(files, package))
    assert len(set(stamps)) == len(files) + 1
    assert len({build_directory_name(stamp) for stamp in stamps}) == len(files) + 1
    _edit_a_constant(package / "cli.py")  # not read by any kernel
    assert source_stamp(kernel_sources(package), package) == stamps[-1]


def test_swapping_two_draw_slots_changes_the_stamp(package):
    slots = package / "facts" / "draw_slots.py"
    before = source_stamp(kernel_sources(package), package)
    text = slots.read_text()
    slots.write_text(text.replace("U_EXPLORE = 3", "U_EXPLORE = 4").replace("U_ACTION = 4", "U_ACTION = 3"))
    assert slots.read_text() != text
    assert source_stamp(kernel_sources(package), package) != before


def test_a_constant_moved_to_a_new_module_stays_stamped(package):
    """A fact moved into a new module of the package is followed through the kernels' import of it, so the new
    file is stamped without editing any list."""
    moved = package / "facts" / "slots_moved.py"
    shutil.move(package / "facts" / "draw_slots.py", moved)
    users = [p for p in package.rglob("*.py") if "pts_torchrl.facts.draw_slots" in p.read_text()]
    assert any(p.parent.name == "kernels" for p in users)
    for path in users:
        path.write_text(path.read_text().replace("pts_torchrl.facts.draw_slots", "pts_torchrl.facts.slots_moved"))
    files = kernel_sources(package)
    assert "facts/slots_moved.py" in _relative(files, package)
    before = source_stamp(files, package)
    _edit_a_constant(moved)
    assert source_stamp(files, package) != before
