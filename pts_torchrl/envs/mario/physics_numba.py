"""The game step on the compiled tick, over copies: the fast path, equal to the torch step.

:func:`mario_step_inplace` runs :func:`~pts_torchrl.kernels.mario_tick.tick_kernel` (exactly the tick of
:func:`~pts_torchrl.envs.mario.physics.mario_step`: same order, float32 arithmetic, same tie rules) on the state's
own tensors (CPU only). The tests compare it with the torch step tick by tick.
"""
from __future__ import annotations

import numpy as np
import torch

from pts_torchrl.envs.mario.level import LevelTensors
from pts_torchrl.envs.mario.physics import ACTION_KEYS, MarioState
from pts_torchrl.facts.mario import MarioParams
from pts_torchrl.kernels import mario_tick_constants, mario_tick_kernel


def mario_step_inplace(
    level: LevelTensors, state: MarioState, action: torch.Tensor, params: MarioParams
) -> tuple[torch.Tensor, torch.Tensor]:
    """The tick of :func:`~pts_torchrl.envs.mario.physics.mario_step`, written into ``state``'s
    tensors (which must be contiguous CPU tensors that no one else reads as the old state).

    Returns ``(reward [B] float32, terminated [B] bool)``.

    Example:
        >>> import torch
        >>> from pts_torchrl.envs.mario import MarioParams, generate_level
        >>> from pts_torchrl.envs.mario.level import level_tensors
        >>> from pts_torchrl.envs.mario.physics import mario_initial_state
        >>> from pts_torchrl.envs.mario.physics_numba import mario_step_inplace
        >>> p = MarioParams(); lvl = level_tensors(generate_level(0), p)
        >>> s = mario_initial_state(lvl, p, 3)
        >>> reward, terminated = mario_step_inplace(lvl, s, torch.tensor([2, 5, 8]), p)
        >>> reward.tolist(), int(s.tick[0])
        ([-1.0, -1.0, -1.0], 1)
    """
    c, ic = mario_tick_constants(params)
    batch = action.shape[0]
    reward = torch.empty(batch, dtype=torch.float32, device="cpu")  # a CPU kernel
    terminated = torch.empty(batch, dtype=torch.bool, device="cpu")
    lv = level
    mario_tick_kernel(lv.kind3.numpy(), lv.cell.numpy(), lv.solid.numpy(), lv.collect.numpy(), lv.cell_value.numpy(),
            lv.cell_is_item.numpy(), lv.item_cell.numpy(), lv.enemy_height.numpy(), lv.width, lv.height,
            lv.n_cells, np.float32(lv.exit_x), c, ic, ACTION_KEYS.numpy(), action.numpy(),
            *(t.numpy() for t in state), reward.numpy(), terminated.numpy())
    return reward, terminated
