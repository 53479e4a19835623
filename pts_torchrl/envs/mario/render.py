"""Pictures of the game: one copy's screen as an RGB array, episodes as an animated GIF or PNG strip.

Tiles, Mario, enemies, items and fireballs are drawn as coloured blocks on a 320 px wide view that
follows Mario, like the original's camera. Run ``python -m pts_torchrl.envs.mario.render --out
docs/mario.gif --steps 300`` to watch a scripted run-right-and-jump policy.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from pts_torchrl.envs.mario.level import (
    BRICK,
    COIN,
    GROUND,
    ITEM,
    KOOPA,
    PIPE,
    QCOIN,
    QPOWER,
    TILE,
    MarioLevel,
)
from pts_torchrl.facts.mario import MarioParams
from pts_torchrl.envs.mario.physics import FIRE, SMALL, MarioState

VIEW_WIDTH = 320
SKY = (92, 148, 252)
_SOLID_COLOURS = {GROUND: (200, 76, 12), PIPE: (0, 168, 0), BRICK: (168, 60, 0), QCOIN: (252, 160, 68),
                  QPOWER: (252, 160, 68)}
_USED = (136, 112, 80)
_COIN, _MUSHROOM, _FLOWER = (252, 216, 0), (228, 0, 88), (252, 120, 0)
_MARIO = {SMALL: (216, 40, 0), 1: (216, 40, 0), FIRE: (252, 252, 252)}
_GOOMBA, _KOOPA, _FIREBALL, _EXIT = (140, 80, 20), (0, 150, 0), (252, 96, 0), (220, 220, 220)


def _tile_colours(level: MarioLevel, cells: np.ndarray) -> np.ndarray:
    """[W, H, 3] uint8 colour of every tile of one copy, and a [W, H] mask of "small" tiles."""
    w, h = level.width, level.height
    rgb = np.zeros((w, h, 3), dtype=np.uint8)
    rgb[:] = SKY
    kinds = level.kinds
    state = np.where(level.cell_index >= 0, cells[np.maximum(level.cell_index, 0)], 1)
    for kind, colour in _SOLID_COLOURS.items():
        rgb[(kinds == kind) & ((state == 1) | (kind == GROUND) | (kind == PIPE))] = colour
    rgb[np.isin(kinds, (QCOIN, QPOWER)) & (state == 0)] = _USED
    rgb[(kinds == COIN) & (state == 1)] = _COIN
    rgb[(kinds == ITEM) & (state == 1)] = _MUSHROOM
    rgb[(kinds == ITEM) & (state == 2)] = _FLOWER
    return rgb


def _box(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour) -> None:
    hgt, wid = img.shape[:2]
    a, b = int(np.clip(np.floor(y0), 0, hgt)), int(np.clip(np.ceil(y1), 0, hgt))
    c, d = int(np.clip(np.floor(x0), 0, wid)), int(np.clip(np.ceil(x1), 0, wid))
    img[a:b, c:d] = colour


def render_frame(
    env_or_state, copy_index: int = 0, *, level: MarioLevel | None = None, params: MarioParams | None = None
) -> np.ndarray:
    """Copy ``copy_index``'s screen as uint8 RGB ``[H * 16, 320, 3]``.

    ``env_or_state`` is a :class:`~pts_torchrl.envs.mario.MarioEnv`, or a
    :class:`~pts_torchrl.envs.mario.physics.MarioState` together with its ``level`` and ``params``.

    Example:
        >>> from pts_torchrl.envs.mario import MarioEnv
        >>> from pts_torchrl.envs.mario.render import render_frame
        >>> env = MarioEnv(batch_size=2)
        >>> _ = env.reset()
        >>> render_frame(env, 1).shape
        (240, 320, 3)
    """
    if isinstance(env_or_state, MarioState):
        state = env_or_state
        if level is None:
            raise ValueError("a MarioState needs its level")
        params = params or MarioParams()
    else:
        state, level, params = env_or_state.state, env_or_state.level, env_or_state.params
    s = MarioState(*(t[copy_index].detach().cpu().numpy() for t in state))
    tiles = _tile_colours(level, s.cells)
    coins = np.isin(level.kinds, (COIN, ITEM))
    world = np.repeat(np.repeat(tiles.transpose(1, 0, 2), TILE, 0), TILE, 1)
    # coins and items are drawn smaller than a tile: restore the sky around them
    ring = np.ones((TILE, TILE), dtype=bool)
    ring[3:-3, 3:-3] = False
    ring_mask = np.kron(coins.T, ring).astype(bool)
    world[ring_mask] = SKY
    world[:, level.exit_col * TILE : level.exit_col * TILE + 2] = _EXIT
    width = level.width * TILE
    cam = int(np.clip(s.x[0] - VIEW_WIDTH / 2, 0, max(0, width - VIEW_WIDTH)))
    img = world[:, cam : cam + VIEW_WIDTH].copy()
    e = level.n_enemies
    for i in range(e):
        if s.alive[1 + i]:
            hgt = params.koopa_height if level.enemy_kind[i] == KOOPA else params.goomba_height
            colour = _KOOPA if level.enemy_kind[i] == KOOPA else _GOOMBA
            _box(img, s.x[1 + i] - 6 - cam, s.y[1 + i] + 1 - hgt, s.x[1 + i] + 6 - cam, s.y[1 + i] + 1, colour)
    f0 = s.x.shape[0] - params.max_fireballs
    for i in range(f0, s.x.shape[0]):
        if s.alive[i]:
            _box(img, s.x[i] - 4 - cam, s.y[i] - 7, s.x[i] + 4 - cam, s.y[i] + 1, _FIREBALL)
    hgt = params.small_height if s.mode == SMALL else params.large_height
    if s.invulnerable % 4 < 2:
        mx = s.x[0] - cam
        _box(img, mx - 6, s.y[0] + 1 - hgt, mx + 6, s.y[0] + 1, _MARIO[int(s.mode)])
        eye = mx + (2 if s.facing[0] > 0 else -4)
        _box(img, eye, s.y[0] + 3 - hgt, eye + 2, s.y[0] + 6 - hgt, (0, 0, 0))
    return img


def save_episode(frames: Sequence[np.ndarray], path: str | Path, *, fps: int = 15) -> Path:
    """Writes ``frames`` as an animated GIF (``.gif``) or, for any other suffix, a PNG strip of at
    most 8 evenly spaced frames side by side. Returns the path."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    else:
        picks = np.linspace(0, len(frames) - 1, min(8, len(frames))).round().astype(int)
        Image.fromarray(np.concatenate([frames[i] for i in picks], 1)).save(path)
    return path


