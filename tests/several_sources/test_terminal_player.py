"""The terminal player, driven through a pseudo-terminal, and ``pts-torchrl record``: the files they write."""
from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time

import numpy as np
import torch

from pts_torchrl.cli import main
from pts_torchrl.envs import MountainCarEnv
from pts_torchrl.modules.demonstrations import load_demonstrations

RIGHT, LEFT, DOWN = "\x1b[C", "\x1b[D", "\x1b[B"


def read_until(fd: int, text: bytes, timeout: float = 120.0) -> bytes:
    """Read the player's screen until ``text`` appears (a timeout is a failure, never a measurement)."""
    seen, deadline = b"", time.monotonic() + timeout
    while text not in seen:
        assert time.monotonic() < deadline, f"the player never showed {text!r}; it showed {seen[-400:]!r}"
        ready, _, _ = select.select([fd], [], [], 1.0)
        if ready:
            try:
                seen += os.read(fd, 4096)
            except OSError:  # the child closed the terminal
                break
    return seen


def test_a_person_plays_mountain_car_in_a_pty(tmp_path):
    out = tmp_path / "me.npz"
    leader, follower = pty.openpty()
    child = subprocess.Popen([sys.executable, "-m", "pts_torchrl.cli", "play", "configs/mountain_car.yaml",
                              "--episodes", "2", "--out", str(out)], stdin=follower, stdout=follower, stderr=follower,
                             close_fds=True)
    os.close(follower)
    try:
        read_until(leader, b"step 0 ")
        screen, step = b"", 0
        for key in [RIGHT, RIGHT, "x", LEFT, DOWN, " ", RIGHT]:  # "x" is no key of the game: ignored, no step
            os.write(leader, key.encode())
            if key != "x":
                step += 1
                screen = read_until(leader, f"step {step} ".encode())
        os.write(leader, b"q")
        assert child.wait(timeout=120) == 0
        assert b"o" in screen and b"|" in screen  # the car and the goal on the track
    finally:
        if child.poll() is None:
            child.kill()
        os.close(leader)
    demos = load_demonstrations(out, expected_env="mountain_car_2d")
    assert demos.actions.tolist() == [2, 2, 0, 1, 1, 2] and demos.episodes.tolist() == [0] * 6
    env = MountainCarEnv(batch_size=1, seed=0, dtype=torch.float64)  # the fixed start, then the physics under those actions
    state = env.start_states().clone()
    for i, action in enumerate(demos.actions):
        assert np.array_equal(demos.observations[i], state[0].numpy())
        state, _, _ = env.physics(state, torch.tensor([int(action)]))


def test_record_writes_a_scripted_policys_episodes(tmp_path, capsys):
    out = tmp_path / "scripted.npz"
    assert main(["record", "configs/mountain_car.yaml", "--scripted", "--episodes", "2", "--out", str(out)]) == 0
    demos = load_demonstrations(out)
    assert demos.episodes.max() == 1 and len(demos.returns) == 2
    assert (demos.returns == -np.bincount(demos.episodes)).all()  # -1 a step until the goal
    pushes = np.where(demos.observations[:, 1] >= 0, 2, 0)
    assert np.array_equal(demos.actions, pushes)  # along the velocity
    assert "pairs of 2 episodes" in capsys.readouterr().out
