"""Scalar numba physics of the paper's environments (SPEC section 2), one copy at a time.

Each ``*_step`` advances one copy in place: ``s`` is a float64 state row, ``a`` the action;
it returns ``(reward, terminated)``. Truncation by the episode cap is the agent loop's business.

- Mountain Car 2D (Moore 1990; Sutton & Barto): ``v <- clip(v + 0.001 (a - 1) - 0.0025 cos(3x), +-0.07)``,
  ``x <- clip(x + v, -1.2, 0.6)``, ``v <- 0`` at the left wall when ``v < 0``; terminal at ``x >= 0.5``.
- Mountain Car 3D (Taylor, Kuhlmann & Stone 2008, RL-Library): the 2D law per axis; state
  ``(x, v_x, y, v_y)``, actions Neutral, West, East, South, North; an outward velocity at either wall
  becomes 0; terminal when ``x >= 0.5`` and ``y >= 0.5``.
- Cart Pole (Barto, Sutton & Anderson 1983), Euler integration in gymnasium's operation order,
  both velocities clipped to +-6; reward -1 on the failing step, 0 otherwise.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from pts_torchrl.facts.cart_pole import CartPoleParams
from pts_torchrl.facts.envs import CART_POLE, MC2D, MC3D, PARAMS, TITLES
from pts_torchrl.facts.mountain_car import MountainCarParams
from pts_torchrl.facts.mountain_car_3d import MountainCar3DParams
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels._numba_cache import CACHE

# Mountain Car's constants from the facts' dataclasses (2D and 3D share them; compile-time constants of the
# kernels, so facts/ is part of the numba cache's source stamp, kernels/_numba_cache.py)
_MC = MountainCarParams()
_MC_FIELDS = ("min_position", "max_position", "max_speed", "goal_position", "force", "gravity")


def _compiled_differently(params) -> list[str]:
    """The Mountain Car constants of ``params`` that differ from the ones compiled into the kernels."""
    return [f"{f}={getattr(params, f)!r} (compiled: {getattr(_MC, f)!r})" for f in _MC_FIELDS
            if getattr(params, f) != getattr(_MC, f)]


if _compiled_differently(MountainCar3DParams()):
    raise RuntimeError("kernels/physics.py assumes Mountain Car 2D and 3D share their constants")
_MC_MIN, _MC_MAX, _MC_VMAX, _MC_GOAL = _MC.min_position, _MC.max_position, _MC.max_speed, _MC.goal_position
_MC_FORCE, _MC_GRAVITY = _MC.force, _MC.gravity

# Cart Pole parameter vector layout (see ``cart_pole_params``).
CP_GRAVITY, CP_TOTAL_MASS, CP_POLEMASS_LENGTH, CP_LENGTH, CP_MASSPOLE = 0, 1, 2, 3, 4
CP_FORCE, CP_TAU, CP_X_THRESHOLD, CP_THETA_THRESHOLD, CP_V_MAX = 5, 6, 7, 8, 9


def cart_pole_params(params: CartPoleParams = CartPoleParams()) -> np.ndarray:
    """The env's :class:`~pts_torchrl.facts.cart_pole.CartPoleParams` as the float64 vector the kernel reads.

    >>> p = cart_pole_params(CartPoleParams(pole_mass=1.0))
    >>> float(p[CP_TOTAL_MASS]), float(p[CP_POLEMASS_LENGTH])
    (2.0, 0.5)
    """
    p = np.zeros(10)
    p[CP_GRAVITY] = params.gravity
    p[CP_TOTAL_MASS] = params.cart_mass + params.pole_mass
    p[CP_POLEMASS_LENGTH] = params.pole_mass * params.half_length
    p[CP_LENGTH] = params.half_length
    p[CP_MASSPOLE] = params.pole_mass
    p[CP_FORCE] = params.force_mag
    p[CP_TAU] = params.tau
    p[CP_X_THRESHOLD] = params.x_threshold
    p[CP_THETA_THRESHOLD] = params.theta_threshold
    p[CP_V_MAX] = params.max_speed
    return p


def env_params(env: int, params=None) -> np.ndarray:
    """The parameter vector ``env_step`` expects from the env's ``*Params`` (its defaults for ``None``).

    Cart Pole's are a vector the kernel reads; Mountain Car's are compiled in (the vector is empty), so
    params that differ from them are refused rather than silently run with the compiled ones.
    """
    params = PARAMS[env]() if params is None else params
    if not isinstance(params, PARAMS[env]):
        raise TypeError(f"the fused {TITLES[env]} physics takes {PARAMS[env].__name__}, not {type(params).__name__}")
    if env == CART_POLE:
        return cart_pole_params(params)
    differ = _compiled_differently(params)
    if differ:
        raise ValueError(f"the fused kernels compiled Mountain Car's constants in at import, and {', '.join(differ)}: "
                         "restart Python after editing the MountainCarParams defaults, or use engine.backend=torch")
    return np.zeros(0)


@nb.njit(cache=CACHE, inline="always")
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@nb.njit(cache=CACHE, inline="always")
def _mc_axis(x, v, push):
    """One Mountain Car axis: returns the new ``(x, v)``; ``push`` in {-1, 0, 1}."""
    v = _clip(v + (push * _MC_FORCE + math.cos(3 * x) * (-_MC_GRAVITY)), -_MC_VMAX, _MC_VMAX)
    x = _clip(x + v, _MC_MIN, _MC_MAX)
    return x, v


@leaf
def mc2d_step(s, a):
    """Mountain Car 2D; actions 0 Left, 1 Neutral, 2 Right; reward -1."""
    x, v = _mc_axis(s[0], s[1], a - 1)
    if x == _MC_MIN and v < 0:
        v = 0.0
    s[0] = x
    s[1] = v
    return -1.0, x >= _MC_GOAL


@leaf
def mc3d_step(s, a):
    """Mountain Car 3D; actions 0 Neutral, 1 West, 2 East, 3 South, 4 North; reward -1."""
    px = -1 if a == 1 else (1 if a == 2 else 0)
    py = -1 if a == 3 else (1 if a == 4 else 0)
    x, vx = _mc_axis(s[0], s[1], px)
    y, vy = _mc_axis(s[2], s[3], py)
    if (x == _MC_MIN and vx < 0) or (x == _MC_MAX and vx > 0):
        vx = 0.0
    if (y == _MC_MIN and vy < 0) or (y == _MC_MAX and vy > 0):
        vy = 0.0
    s[0] = x
    s[1] = vx
    s[2] = y
    s[3] = vy
    return -1.0, x >= _MC_GOAL and y >= _MC_GOAL


@leaf
def cart_pole_step(s, a, p):
    """Cart Pole with constants ``p`` (``cart_pole_params``); actions 0 left, 1 right."""
    x, x_dot, theta, theta_dot = s[0], s[1], s[2], s[3]
    force = p[CP_FORCE] if a == 1 else -p[CP_FORCE]
    costheta = math.cos(theta)
    sintheta = math.sin(theta)
    total = p[CP_TOTAL_MASS]
    pml = p[CP_POLEMASS_LENGTH]
    temp = (force + pml * (theta_dot * theta_dot) * sintheta) / total
    thetaacc = (p[CP_GRAVITY] * sintheta - costheta * temp) / (
        p[CP_LENGTH] * (4.0 / 3.0 - p[CP_MASSPOLE] * (costheta * costheta) / total)
    )
    xacc = temp - pml * thetaacc * costheta / total
    tau = p[CP_TAU]
    vmax = p[CP_V_MAX]
    x = x + tau * x_dot
    x_dot = _clip(x_dot + tau * xacc, -vmax, vmax)
    theta = theta + tau * theta_dot
    theta_dot = _clip(theta_dot + tau * thetaacc, -vmax, vmax)
    s[0] = x
    s[1] = x_dot
    s[2] = theta
    s[3] = theta_dot
    xt = p[CP_X_THRESHOLD]
    tt = p[CP_THETA_THRESHOLD]
    terminated = x < -xt or x > xt or theta < -tt or theta > tt
    return (-1.0 if terminated else 0.0), terminated


@leaf
def env_step(env, s, a, p):
    """Dispatch on the env id (``MC2D``, ``MC3D``, ``CART_POLE``); returns ``(reward, terminated)``."""
    if env == MC2D:
        return mc2d_step(s, a)
    if env == MC3D:
        return mc3d_step(s, a)
    return cart_pole_step(s, a, p)
