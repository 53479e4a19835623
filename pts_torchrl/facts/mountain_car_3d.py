"""The facts of Mountain Car 3D (Taylor, Kuhlmann & Stone 2008, RL-Library), torch-free: its constants and sizes;
each axis follows Mountain Car's law (:class:`~pts_torchrl.facts.mountain_car.MountainCarLaw`).

The env (``pts_torchrl/envs/mountain_car_3d.py``) and the compiled physics (``pts_torchrl/kernels/physics.py``)
both read them here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pts_torchrl.facts.mountain_car import MountainCarLaw

N_ACTIONS = 5
OBSERVATION_DIMS = 4
EPISODE_CAP = 4000
"""actions Neutral, West, East, South, North; observation (x, v_x, y, v_y); the paper's cap."""


@dataclass(frozen=True)
class MountainCar3DParams(MountainCarLaw):
    """Constants of Mountain Car 3D (Taylor, Kuhlmann & Stone 2008); the defaults are the paper's."""

    start_position: float = -math.pi / 6
    start_offset_range: float = 0.005
    uniform_start_low: float = -1.2
    uniform_start_high: float = 0.4
