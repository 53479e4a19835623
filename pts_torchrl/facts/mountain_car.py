"""The facts of Mountain Car 2D (Moore 1990; Sutton & Barto 1998, Example 8.2), torch-free: its constants and
sizes, and the per-axis law that Mountain Car 3D shares (:class:`MountainCarLaw`).

The env (``pts_torchrl/envs/mountain_car.py``) and the compiled physics (``pts_torchrl/kernels/physics.py``)
both read them here.
"""
from __future__ import annotations

from dataclasses import dataclass

N_ACTIONS = 3
OBSERVATION_DIMS = 2
EPISODE_CAP = 5000
"""actions 0 accelerate left, 1 neutral, 2 accelerate right; observation (x, v); the paper's cap."""


@dataclass(frozen=True)
class MountainCarLaw:
    """One axis of Mountain Car: ``v <- clip(v + force push - gravity cos(3 x), +-max_speed)``,
    ``x <- clip(x + v, min_position, max_position)``; the goal at ``x >= goal_position``."""

    min_position: float = -1.2
    max_position: float = 0.6
    max_speed: float = 0.07
    goal_position: float = 0.5
    force: float = 0.001
    gravity: float = 0.0025


@dataclass(frozen=True)
class MountainCarParams(MountainCarLaw):
    """Constants of Mountain Car (Sutton & Barto 1998); the defaults are the paper's."""

    start_position: float = -0.5
    uniform_start_low: float = -0.6
    uniform_start_high: float = -0.4
