"""Cart Pole and Heavy Cart Pole (Barto, Sutton & Anderson 1983), batched and torch-native.

Reference: A. Barto, R. Sutton & C. Anderson, "Neuronlike adaptive elements that can solve difficult
learning control problems", IEEE Trans. Systems, Man, and Cybernetics 13(5), 1983.

The physics as the paper's authors used them: Euler integration without friction, velocities
clipped to +-6. They equal gymnasium's ``CartPole-v1`` (``euler``) with the pole mass changed, up to
the velocity clip; the reward, the start and the episode cap differ. Heavy Cart Pole is
``CartPoleEnv(pole_mass=1.0)``.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import Tensor

from pts_torchrl.envs import _libm
from pts_torchrl.envs._batched_env import BatchedClassicControlEnv, StartMode, check_start
from pts_torchrl.envs.trial_generators import uniform
from pts_torchrl.facts.envs import CART_POLE
from pts_torchrl.facts.cart_pole import EPISODE_CAP, N_ACTIONS, OBSERVATION_DIMS, CartPoleParams



class _Constants(NamedTuple):
    force: Tensor  # [2] -F, +F per action
    low: Tensor  # [4] lower state clip (velocities only)
    high: Tensor  # [4] upper state clip
    limit: Tensor  # [4] failure thresholds on |state|
    fail_reward: Tensor  # [] -1
    zero: Tensor  # [] 0


@functools.cache
def _constants(params: CartPoleParams, dtype: torch.dtype, device: torch.device) -> _Constants:
    inf, v = math.inf, params.max_speed
    kw = {"dtype": dtype, "device": device}
    return _Constants(
        force=torch.tensor([-params.force_mag, params.force_mag], **kw),
        low=torch.tensor([-inf, -v, -inf, -v], **kw),
        high=torch.tensor([inf, v, inf, v], **kw),
        limit=torch.tensor([params.x_threshold, inf, params.theta_threshold, inf], **kw),
        fail_reward=torch.tensor(-1.0, **kw),
        zero=torch.tensor(0.0, **kw),
    )


def cart_pole_step(state: Tensor, action: Tensor, params: CartPoleParams) -> tuple[Tensor, Tensor, Tensor]:
    """One Euler step of Cart Pole for a batch of carts; pure and branch-free.

    With ``F = +-10`` N, ``m = m_c + m_p`` and ``l`` the pole's half-length::

        temp = (F + m_p l thdot^2 sin th) / m
        thacc = (g sin th - cos th temp) / (l (4/3 - m_p cos^2 th / m))
        xacc = temp - m_p l thacc cos th / m
        (x, xdot, th, thdot) += tau (xdot, xacc, thdot, thacc), then xdot, thdot clipped to +-6

    in gymnasium's operation order, with libm's ``cos``/``sin`` (:mod:`pts_torchrl.envs._libm`): in
    float64 equal bit for bit to the fused kernel's step (``kernels/physics.py``).

    Args:
        state: ``[*B, 4]`` states ``(x, xdot, th, thdot)``.
        action: ``[*B]`` int64 in ``{0 push left, 1 push right}``; not range-checked here.
        params: the constants.

    Returns:
        ``(next_state [*B, 4], reward [*B], terminated [*B] bool)``: terminated when
        ``|x'| > 2.4`` or ``|th'| > 12`` degrees, with reward -1 on that step and 0 otherwise.
    """
    k = _constants(params, state.dtype, state.device)
    total_mass = params.cart_mass + params.pole_mass
    pml = params.pole_mass * params.half_length
    _, xdot, th, thdot = state.unbind(-1)
    cos, sin = _libm.cos(th), _libm.sin(th)
    # the kernel's expressions, evaluated in its order in place (each IEEE operation rounds alike)
    temp = (thdot * thdot).mul_(pml).mul_(sin).add_(torch.take(k.force, action)).div_(total_mass)
    denominator = (4.0 / 3.0 - (cos * cos).mul_(params.pole_mass).div_(total_mass)).mul_(params.half_length)
    thacc = (sin * params.gravity).sub_(cos * temp).div_(denominator)
    xacc = temp - (thacc * pml).mul_(cos).div_(total_mass)
    derivative = torch.stack((xdot, xacc, thdot, thacc), dim=-1)
    next_state = torch.clamp(state + params.tau * derivative, k.low, k.high)
    terminated = (next_state.abs() > k.limit).any(dim=-1)
    return next_state, torch.where(terminated, k.fail_reward, k.zero), terminated


def cart_pole_start(
    shape: Sequence[int],
    params: CartPoleParams,
    *,
    start: StartMode = "fixed",
    generator: torch.Generator | None = None,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> Tensor:
    """Start states ``[*shape, 4]``: all zeros (``"fixed"``) or each ``~ U[-0.05, 0.05)`` (``"uniform"``).

    Random draws are made in float64 from ``generator`` whatever ``dtype``.
    """
    if check_start(start) == "fixed":
        return torch.zeros((*shape, 4), dtype=dtype, device=device)
    u = uniform((*shape, 4), generator=generator, device=device)
    r = params.uniform_start_range
    return (u * (2 * r) - r).to(dtype)


class CartPoleEnv(BatchedClassicControlEnv):
    """Cart Pole: balance a pole on a cart by pushing it left or right (Barto, Sutton & Anderson 1983).

    ``batch_size`` independent copies in one TorchRL ``EnvBase``; each copy resets on its own.
    Heavy Cart Pole, the paper's target task, is ``CartPoleEnv(pole_mass=1.0)``.

    Observation, ``"observation"`` ``[*B, 4]``:

    ====  ======================  ==========  =========
    idx   observation             min         max
    ====  ======================  ==========  =========
    0     cart position x (m)     -4.8        4.8
    1     cart velocity xdot      -6          6
    2     pole angle th (rad)     -24 deg     24 deg
    3     pole angular vel thdot  -6          6
    ====  ======================  ==========  =========

    (The episode fails at ``|x| > 2.4`` or ``|th| > 12`` degrees, so the last observation may pass
    those limits by one step.)

    Actions, ``"action"`` ``[*B]`` int64: 0 push left (-10 N), 1 push right (+10 N).

    Dynamics: g = 9.8, cart mass 1.0, pole mass 0.1 (Heavy: 1.0), half-length l = 0.5, tau = 0.02 s,
    Euler integration, no friction::

        temp = (F + m_p l thdot^2 sin th) / (m_c + m_p)
        thacc = (g sin th - cos th temp) / (l (4/3 - m_p cos^2 th / (m_c + m_p)))
        xacc = temp - m_p l thacc cos th / (m_c + m_p)
        x += tau xdot; xdot += tau xacc; th += tau thdot; thdot += tau thacc
        xdot, thdot clipped to [-6, 6]

    Reward: -1 on the failing step, 0 otherwise.

    Start: ``"fixed"`` (default, the authors') all zeros; ``"uniform"`` each ``~ U[-0.05, 0.05)``
    (gymnasium).

    Episode end: terminated when ``|x| > 2.4`` or ``|th| > 12`` degrees; truncated when
    ``"step_count"`` reaches ``max_episode_steps`` (1000 by default; ``None`` for no cap).

    Args:
        batch_size: number of independent copies (int or shape); ``()`` for one unbatched copy.
        seed: seed of the environment's ``torch.Generator`` (used by ``"uniform"`` starts).
        device: device of every tensor.
        dtype: floating dtype of observations and rewards (``torch.float32`` or ``torch.float64``).
        start: ``"fixed"`` or ``"uniform"``.
        max_episode_steps: episode cap, as a truncation; ``None`` for none.
        pole_mass: mass of the pole, 0.1 (Cart Pole) or 1.0 (Heavy Cart Pole).

    Example:
        >>> from pts_torchrl.envs import CartPoleEnv
        >>> env = CartPoleEnv(batch_size=4, pole_mass=1.0, seed=0)
        >>> rollout = env.rollout(50, break_when_any_done=False)
        >>> rollout["next", "observation"].shape
        torch.Size([4, 50, 4])
        >>> bool((rollout["next", "reward"] == -rollout["next", "terminated"].float()).all())
        True
    """

    N_ACTIONS = N_ACTIONS
    OBSERVATION_DIMS = OBSERVATION_DIMS
    EPISODE_CAP = EPISODE_CAP
    PHYSICS_ID = CART_POLE
    CONFIG_OPTIONS = ("pole_mass",)
    """Facts (``facts/cart_pole.py``) read by the config, the memory estimate and the fused engine
    (``envs/registry.py``); ``PHYSICS_ID`` names the compiled physics of the same dynamics (``facts/envs.py``)."""

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = (),
        seed: int | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype = torch.float32,
        start: StartMode = "fixed",
        max_episode_steps: int | None = EPISODE_CAP,
        pole_mass: float = 0.1,
    ) -> None:
        if not 0 < pole_mass < math.inf:
            raise ValueError(f"CartPoleEnv: pole_mass must be a positive mass, got {pole_mass!r}")
        params = CartPoleParams(pole_mass=pole_mass)
        x_max, th_max, v = 2 * params.x_threshold, 2 * params.theta_threshold, params.max_speed
        super().__init__(
            params=params,
            n_actions=self.N_ACTIONS,
            obs_low=(-x_max, -v, -th_max, -v),
            obs_high=(x_max, v, th_max, v),
            batch_size=batch_size,
            seed=seed,
            device=device,
            dtype=dtype,
            start=start,
            max_episode_steps=max_episode_steps,
        )

    def _physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return cart_pole_step(state, action, self.params)

    def _start_states(self) -> Tensor:
        return cart_pole_start(
            self.batch_size,
            self.params,
            start=self.start,
            generator=self._generator,
            dtype=self.dtype,
            device=self.device,
        )
