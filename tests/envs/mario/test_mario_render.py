"""Frames have the right shape and show Mario; GIF and PNG strip files are written."""

from __future__ import annotations

import numpy as np
from PIL import Image

from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mario.render import SKY, main, render_frame, save_episode


def test_frames_and_files(tmp_path):
    env = MarioEnv(batch_size=2)
    env.reset()
    frame = render_frame(env, 1)
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert (frame != SKY).any(-1).mean() > 0.1  # ground and Mario are drawn
    again = render_frame(env.state, 1, level=env.level, params=env.params)
    assert np.array_equal(frame, again)
    gif = save_episode([frame, frame[:, ::-1].copy()], tmp_path / "a.gif")  # Pillow merges equal frames
    png = save_episode([frame] * 3, tmp_path / "a.png")
    assert Image.open(gif).n_frames == 2
    assert Image.open(png).size == (3 * 320, 240)


def test_cli_writes_a_gif(tmp_path):
    main(["--out", str(tmp_path / "m.gif"), "--steps", "10"])
    assert (tmp_path / "m.gif").stat().st_size > 0
