"""Mountain Car 3D (Taylor, Kuhlmann & Stone 2008, RL-Library version), batched and torch-native.

Reference: M. Taylor, G. Kuhlmann & P. Stone, "Autonomous transfer for reinforcement learning",
AAMAS 2008, as implemented in the RL-Library (the version SPEC section 2 names).

The target task of the paper's Mountain Car experiments: the car drives on a 2D surface, each axis
following the 2D Mountain Car law with its own position, and must reach the corner ``x, y >= 0.5``.
"""
from __future__ import annotations

import functools
from collections.abc import Sequence

import torch
from torch import Tensor

from pts_torchrl.envs import _libm
from pts_torchrl.envs._batched_env import BatchedClassicControlEnv, StartMode, check_start
from pts_torchrl.envs.trial_generators import uniform
from pts_torchrl.facts.envs import MC3D
from pts_torchrl.facts.mountain_car_3d import EPISODE_CAP, N_ACTIONS, OBSERVATION_DIMS, MountainCar3DParams



@functools.cache
def _force_table(params: MountainCar3DParams, dtype: torch.dtype, device: torch.device) -> Tensor:
    # (force_x, force_y) for the actions 0 Neutral, 1 West, 2 East, 3 South, 4 North
    f = params.force
    return torch.tensor([[0.0, 0.0], [-f, 0.0], [f, 0.0], [0.0, -f], [0.0, f]], dtype=dtype, device=device)


def mountain_car_3d_step(
    state: Tensor, action: Tensor, params: MountainCar3DParams
) -> tuple[Tensor, Tensor, Tensor]:
    """One step of Mountain Car 3D for a batch of cars; pure and branch-free.

    Per axis ``p`` in ``(x, y)`` with velocity ``v_p`` and action component ``a_p`` in ``{-1, 0, 1}``:
    ``v_p' = clip(v_p + 0.001 a_p - 0.0025 cos(3p), -0.07, 0.07)``, ``p' = clip(p + v_p', -1.2, 0.6)``,
    and ``v_p' = 0`` if ``p'`` is at a wall and ``v_p'`` points out of it.

    Args:
        state: ``[*B, 4]`` states ``(x, v_x, y, v_y)``.
        action: ``[*B]`` int64 in ``{0 Neutral, 1 West, 2 East, 3 South, 4 North}``; not range-checked.
        params: the constants.

    Returns:
        ``(next_state [*B, 4], reward [*B] = -1, terminated [*B] bool = x' >= 0.5 and y' >= 0.5)``.
    """
    pos, vel = state[..., 0::2], state[..., 1::2]
    force = _force_table(params, state.dtype, state.device).index_select(0, action.reshape(-1)).view(*action.shape, 2)
    vel = torch.clamp(vel + (force + _libm.cos(3 * pos) * -params.gravity), -params.max_speed, params.max_speed)
    pos = torch.clamp(pos + vel, params.min_position, params.max_position)
    vel = torch.where(pos <= params.min_position, vel.clamp(min=0.0), vel)
    vel = torch.where(pos >= params.max_position, vel.clamp(max=0.0), vel)
    next_state = torch.stack((pos, vel), dim=-1).flatten(-2)
    terminated = (pos >= params.goal_position).all(dim=-1)
    return next_state, torch.full_like(terminated, -1.0, dtype=state.dtype), terminated