def scripted_action(tick: int) -> int:
    """Run right holding jump, letting go of jump for 2 of every 14 ticks so Mario can jump again
    (11 = R+J+S, 8 = R+S)."""
    return 11 if tick % 14 < 12 else 8


def main(argv: Sequence[str] | None = None) -> None:
    from pts_torchrl.envs.mario.env import MarioEnv

    parser = argparse.ArgumentParser(description="Play a scripted Mario episode and save it as a GIF or PNG strip.")
    parser.add_argument("--out", default="docs/mario.gif")
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--level-seed", type=int, default=0)
    parser.add_argument("--no-enemies", action="store_true")
    parser.add_argument("--every", type=int, default=1, help="keep one frame in this many")
    args = parser.parse_args(argv)
    env = MarioEnv(batch_size=1, level_seed=args.level_seed, enemies=not args.no_enemies)
    td = env.reset()
    frames, points = [render_frame(env)], 0.0
    for t in range(args.steps):
        td["action"] = torch.tensor([scripted_action(t)])
        td = env.step(td)
        points += float(td["next", "reward"].sum())
        done = bool(td["next", "done"].any())
        if t % args.every == 0 or done:
            frames.append(render_frame(env))
        if done:
            break
        td = td["next"]
    out = save_episode(frames, args.out)
    print(f"{out}: {len(frames)} frames, {t + 1} ticks, {points:.0f} points")


if __name__ == "__main__":
    main()
