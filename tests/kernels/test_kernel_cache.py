"""Numba's cache of the kernels is keyed on all of their source, so no edit leaves a stale build in use."""
from __future__ import annotations

import importlib
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

from numba.core.registry import CPUDispatcher

from pts_torchrl import _numba_cache
from pts_torchrl._numba_cache import SOURCES, source_stamp
from pts_torchrl.envs import MountainCarParams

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
print(json.dumps({"call": call(), "velocity": s[1]}))
"""


def test_an_edit_of_a_helper_or_a_params_default_recompiles_across_processes(tmp_path):
    """End to end, in fresh processes sharing one cache: build, edit only a callee's file, run again.

    With numba's own per-file stamp both edits leave the caller's cached build (the old code) in use.
    """
    package = tmp_path / "pts_torchrl"
    shutil.copytree(Path(_numba_cache.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "kernels" / "_probe_helper.py").write_text(PROBE_HELPER)
    (package / "kernels" / "_probe_caller.py").write_text(PROBE_CALLER)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def probe() -> dict:
        done = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=tmp_path, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.splitlines()[-1])

    force = MountainCarParams().force
    assert probe() == {"call": 1.5, "velocity": force - 0.0025 * math.cos(3 * -0.5)}
    assert any((tmp_path / "cache").rglob("*physics*.nbi")) and any((tmp_path / "cache").rglob("*_probe_caller*.nbi"))
    helper = package / "kernels" / "_probe_helper.py"
    helper.write_text(helper.read_text().replace("return 1.0", "return 2.0"))
    for params in (package / "envs" / "mountain_car.py", package / "envs" / "mountain_car_3d.py"):
        params.write_text(params.read_text().replace(f"force: float = {force!r}", "force: float = 0.002"))
    assert probe() == {"call": 2.5, "velocity": 0.002 - 0.0025 * math.cos(3 * -0.5)}
