"""A results directory's safety: its manifest, an exclusive lock, and ``--force`` by atomic swap.

``manifest.json`` (written with the header) marks a directory as this tool's results and records the
SHA-256 of ``config.yaml``, the config itself and (once written) the SHA-256 of ``episodes.csv``, so
``resume`` and ``report`` refuse an edited config or an ``episodes.csv`` the run did not write. The
process writing or reading the directory holds a ``flock`` on the directory itself (``.lock`` only
records its pid: deleting it changes nothing). A ``--force`` run writes to a sibling temporary
directory and swaps it in for the old results (one atomic exchange where the file system has it) only
once it has saved its first checkpoint or run file; only a recognised results directory (its
manifest, nothing but the files this tool writes) is ever replaced.
"""
from __future__ import annotations

import ctypes
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
from pathlib import Path
from typing import Any

from pts_torchrl._atomic import LinkError, write_atomic

MANIFEST = "manifest.json"
FORMAT = "pts-torchrl.results"
LOCK = ".lock"
_OWN = {"config.yaml", "versions.json", "runs.json", MANIFEST, "episodes.csv", "stats.csv", "REPORT.md", LOCK,
        "runs", "policies", "checkpoint"}
_TEMPORARY = re.compile(r"^\.(.+)\.tmp-\d+$")  # a write_atomic temporary left by a killed process


class ResultsDirError(ValueError):
    """A results directory that is in use, not this tool's, or whose config was edited."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_manifest(out: Path, config: dict[str, Any]) -> None:
    """Record ``config.yaml``'s hash and content (call after writing ``config.yaml``)."""
    manifest = {"format": FORMAT, "version": 1, "config_sha256": _sha256(out / "config.yaml"), "config": config}
    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")


def record_episodes(out: Path) -> None:
    """Record the SHA-256 of the ``episodes.csv`` just written in the manifest."""
    manifest = read_manifest(out)
    manifest["episodes_sha256"] = _sha256(out / "episodes.csv")
    write_atomic(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")


def _swapped_away(out: Path) -> list[Path]:
    """Old results a ``--force`` swap moved aside and did not remove (a crash between its two renames)."""
    return sorted(p for p in out.parent.glob(f".{out.name}.old-*") if (p / "config.yaml").is_file())


def read_manifest(out: Path) -> dict[str, Any]:
    """The manifest of a results directory, or :class:`ResultsDirError` naming what is missing."""
    if not (out / "config.yaml").is_file():
        aside = _swapped_away(out)
        if aside:
            raise ResultsDirError(f"{out} is not a results directory, but {aside[-1]} holds the results a --force "
                                  f"run moved aside before it stopped: `mv {aside[-1]} {out}` restores them")
        raise ResultsDirError(f"{out} is not a results directory (no config.yaml); start it with `pts-torchrl run`")
    try:
        manifest = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError, RecursionError):
        manifest = None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ResultsDirError(f"{out}/{MANIFEST} is missing or damaged (a directory of an older pts-torchrl, or "
                              f"edited); it cannot be resumed or replaced: start a new run with `--out NEW_DIR`, "
                              f"or move {out} away yourself")
    return manifest


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        return {k: v for key, sub in value.items() for k, v in _flat(sub, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): value}


def verify_config(out: Path, current: dict[str, Any]) -> None:
    """Refuse a ``config.yaml`` whose values changed since the run started, naming the changed keys."""
    manifest = read_manifest(out)
    if _sha256(out / "config.yaml") == manifest["config_sha256"]:
        return
    old, new = _flat(manifest["config"]), _flat(current)
    changed = [f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in sorted(old.keys() | new.keys()) if old.get(k) != new.get(k)]
    if not changed:
        return  # a comment or layout edit
    what = "; ".join(changed[:5]) + ("; ..." if len(changed) > 5 else "")
    raise ResultsDirError(f"{out}/config.yaml was edited after the run started ({what}); resuming would mix two "
                          f"configs: restore it, or start a new run with `pts-torchrl run CONFIG --out NEW_DIR`")


def verify_episodes(out: Path) -> None:
    """Refuse an ``episodes.csv`` other than the one the run wrote (edited, or copied from another run)."""
    recorded = read_manifest(out).get("episodes_sha256")
    if recorded is not None and _sha256(out / "episodes.csv") != recorded:
        raise ResultsDirError(f"{out}/episodes.csv is not the file this run wrote (edited, or copied from another "
                              f"run); `pts-torchrl resume {out}` writes it again from runs/")


def _entries(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir() if p.name != LOCK) if path.is_dir() else []


def _own(name: str) -> bool:
    temporary = _TEMPORARY.match(name)
    name = temporary.group(1) if temporary else name
    return name in _OWN or name.endswith(".png")


