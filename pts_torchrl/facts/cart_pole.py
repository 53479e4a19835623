"""The facts of Cart Pole and Heavy Cart Pole (Barto, Sutton & Anderson 1983): its constants and sizes, torch-free.

The env (``pts_torchrl/envs/cart_pole.py``) and the compiled physics (``pts_torchrl/kernels/physics.py``) both read
them here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

N_ACTIONS = 2
OBSERVATION_DIMS = 4
EPISODE_CAP = 1000
"""actions push left, push right; observation (x, x_dot, theta, theta_dot); the paper's cap."""


@dataclass(frozen=True)
class CartPoleParams:
    """Constants of Cart Pole (Barto, Sutton & Anderson 1983); ``pole_mass=1.0`` is Heavy Cart Pole."""

    gravity: float = 9.8
    cart_mass: float = 1.0
    pole_mass: float = 0.1
    half_length: float = 0.5
    force_mag: float = 10.0
    tau: float = 0.02
    max_speed: float = 6.0
    x_threshold: float = 2.4
    theta_threshold: float = 12 * 2 * math.pi / 360
    uniform_start_range: float = 0.05