def mountain_car_3d_start_offset(
    shape: Sequence[int],
    params: MountainCar3DParams,
    *,
    generator: torch.Generator | None = None,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> Tensor:
    """One start offset per car, ``[*shape]`` in ``[-0.005, 0.005)``, drawn in float64 from ``generator``."""
    u = uniform(tuple(shape), generator=generator, device=device)
    r = params.start_offset_range
    return (u * (2 * r) - r).to(dtype)


def mountain_car_3d_start(
    start_offset: Tensor,
    params: MountainCar3DParams,
    *,
    start: StartMode = "fixed",
    generator: torch.Generator | None = None,
) -> Tensor:
    """Start states ``[*B, 4]`` (dtype and device of ``start_offset`` ``[*B]``), velocities 0.

    ``"fixed"``: ``x = y = -pi/6 + start_offset`` (the car's own fixed offset);
    ``"uniform"``: ``x, y ~ U[-1.2, 0.4)`` drawn in float64 from ``generator``.
    """
    if check_start(start) == "fixed":
        pos = (start_offset + params.start_position).unsqueeze(-1).expand(*start_offset.shape, 2)
    else:
        u = uniform((*start_offset.shape, 2), generator=generator, device=start_offset.device)
        low, high = params.uniform_start_low, params.uniform_start_high
        pos = (u * (high - low) + low).to(start_offset.dtype)
    return torch.stack((pos, torch.zeros_like(pos)), dim=-1).flatten(-2)


class MountainCar3DEnv(BatchedClassicControlEnv):
    """Mountain Car 3D: reach the corner ``x, y >= 0.5`` of a 2D mountain (Taylor, Kuhlmann & Stone 2008).

    ``batch_size`` independent copies in one TorchRL ``EnvBase``; each copy resets on its own.

    Observation, ``"observation"`` ``[*B, 4]`` (the paper's order):

    ====  ============  =====  =====
    idx   observation   min    max
    ====  ============  =====  =====
    0     position x    -1.2   0.6
    1     velocity v_x  -0.07  0.07
    2     position y    -1.2   0.6
    3     velocity v_y  -0.07  0.07
    ====  ============  =====  =====

    Actions, ``"action"`` ``[*B]`` int64: 0 Neutral, 1 West (-x), 2 East (+x), 3 South (-y), 4 North (+y).

    Dynamics: each axis ``p`` in ``(x, y)`` follows the 2D law with its own position, where ``a_p`` is
    the action's component along ``p`` (-1, 0 or +1)::

        v_p <- clip(v_p + 0.001 a_p - 0.0025 cos(3 p), -0.07, 0.07)
        p <- clip(p + v_p, -1.2, 0.6);  v_p <- 0 if p is at a wall and v_p points out of it

    Reward: -1 every step.

    Start: ``"fixed"`` (default, RL-Library) ``x = y = -pi/6 + delta``, velocities 0, where ``delta`` is
    one offset per copy drawn in ``[-0.005, 0.005)`` when the env is seeded (or built) and kept for all
    of that copy's episodes (the buffer :attr:`start_offset`); ``"uniform"`` ``x, y ~ U[-1.2, 0.4)``,
    velocities 0.

    Episode end: terminated when ``x >= 0.5`` and ``y >= 0.5``; truncated when ``"step_count"``
    reaches ``max_episode_steps`` (4000 by default, as the RL-Library; ``None`` for no cap).

    Args:
        batch_size: number of independent copies (int or shape); ``()`` for one unbatched copy.
        seed: seed of the environment's ``torch.Generator`` (start offsets, ``"uniform"`` starts).
        device: device of every tensor.
        dtype: floating dtype of observations and rewards (``torch.float32`` or ``torch.float64``).
        start: ``"fixed"`` or ``"uniform"``.
        max_episode_steps: episode cap, as a truncation; ``None`` for none.

    Example:
        >>> from pts_torchrl.envs import MountainCar3DEnv
        >>> env = MountainCar3DEnv(batch_size=4, seed=0)
        >>> bool(((env.start_offset >= -0.005) & (env.start_offset < 0.005)).all())
        True
        >>> env.rollout(10, break_when_any_done=False)["next", "observation"].shape
        torch.Size([4, 10, 4])
    """

    start_offset: Tensor

    N_ACTIONS = N_ACTIONS
    OBSERVATION_DIMS = OBSERVATION_DIMS
    EPISODE_CAP = EPISODE_CAP
    START_MODES = ("fixed", "uniform")
    PHYSICS_ID = MC3D
    """Facts read by the config, the memory estimate and the fused engine (``envs/registry.py``)."""

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = (),
        seed: int | None = None,
        device: torch.device | str | None = None,
        dtype: torch.dtype = torch.float32,
        start: StartMode = "fixed",
        max_episode_steps: int | None = EPISODE_CAP,
    ) -> None:
        params = MountainCar3DParams()
        low = (params.min_position, -params.max_speed) * 2
        high = (params.max_position, params.max_speed) * 2
        super().__init__(
            params=params,
            n_actions=self.N_ACTIONS,
            obs_low=low,
            obs_high=high,
            batch_size=batch_size,
            seed=seed,
            device=device,
            dtype=dtype,
            start=start,
            max_episode_steps=max_episode_steps,
        )

    def _set_seed(self, seed: int | None) -> None:
        super()._set_seed(seed)
        offset = mountain_car_3d_start_offset(
            self.batch_size, self.params, generator=self._generator, dtype=self.dtype, device=self.device
        )
        self.register_buffer("start_offset", offset)

    def _physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return mountain_car_3d_step(state, action, self.params)

    def _start_states(self) -> Tensor:
        return mountain_car_3d_start(self.start_offset, self.params, start=self.start, generator=self._generator)
