"""Writing a results directory: atomic files, no writes through links, a full disk, the --force swap, the lock."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest
import torch

from pts_torchrl._atomic import DiskFullError, LinkError, write_atomic
from pts_torchrl.trainers import results_dir
from pts_torchrl.trainers.checkpoint import CheckpointError, load_checkpoint, save_atomic
from pts_torchrl.trainers.results_dir import DirectoryLock, FreshResults


def test_write_atomic_replaces_a_file_and_leaves_no_temporary(tmp_path):
    path = write_atomic(tmp_path / "a.txt", "old")
    write_atomic(path, b"new")
    assert path.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_write_atomic_refuses_a_link_and_a_linked_directory_below_root(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (tmp_path / "link").symlink_to(victim)
    with pytest.raises(LinkError, match="link is a symbolic link"):
        write_atomic(tmp_path / "link", "x")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "D").mkdir()
    (tmp_path / "D" / "runs").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(LinkError, match="runs is a symbolic link"):
        save_atomic({"x": 1}, tmp_path / "D" / "runs" / "r.pt", root=tmp_path / "D")
    assert victim.read_text() == "precious" and not any((tmp_path / "elsewhere").iterdir())


def test_a_full_disk_keeps_the_old_file_and_removes_the_temporary(tmp_path, monkeypatch):
    path = write_atomic(tmp_path / "episodes.csv", "old rows")

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(DiskFullError, match="^disk full .*/episodes.csv; nothing was left half-written"):
        write_atomic(path, "new rows")
    with pytest.raises(DiskFullError, match="disk full"):
        save_atomic({"w": torch.zeros(1000)}, tmp_path / "c.pt")  # torch.save's own error would name no cause
    monkeypatch.undo()
    assert path.read_text() == "old rows" and sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv"]


def test_a_run_file_is_tied_to_its_tag(tmp_path):
    path = save_atomic({"x": torch.ones(2)}, tmp_path / "r.pt", tag="config-a:runs/r.pt")
    assert torch.equal(load_checkpoint(path, "config-a:runs/r.pt")["x"], torch.ones(2))
    with pytest.raises(CheckpointError, match="belongs to another run"):
        load_checkpoint(path, "config-b:runs/r.pt")


def test_the_lock_is_the_directory_not_the_lock_file(tmp_path):
    lock = DirectoryLock(tmp_path / "D")
    (tmp_path / "D" / ".lock").unlink()
    with pytest.raises(results_dir.ResultsDirError, match="in use"):
        DirectoryLock(tmp_path / "D")
    lock.release()
    DirectoryLock(tmp_path / "D").release()


def _results(path: Path, text: str) -> Path:
    path.mkdir()
    (path / "config.yaml").write_text(text)
    (path / "manifest.json").write_text('{"format": "pts-torchrl.results"}')
    return path


def test_the_force_swap_is_one_exchange(tmp_path, monkeypatch):
    out = _results(tmp_path / "D", "old")
    if not results_dir._exchange(_results(tmp_path / "probe", "x"), out):
        pytest.skip("this file system has no RENAME_EXCHANGE")
    results_dir._exchange(tmp_path / "probe", out)  # back
    (tmp_path / "probe" / "config.yaml").unlink()
    (tmp_path / "probe" / "manifest.json").unlink()
    (tmp_path / "probe").rmdir()

    def no_rename(*args):
        raise AssertionError("a second rename: a crash between the two would leave no results at D")

    monkeypatch.setattr(os, "rename", no_rename)
    with FreshResults(out, force=True) as fresh:
        (fresh.path / "config.yaml").write_text("new")
        assert fresh.saved() == out
    assert (out / "config.yaml").read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["D"]


def test_a_temporary_left_by_a_killed_write_is_this_tools_own(tmp_path):
    out = _results(tmp_path / "D", "x")
    (out / ".episodes.csv.tmp-123").write_text("half")
    assert results_dir.is_results_dir(out)
    (out / ".notes.tmp-123").write_text("mine")
    assert not results_dir.is_results_dir(out)
