"""The facts of Mountain Car 3D (Taylor, Kuhlmann & Stone 2008, RL-Library): its constants and sizes, torch-free.

The env (``pts_torchrl/envs/mountain_car_3d.py``) and the compiled physics (``pts_torchrl/kernels/physics.py``) both read
them here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

N_ACTIONS = 5
OBSERVATION_DIMS = 4
EPISODE_CAP = 4000
"""actions Neutral, West, East, South, North; observation (x, v_x, y, v_y); the paper's cap."""


@dataclass(frozen=True)
class MountainCar3DParams:
    """Constants of Mountain Car 3D (Taylor, Kuhlmann & Stone 2008); the defaults are the paper's."""

    min_position: float = -1.2
    max_position: float = 0.6
    max_speed: float = 0.07
    goal_position: float = 0.5
    force: float = 0.001
    gravity: float = 0.0025
    start_position: float = -math.pi / 6
    start_offset_range: float = 0.005
    uniform_start_low: float = -1.2
    uniform_start_high: float = 0.4
