"""A batched Mario-like platformer for the Mario experiments of Brys et al. (2015)."""

from __future__ import annotations

from pts_torchrl.envs.mario.abstraction import (
    N_ENEMY_CELLS,
    N_STATES,
    NONE_CELL,
    MarioStateAbstraction,
    mario_source_state,
    mario_state_index,
)
from pts_torchrl.envs.mario.env import MarioEnv
from pts_torchrl.envs.mario.level import MarioLevel, generate_ascii, generate_level
from pts_torchrl.facts.mario import MarioParams
from pts_torchrl.envs.mario.physics import MarioState, mario_initial_state, mario_observe, mario_step

__all__ = [
    "MarioEnv",
    "MarioLevel",
    "MarioParams",
    "MarioState",
    "MarioStateAbstraction",
    "N_ENEMY_CELLS",
    "N_STATES",
    "NONE_CELL",
    "generate_ascii",
    "generate_level",
    "mario_initial_state",
    "mario_observe",
    "mario_source_state",
    "mario_state_index",
    "mario_step",
]