def is_results_dir(path: Path) -> bool:
    """Whether ``path`` holds a manifest and only the files this tool writes (so ``--force`` may replace it)."""
    try:
        read_manifest(path)
    except ResultsDirError:
        return False
    return all(_own(name) for name in _entries(path))


def _holder(path: Path) -> str:
    try:
        fd = os.open(path / LOCK, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return "unknown"
    try:
        return os.read(fd, 32).decode(errors="replace").strip() or "unknown"
    finally:
        os.close(fd)


class DirectoryLock:
    """An exclusive ``flock`` on the directory itself, held through an fd of this process (deleting ``.lock``
    or renaming the directory does not release it); ``DIR/.lock`` records this pid. Refused, naming the
    holder, when taken."""

    def __init__(self, path: Path) -> None:
        path.mkdir(parents=True, exist_ok=True)  # the directory itself may be a link (an --out the user chose)
        self.fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise ResultsDirError(f"{path} is in use by pts-torchrl process {_holder(path)}; wait for it to finish "
                                  "or stop it, or choose another --out") from None
        try:
            write_atomic(path / LOCK, f"{os.getpid()}\n")
        except BaseException:
            self.release()
            raise

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing drops the flock
            self.fd = None

    def __enter__(self) -> DirectoryLock:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories in one step (Linux ``renameat2(RENAME_EXCHANGE)``); ``False`` where unsupported."""
    renameat2 = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if renameat2 is None:
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _remove_abandoned(out: Path) -> None:
    """Remove the ``.NAME.new-PID`` directories of killed ``--force`` runs into ``out`` (unlocked: their process
    is gone); call holding ``out``'s lock."""
    for path in out.parent.glob(f".{out.name}.new-*"):
        try:
            lock = DirectoryLock(path)
        except (ResultsDirError, OSError):
            continue  # a live run's
        lock.release()
        shutil.rmtree(path, ignore_errors=True)


class FreshResults:
    """The directory a new run writes to, locked: ``out`` itself, or with ``force`` a swapped-in sibling.

    Use as a context manager; call :meth:`saved` after every checkpoint or run file: the first call
    swaps the new directory in for the old results and returns ``out``. Leaving before that removes
    the new directory and leaves the old results as they were.
    """

    def __init__(self, out: Path, force: bool) -> None:
        self.out, self.force, self.locks = out, force, []
        self.path: Path = out

    def __enter__(self) -> FreshResults:
        self._check_replaceable()
        self.locks.append(DirectoryLock(self.out))
        try:
            _remove_abandoned(self.out)
            if _entries(self.out):
                self._check_replaceable()  # written by another process between the check and the lock
                self.path = self.out.parent / f".{self.out.name}.new-{os.getpid()}"
                shutil.rmtree(self.path, ignore_errors=True)
                self.locks.append(DirectoryLock(self.path))
        except BaseException:
            self.release()
            raise
        return self

    def _check_replaceable(self) -> None:
        out = self.out
        if not _entries(out):
            return
        if not self.force:
            raise ResultsDirError(f"{out} already holds results; pass --force to replace them, --out for another "
                                  f"directory, or `pts-torchrl resume {out}` to finish an interrupted run")
        if out.is_symlink():
            raise LinkError(f"{out} is a symbolic link; --force swaps directories and would replace the link, not "
                            f"the results it points to: pass --out {out.resolve()}")
        if not is_results_dir(out):
            raise ResultsDirError(f"{out} is not a pts-torchrl results directory (no {MANIFEST}, or files this "
                                  "tool does not write); --force replaces only results directories: choose another "
                                  "--out or empty it yourself")

    @property
    def swapped(self) -> bool:
        return self.path == self.out

    def saved(self) -> Path:
        """Swap the new results in (the first time) and return where they now are."""
        if not self.swapped:
            trash = self.out.parent / f".{self.out.name}.old-{os.getpid()}"
            stops = {signal.SIGINT, signal.SIGTERM}
            signal.pthread_sigmask(signal.SIG_BLOCK, stops)  # no Ctrl-C between the two renames
            try:
                if _exchange(self.path, self.out):
                    trash = self.path  # now holds the old results
                else:
                    os.rename(self.out, trash)
                    try:
                        os.rename(self.path, self.out)
                    except OSError:
                        os.rename(trash, self.out)  # the old results back in place
                        raise
                self.path = self.out
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, stops)
            shutil.rmtree(trash, ignore_errors=True)
        return self.path

    def release(self) -> None:
        for lock in self.locks:
            lock.release()
        self.locks = []

    def __exit__(self, *exc_info: object) -> None:
        if not self.swapped:
            shutil.rmtree(self.path, ignore_errors=True)
        self.release()
