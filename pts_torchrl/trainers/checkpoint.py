"""Atomic, code-free, checksummed checkpoint and run files.

``save_atomic`` writes ``{"format": "pts-torchrl.checkpoint", "version": 2, "sha256": digest, "payload": obj}``
with ``torch.save`` to a temporary file, fsyncs and renames it; ``load_checkpoint`` reads it back with
``weights_only=True`` (no code runs) and refuses it when the SHA-256 of the payload (tensors' dtype,
shape and bytes, plain values by type and repr) differs from the recorded one, as the policy
artifacts do (:mod:`pts_torchrl.modules.artifact`).
"""
from __future__ import annotations

import hashlib
import io
from pathlib import Path
from typing import Any

import torch

from pts_torchrl._atomic import make_dirs, write_atomic

FORMAT = "pts-torchrl.checkpoint"
VERSION = 2
"""2: the torch path's traces in the fused engine's layout (``LazyTraces``' buffers renamed); a version-1 file is
refused by name, not loaded into the wrong buffers."""


class CheckpointError(ValueError):
    """A checkpoint or run file that is damaged, edited or not written by :func:`save_atomic`."""


def _feed(digest: Any, obj: Any) -> None:
    if isinstance(obj, torch.Tensor):
        flat = obj.detach().cpu().contiguous().reshape(-1)
        digest.update(f"T{obj.dtype}{list(obj.shape)}".encode())
        digest.update(flat.view(torch.uint8).numpy().data)
    elif isinstance(obj, dict):
        digest.update(f"D{len(obj)}".encode())
        for key in sorted(obj, key=repr):
            _feed(digest, key)
            _feed(digest, obj[key])
    elif isinstance(obj, (list, tuple)):
        digest.update(f"{type(obj).__name__[0]}{len(obj)}".encode())
        for item in obj:
            _feed(digest, item)
    elif obj is None or isinstance(obj, (bool, int, float, str)):
        digest.update(f"S{type(obj).__name__}:{obj!r};".encode())
    else:
        raise TypeError(f"a checkpoint holds tensors and plain values, not {type(obj).__name__}")


def content_sha256(obj: Any) -> str:
    """SHA-256 (hex) of a nested structure of tensors, dicts, lists, tuples and plain scalars."""
    digest = hashlib.sha256()
    _feed(digest, obj)
    return digest.hexdigest()


def save_atomic(obj: Any, path: str | Path, root: str | Path | None = None, tag: str | None = None) -> Path:
    """Write ``obj`` with its checksum to ``path``; a crash at any moment leaves the old or the new file.

    Serialised in memory first, so a full disk is a :class:`~pts_torchrl._atomic.DiskFullError` and leaves no
    temporary file; links below ``root`` are refused (:func:`~pts_torchrl._atomic.write_atomic`). ``tag`` (the
    run and config the file belongs to) is checked by :func:`load_checkpoint`.
    """
    path = Path(path)
    make_dirs(path.parent, root)
    record = {"format": FORMAT, "version": VERSION, "sha256": content_sha256(obj), "payload": obj}
    if tag is not None:
        record["tag"] = tag
    buffer = io.BytesIO()
    torch.save(record, buffer)
    return write_atomic(path, buffer.getbuffer(), root)


def load_checkpoint(path: str | Path, tag: str | None = None) -> Any:
    """The payload of a file written by :func:`save_atomic`, verified against its checksum (and ``tag`` when
    given and the file records one).

    Raises:
        FileNotFoundError: no file. CheckpointError: damaged, edited, of another format or another run.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    fix = "delete it to redo that run (`pts-torchrl resume` then recomputes it)"
    try:
        record = torch.load(path, weights_only=True)
    except Exception as error:  # torch raises several types for damaged files
        raise CheckpointError(f"{path} is damaged or not a pts-torchrl checkpoint "
                              f"({type(error).__name__}: {' '.join(str(error).split())[:200]}); {fix}") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT or record.get("version") != VERSION:
        raise CheckpointError(f"{path} is not a version-{VERSION} {FORMAT} file; {fix}")
    if content_sha256(record.get("payload")) != record.get("sha256"):
        raise CheckpointError(f"{path}: checksum mismatch (changed or damaged after it was written); {fix}")
    if tag is not None and record.get("tag", tag) != tag:
        raise CheckpointError(f"{path} belongs to another run (another config, seed or run: copied in?); {fix}")
    return record["payload"]
