"""Numba's on-disk cache keyed on the whole source of the project's compiled code, not one file, and shared by
every copy of that source.

Numba stamps a cached function with the content hash of *its own* file, but a compiled function
carries the code of every helper it calls, and numba compiles the module globals it reads (draw slots,
``*Params`` defaults, Mario's constants) in as constants: with the default stamp, editing only
``kernels/traces.py`` kept the cached ``agent._run_trial`` alive and the old code ran. Here every
function defined in :data:`SOURCES` is stamped with one hash of all of them, so an edit anywhere
recompiles everything that may include it. :data:`SOURCES` is derived, not listed: the ``kernels`` package
and every module that uses its numba decorators or this cache, then every module of this package they
import, transitively (:func:`kernel_sources`, an ``ast`` walk of every import statement, those inside
functions included), so a constant moved to another module stays stamped. Under the layers of
pyproject.toml's import-linter contract that is ``kernels/`` and the ``facts/`` it reads.

The builds live in a directory named by that hash, not by the files' location: ``$NUMBA_CACHE_DIR`` when set,
else the user's numba cache (``~/.cache/numba`` on Linux), else the package's own ``__pycache__``. A second clone,
a worktree or a CI checkout of the same source loads the first one's builds instead of compiling again (minutes
on two cores); a build unused for :data:`STALE_AFTER_DAYS` is removed. Import this module before any of
those files' decorators run (``kernels/_jit.py`` does). Where numba lacks the
cache-locator API, :data:`CACHE` is ``False`` and the functions compile per process.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import os
import shutil
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
_USES_NUMBA = ("pts_torchrl.kernels._jit", "pts_torchrl.kernels._numba_cache")  # the decorators that compile with the cache


def _module_file(root: Path, name: str) -> Path | None:
    """The file of module ``name`` of the package at ``root`` (``None`` outside it or where there is none)."""
    parts = name.split(".")
    if parts[0] != root.name:
        return None
    base = root.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported(root: Path, path: Path) -> set[Path]:
    """The package's files that ``path`` imports (``from a.b import c`` may name the module ``a.b.c``)."""
    package = path.relative_to(root.parent).parts[:-1]  # the package a relative import starts from
    names = []
    for node in ast.walk(ast.parse(path.read_bytes(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            stem = ".".join([*package[:len(package) - node.level + 1], *([node.module] if node.module else [])]
                            ) if node.level else node.module or ""
            names += [stem, *(f"{stem}.{alias.name}" for alias in node.names)]
    return {file for file in map(functools.partial(_module_file, root), names) if file is not None}


def kernel_sources(root: Path = _ROOT) -> tuple[Path, ...]:
    """Every file of the package at ``root`` a compiled function may read: ``kernels/*.py`` and the files that use
    the numba decorators of this cache, then, transitively, every file of the package they import."""
    files = sorted(root.rglob("*.py"))
    todo = [p for p in files if p.parent == root / "kernels" or any(m in p.read_text() for m in _USES_NUMBA)]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path not in seen:
            seen.add(path)
            todo += sorted(_imported(root, path) - seen)
    return tuple(sorted(seen))


SOURCES: tuple[Path, ...] = kernel_sources()
"""The files whose numba functions share one source stamp: :func:`kernel_sources` of this package (this file
among them)."""

STALE_AFTER_DAYS = 30
"""A build directory of another source stamp unused this long is removed when a new one is made."""


def source_stamp(files: tuple[Path, ...] = SOURCES, root: Path = _ROOT) -> str:
    """SHA-256 over the paths (relative to ``root``'s parent; names outside it) and contents of ``files``: the
    cache's freshness key."""
    digest = hashlib.sha256()
    for path in files:
        label = path.relative_to(root.parent).as_posix() if root in path.parents else path.name
        digest.update(label.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


_stamp = functools.cache(source_stamp)


def build_directory_name(stamp: str) -> str:
    """The cache sub-directory of one source stamp and numba version: the same for every copy of the same source
    (two numba versions would otherwise discard each other's index)."""
    from numba import __version__
    return f"pts_torchrl-{stamp[:20]}-numba{__version__}"


def remove_stale_builds(base: Path, keep: str, days: float = STALE_AFTER_DAYS) -> list[Path]:
    """Delete the build directories under ``base`` other than ``keep`` whose last use is ``days`` old; mark
    ``keep`` used now. Returns what was removed."""
    os.utime(base / keep)
    cutoff = time.time() - days * 86400
    stale = [path for path in base.glob("pts_torchrl-*") if path.name != keep
             and path.is_dir() and path.stat().st_mtime < cutoff]
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


class _WholeSourceStamp:
    """Locator mixin: functions of :data:`SOURCES` only, stamped with :func:`source_stamp` and cached under
    :func:`build_directory_name`, whatever directory the source sits in."""

    def get_source_stamp(self):
        return _stamp()

    @classmethod
    def get_suitable_cache_subpath(cls, py_file):
        return os.path.join(build_directory_name(_stamp()), Path(py_file).resolve().parent.relative_to(_ROOT.parent))

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve() not in SOURCES:
            return None
        locator = super().from_function(py_func, py_file)
        build = build_directory_name(_stamp())
        shared = [path for path in Path(locator.get_cache_path()).parents if path.name == build] if locator else []
        if shared:  # not the in-tree fallback
            _tidy_once(shared[0].parent)
        return locator


@functools.cache
def _tidy_once(base: Path) -> None:
    remove_stale_builds(base, build_directory_name(_stamp()))


def _install() -> bool:
    try:
        from numba.core.caching import CacheImpl, InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator
    except ImportError:
        return False
    if not any(issubclass(c, _WholeSourceStamp) for c in CacheImpl._locator_classes):
        CacheImpl._locator_classes[:0] = [type(f"WholeSource{base.__name__}", (_WholeSourceStamp, base), {})
                                          for base in (UserProvidedCacheLocator, UserWideCacheLocator,
                                                       InTreeCacheLocator)]
    return True


CACHE: bool = _install()
"""Whether numba's cache is safe to use (the whole-source stamp is installed)."""
