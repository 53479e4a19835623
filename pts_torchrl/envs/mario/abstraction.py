"""The learner's 7072-state view of Mario (Brys et al. 2015, section 4.3) and the transfer chi_S.

Index layout::

    flags = 8 * can_jump + 4 * on_ground + 2 * facing_right + can_shoot          (0 .. 15)
    cx, cy = trunc(enemy_offset / 13)         (cells of 13 px, truncated toward zero)
    enemy = 21 * (cx + 10) + (cy + 10)   if -10 <= cx, cy <= 10   (0 .. 440)
            440 + 1 = NONE_CELL          otherwise, or when there is no enemy
    state = 442 * flags + enemy                                                    (0 .. 7071)

The source task (no enemies) therefore only visits states with ``enemy == NONE_CELL``, inside the
same index space, and chi_S(s) sets the enemy part of s to ``NONE_CELL``.
"""

from __future__ import annotations

from typing import Sequence, overload

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from pts_torchrl.facts.mario import CELL_PX, N_ENEMY_CELLS, N_STATES, NONE_CELL, RADIUS, SIDE  # noqa: F401


def mario_state_index(
    can_jump: torch.Tensor,
    on_ground: torch.Tensor,
    facing_right: torch.Tensor,
    can_shoot: torch.Tensor,
    enemy_offset: torch.Tensor,
) -> torch.Tensor:
    """The state index (int64 [B]) of the module docstring's layout; ``enemy_offset`` is [B, 2] px."""
    flags = 8 * can_jump.long() + 4 * on_ground.long() + 2 * facing_right.long() + can_shoot.long()
    cell = torch.trunc(enemy_offset / CELL_PX)
    inside = (cell.abs() <= RADIUS).all(-1)
    cell = torch.where(inside[..., None], cell, 0.0).long() + RADIUS
    enemy = torch.where(inside, SIDE * cell[..., 0] + cell[..., 1], NONE_CELL)
    return N_ENEMY_CELLS * flags + enemy


@overload
def mario_source_state(target_state_index: int) -> int: ...
@overload
def mario_source_state(target_state_index: torch.Tensor) -> torch.Tensor: ...
def mario_source_state(target_state_index):
    """chi_S: keeps the four booleans of a target state and sets the enemy part to "none".

    Example:
        >>> from pts_torchrl.envs.mario.abstraction import mario_source_state
        >>> mario_source_state(442 * 5 + 17)
        2651
    """
    return target_state_index - target_state_index % N_ENEMY_CELLS + NONE_CELL


class MarioStateAbstraction(TensorDictModuleBase):
    """Maps MarioEnv's raw observation to the paper's tabular state (int64 [B] in [0, 7072)).

    Reads four booleans and the closest enemy's pixel offset, writes ``out_key``; the layout is in
    the module docstring of :mod:`pts_torchrl.envs.mario.abstraction`.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from pts_torchrl.envs.mario.abstraction import MarioStateAbstraction
        >>> td = TensorDict({
        ...     "can_jump": torch.tensor([True]), "on_ground": torch.tensor([True]),
        ...     "facing_right": torch.tensor([True]), "can_shoot": torch.tensor([False]),
        ...     "enemy_offset": torch.tensor([[-12.0, 13.0]])}, batch_size=[1])
        >>> MarioStateAbstraction()(td)["state"].tolist()   # 442 * 14 + 21 * 10 + 11
        [6409]
    """

    def __init__(
        self,
        *,
        in_keys: Sequence[NestedKey] = ("can_jump", "on_ground", "facing_right", "can_shoot", "enemy_offset"),
        out_key: NestedKey = "state",
    ) -> None:
        super().__init__()
        if len(in_keys) != 5:
            raise ValueError("in_keys: can_jump, on_ground, facing_right, can_shoot, enemy_offset")
        self.in_keys = list(in_keys)
        self.out_keys = [out_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], mario_state_index(*(tensordict.get(k) for k in self.in_keys)))
        return tensordict
