"""Numba's cache of the kernels is keyed on all of their source, so no edit leaves a stale build in use."""
from __future__ import annotations

import importlib
import shutil

from numba.core.registry import CPUDispatcher

from pts_torchrl import _numba_cache
from pts_torchrl._numba_cache import SOURCES, source_stamp

KERNELS = ("agent", "behaviour", "mario_agent", "mario_game", "physics", "step", "tiles", "traces")
MODULES = [f"pts_torchrl.kernels.{name}" for name in KERNELS] + ["pts_torchrl.envs.mario.physics_numba"]


def test_every_cached_kernel_is_stamped_with_the_whole_kernel_source():
    assert _numba_cache.CACHE
    dispatchers = [value for name in MODULES for value in vars(importlib.import_module(name)).values()
                   if isinstance(value, CPUDispatcher)]
    assert len(dispatchers) > 30
    for dispatcher in dispatchers:
        locator = dispatcher._cache._impl.locator
        assert isinstance(locator, _numba_cache._WholeSourceStamp), dispatcher.py_func.__qualname__
        assert locator.get_source_stamp() == source_stamp()


def test_the_stamp_changes_when_any_kernel_file_changes(tmp_path):
    copies = []
    for i, path in enumerate(SOURCES):
        copies.append(tmp_path / f"{i}" / path.name)
        copies[-1].parent.mkdir()
        shutil.copy(path, copies[-1])
    stamps = {source_stamp(tuple(copies))}
    for copy in copies:
        text = copy.read_text()
        copy.write_text(text.replace("return", "return ", 1) if "return" in text else text + "\n")
        stamps.add(source_stamp(tuple(copies)))
    assert len(stamps) == len(copies) + 1
    names = {path.name for path in SOURCES}
    assert {"traces.py", "step.py", "physics_numba.py"} <= names
