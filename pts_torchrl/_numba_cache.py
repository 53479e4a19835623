"""Numba's on-disk cache keyed on the whole source of the project's compiled code, not one file.

Numba stamps a cached function with the content hash of *its own* file, but a compiled function
carries the code of every helper it calls: with the default stamp, editing only
``kernels/traces.py`` kept the cached ``agent._run_trial`` alive and the old code ran. Here every
function defined in :data:`SOURCES` (the ``kernels`` package, the Mario numba step, the Mountain Car
parameter files) is stamped with one hash of all of them, so an edit anywhere recompiles everything
that may include it. Import this module before any of those files' decorators run
(``kernels/_jit.py`` and ``envs/mario/physics_numba.py`` do). Where numba lacks the cache-locator
API, :data:`CACHE` is ``False`` and the functions compile per process.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
SOURCES: tuple[Path, ...] = (*sorted((_ROOT / "kernels").glob("*.py")), _ROOT / "envs" / "mario" / "physics_numba.py",
                             _ROOT / "envs" / "mountain_car.py", _ROOT / "envs" / "mountain_car_3d.py",
                             Path(__file__).resolve())
"""The files whose numba functions share one source stamp (with the env files whose ``*Params`` defaults the
kernels compile in as constants)."""


def source_stamp(files: tuple[Path, ...] = SOURCES) -> str:
    """SHA-256 over the names and contents of ``files``: the cache's freshness key."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


_stamp = functools.cache(source_stamp)


class _WholeSourceStamp:
    """Locator mixin: functions of :data:`SOURCES` only, stamped with :func:`source_stamp`."""

    def get_source_stamp(self):
        return _stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve() not in SOURCES:
            return None
        return super().from_function(py_func, py_file)


def _install() -> bool:
    try:
        from numba.core.caching import CacheImpl, InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator
    except ImportError:
        return False
    if not any(issubclass(c, _WholeSourceStamp) for c in CacheImpl._locator_classes):
        CacheImpl._locator_classes[:0] = [type(f"WholeSource{base.__name__}", (_WholeSourceStamp, base), {})
                                          for base in (UserProvidedCacheLocator, InTreeCacheLocator,
                                                       UserWideCacheLocator)]
    return True


CACHE: bool = _install()
"""Whether numba's cache is safe to use (the whole-source stamp is installed)."""
