"""Batched, torch-native TorchRL environments: B independent copies in one ``EnvBase``.

Each environment has a frozen ``*Params`` dataclass, a pure branch-free ``*_step`` function and a
``*_start`` function over tensors, and an ``EnvBase`` class that wraps them.
"""
from __future__ import annotations

from pts_torchrl.envs._batched_env import BatchedClassicControlEnv, StartMode
from pts_torchrl.envs.cart_pole import CartPoleEnv, CartPoleParams, cart_pole_start, cart_pole_step
from pts_torchrl.envs.mario import MarioEnv, MarioParams
from pts_torchrl.envs.mountain_car import (
    MountainCarEnv,
    MountainCarParams,
    mountain_car_start,
    mountain_car_step,
)
from pts_torchrl.envs.mountain_car_3d import (
    MountainCar3DEnv,
    MountainCar3DParams,
    mountain_car_3d_start,
    mountain_car_3d_start_offset,
    mountain_car_3d_step,
)

__all__ = [
    "BatchedClassicControlEnv",
    "CartPoleEnv",
    "CartPoleParams",
    "MarioEnv",
    "MarioParams",
    "MountainCar3DEnv",
    "MountainCar3DParams",
    "MountainCarEnv",
    "MountainCarParams",
    "StartMode",
    "cart_pole_start",
    "cart_pole_step",
    "mountain_car_3d_start",
    "mountain_car_3d_start_offset",
    "mountain_car_3d_step",
    "mountain_car_start",
    "mountain_car_step",
]
