"""Checkpoint and run files: a round trip, and a refusal by name for every kind of damage."""
from __future__ import annotations

import pytest
import torch

from pts_torchrl.trainers.checkpoint import CheckpointError, content_sha256, load_checkpoint, save_atomic


def _state():
    weights = torch.linspace(-3.0, 3.0, 100_000, dtype=torch.float64).reshape(10, 10_000)
    return {"modules": {"q.weight": weights}, "rng": torch.Generator().manual_seed(0).get_state(),
            "state": (torch.zeros(3), torch.tensor(7)), "agent_steps": 12, "finished": False, "name": None}


def test_round_trip_keeps_every_value(tmp_path):
    state = _state()
    loaded = load_checkpoint(save_atomic(state, tmp_path / "c.pt"))
    assert content_sha256(loaded) == content_sha256(state) and torch.equal(loaded["modules"]["q.weight"],
                                                                             state["modules"]["q.weight"])
    assert loaded["state"][1].item() == 7 and loaded["agent_steps"] == 12 and loaded["name"] is None


def test_2000_flipped_bytes_in_the_weights_are_refused(tmp_path):
    path = save_atomic(_state(), tmp_path / "c.pt")
    data = bytearray(path.read_bytes())
    middle = len(data) // 2  # the 800 kB weight tensor fills most of the file
    data[middle:middle + 2000] = bytes(b ^ 0x55 for b in data[middle:middle + 2000])
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="c.pt: checksum mismatch"):
        load_checkpoint(path)


def test_truncated_foreign_and_old_files_are_refused(tmp_path):
    path = save_atomic(_state(), tmp_path / "c.pt")
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="c.pt is damaged or not a pts-torchrl checkpoint"):
        load_checkpoint(path)
    torch.save({"steps": torch.zeros(2, 2)}, tmp_path / "old.pt")  # the format before checksums
    with pytest.raises(CheckpointError, match="is not a version-2 pts-torchrl.checkpoint file"):
        load_checkpoint(tmp_path / "old.pt")
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")
