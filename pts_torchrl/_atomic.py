"""Every file this tool writes: to a temporary sibling, fsynced, then renamed over the target.

A crash or a full disk leaves the old file or the new one, never a part (the temporary file is removed
when the write fails); a full disk is a one-line :class:`DiskFullError`. A target that is a symbolic link,
or a directory between ``root`` and the target that is one, is refused (:class:`LinkError`): writing
through it would change a file outside the results directory.
"""
from __future__ import annotations

import errno
import io
import os
from pathlib import Path
from typing import Any

_FULL = {errno.ENOSPC, errno.EDQUOT}


class LinkError(ValueError):
    """A file or directory to be written is a symbolic link."""


class DiskFullError(OSError):
    """No space left on the device (or quota) while writing a file."""

    def __str__(self) -> str:
        return str(self.strerror)


def check_no_link(path: str | Path, root: str | Path | None = None) -> None:
    """Refuse ``path`` when it, or a directory below ``root`` on the way to it, is a symbolic link."""
    path = Path(path)
    parts = [path]
    if root is not None:
        root, parent = Path(root), path.parent
        while parent != root and root in parent.parents:
            parts.append(parent)
            parent = parent.parent
    for part in parts:
        if part.is_symlink():
            raise LinkError(f"{part} is a symbolic link; pts-torchrl never writes through links in a results "
                            "directory: remove the link (its target is left alone) and run the command again")


def make_dirs(path: str | Path, root: str | Path | None = None) -> Path:
    """``mkdir -p path``, refusing links below ``root``."""
    path = Path(path)
    check_no_link(path, root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def disk_full(path: Path) -> DiskFullError:
    return DiskFullError(errno.ENOSPC, f"disk full (no space left on the device) writing {path}; nothing was left "
                         "half-written: free some space, then run the command again (`pts-torchrl resume DIR` "
                         "continues a run from its last checkpoint)")


def write_atomic(path: str | Path, data: bytes | str, root: str | Path | None = None) -> Path:
    """Replace ``path`` by ``data`` (text is UTF-8) atomically; see the module docstring."""
    path = Path(path)
    check_no_link(path, root)
    view = memoryview(data.encode() if isinstance(data, str) else data)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        try:
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as error:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(error, OSError) and error.errno in _FULL:
            raise disk_full(path) from None
        raise
    return path


def save_figure(figure: Any, path: str | Path, **savefig_kwargs: Any) -> Path:
    """``figure.savefig`` through :func:`write_atomic` (the format from the file's suffix)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format=Path(path).suffix.lstrip(".") or "png", **savefig_kwargs)
    return write_atomic(path, buffer.getvalue())
