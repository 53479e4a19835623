"""Numba's cache of the kernels is keyed on all of their source, so no edit leaves a stale build in use."""
from __future__ import annotations

import importlib
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from numba.core.registry import CPUDispatcher

from pts_torchrl.kernels import _numba_cache
from pts_torchrl.kernels._numba_cache import SOURCES, build_directory_name, remove_stale_builds, source_stamp
from pts_torchrl.envs import MountainCarParams

KERNELS = ("agent", "behaviour", "classic_env", "mario_env", "mario_game", "mario_tick", "module_rows", "physics", "step", "tiles",
           "trace_steps", "traces")
MODULES = [f"pts_torchrl.kernels.{name}" for name in KERNELS]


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
    assert {"traces.py", "step.py", "mario_tick.py", "mountain_car.py", "draw_slots.py"} <= names
    assert {path.parent.name for path in SOURCES} == {"kernels", "facts"}


PROBE_HELPER = "from pts_torchrl.kernels._jit import leaf\n\n\n@leaf\ndef helper():\n    return 1.0\n"
PROBE_CALLER = ("from pts_torchrl.kernels._jit import leaf\nfrom pts_torchrl.kernels._probe_helper import helper\n\n\n"
                "@leaf\ndef call():\n    return helper() + 0.5\n")
PROBE = """
import json
import numpy as np
from pts_torchrl.kernels._probe_caller import call
from pts_torchrl.kernels.physics import MC2D, env_step
s = np.array([-0.5, 0.0])
env_step(MC2D, s, 2, np.zeros(0))
print(json.dumps({"call": call(), "velocity": s[1], "hits": sum(call.stats.cache_hits.values())}))
"""


def copy_package(root: Path) -> Path:
    """A copy of the package (with the probe's two kernel files) under ``root``, without its builds."""
    package = root / "pts_torchrl"
    shutil.copytree(Path(_numba_cache.__file__).parent.parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "kernels" / "_probe_helper.py").write_text(PROBE_HELPER)
    (package / "kernels" / "_probe_caller.py").write_text(PROBE_CALLER)
    return package


def run_probe(root: Path, cache: Path) -> dict:
    """Run :data:`PROBE` in a fresh process importing the copy under ``root``, with numba's cache in ``cache``."""
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=root, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_a_copy_of_the_source_loads_the_builds_and_an_edit_of_a_helper_or_a_params_default_recompiles(tmp_path):
    """End to end, in fresh processes sharing one cache: build, load from a second copy elsewhere (a clone, a
    worktree, a CI checkout), then edit only a callee's file (and a params default) and run again.

    With numba's own per-file stamp both edits leave the caller's cached build (the old code) in use; with its
    own per-location directory the second copy compiles again.
    """
    package = copy_package(tmp_path / "first")
    copy_package(tmp_path / "second")
    cache = tmp_path / "cache"
    force = MountainCarParams().force
    velocity = force - 0.0025 * math.cos(3 * -0.5)
    assert run_probe(tmp_path / "first", cache) == {"call": 1.5, "velocity": velocity, "hits": 0}
    assert any(cache.rglob("*physics*.nbi")) and any(cache.rglob("*_probe_caller*.nbi"))
    assert run_probe(tmp_path / "second", cache) == {"call": 1.5, "velocity": velocity, "hits": 1}
    helper = package / "kernels" / "_probe_helper.py"
    helper.write_text(helper.read_text().replace("return 1.0", "return 2.0"))
    law = package / "facts" / "mountain_car.py"  # MountainCarLaw: both Mountain Cars' force
    law.write_text(law.read_text().replace(f"force: float = {force!r}", "force: float = 0.002"))
    edited = run_probe(tmp_path / "first", cache)
    assert edited == {"call": 2.5, "velocity": 0.002 - 0.0025 * math.cos(3 * -0.5), "hits": 0}
    assert len(list(cache.glob("pts_torchrl-*"))) == 2


def test_builds_of_other_sources_unused_for_a_month_are_removed(tmp_path):
    names = [build_directory_name(stamp) for stamp in ("a" * 64, "b" * 64, "c" * 64)]
    for name, age_days in zip(names, (90, 90, 2)):
        (tmp_path / name).mkdir()
        then = time.time() - age_days * 86400
        os.utime(tmp_path / name, (then, then))
    (tmp_path / "unrelated").mkdir()
    os.utime(tmp_path / "unrelated", (0, 0))
    assert remove_stale_builds(tmp_path, keep=names[0]) == [tmp_path / names[1]]
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted([names[0], names[2], "unrelated"])
    assert time.time() - (tmp_path / names[0]).stat().st_mtime < 3600  # the one in use is marked used
