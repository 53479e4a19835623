"""Mountain Car 2D (Moore 1990; Sutton & Barto 1998, Example 8.2), batched and torch-native.

References: A. Moore, *Efficient memory-based learning for robot control*, PhD thesis, Cambridge 1990;
R. Sutton & A. Barto, *Reinforcement Learning: An Introduction*, MIT Press 1998, Example 8.2.

The source task of the paper's Mountain Car experiments; the dynamics equal gymnasium's
``MountainCar-v0`` without its 200-step ``TimeLimit``.
"""
from __future__ import annotations

import functools
from collections.abc import Sequence

import torch
from torch import Tensor

from pts_torchrl.envs import _libm
from pts_torchrl.envs._batched_env import BatchedClassicControlEnv, StartMode, check_start
from pts_torchrl.envs.trial_generators import uniform
from pts_torchrl.facts.envs import MC2D
from pts_torchrl.facts.mountain_car import EPISODE_CAP, N_ACTIONS, OBSERVATION_DIMS, MountainCarParams



@functools.cache
def _force_table(params: MountainCarParams, dtype: torch.dtype, device: torch.device) -> Tensor:
    # (action - 1) * force for the actions 0 Left, 1 Neutral, 2 Right
    return torch.tensor([-params.force, 0.0, params.force], dtype=dtype, device=device)


def mountain_car_step(
    state: Tensor, action: Tensor, params: MountainCarParams
) -> tuple[Tensor, Tensor, Tensor]:
    """One step of Mountain Car for a batch of cars; pure and branch-free.

    ``v' = clip(v + 0.001 (a - 1) - 0.0025 cos(3x), -0.07, 0.07)``, ``x' = clip(x + v', -1.2, 0.6)``,
    and ``v' = 0`` if ``x' = -1.2`` and ``v' < 0`` (the velocity update uses the old ``x``).

    Args:
        state: ``[*B, 2]`` positions and velocities ``(x, v)``.
        action: ``[*B]`` int64 in ``{0 Left, 1 Neutral, 2 Right}``; not range-checked here.
        params: the constants.

    Returns:
        ``(next_state [*B, 2], reward [*B] = -1, terminated [*B] bool = x' >= 0.5)``.
    """
    x, v = state[..., 0], state[..., 1]
    force = torch.take(_force_table(params, state.dtype, state.device), action)
    v = torch.clamp(v + (force + _libm.cos(3 * x) * -params.gravity), -params.max_speed, params.max_speed)
    x = torch.clamp(x + v, params.min_position, params.max_position)
    v = torch.where(x <= params.min_position, v.clamp(min=0.0), v)
    return torch.stack((x, v), dim=-1), torch.full_like(x, -1.0), x >= params.goal_position


def mountain_car_start(
    shape: Sequence[int],
    params: MountainCarParams,
    *,
    start: StartMode = "fixed",
    generator: torch.Generator | None = None,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> Tensor:
    """Start states ``[*shape, 2]``: ``(-0.5, 0)`` (``"fixed"``) or ``x ~ U[-0.6, -0.4), v = 0`` (``"uniform"``).

    Random draws are made in float64 from ``generator`` whatever ``dtype``, so a seed gives the same
    starts in float32 and float64.
    """
    if check_start(start) == "fixed":
        x = torch.full(tuple(shape), params.start_position, dtype=dtype, device=device)
    else:
        u = uniform(tuple(shape), generator=generator, device=device)
        low, high = params.uniform_start_low, params.uniform_start_high
        x = (u * (high - low) + low).to(dtype)
    return torch.stack((x, torch.zeros_like(x)), dim=-1)


class MountainCarEnv(BatchedClassicControlEnv):
    """Mountain Car 2D: drive an under-powered car up the right hill (Sutton & Barto 1998, Ex. 8.2).

    ``batch_size`` independent copies in one TorchRL ``EnvBase``; each copy resets on its own.

    Observation, ``"observation"`` ``[*B, 2]``:

    ====  ===========  =====  =====
    idx   observation  min    max
    ====  ===========  =====  =====
    0     position x   -1.2   0.6
    1     velocity v   -0.07  0.07
    ====  ===========  =====  =====

    Actions, ``"action"`` ``[*B]`` int64: 0 accelerate left (-1), 1 neutral (0), 2 accelerate right (+1).

    Dynamics (velocity first, from the old position)::

        v <- clip(v + 0.001 (a - 1) - 0.0025 cos(3 x), -0.07, 0.07)
        x <- clip(x + v, -1.2, 0.6);  v <- 0 if x = -1.2 and v < 0

    Reward: -1 every step.

    Start: ``"fixed"`` (default, Sutton's code) ``(-0.5, 0)``; ``"uniform"`` ``x ~ U[-0.6, -0.4), v = 0``
    (gymnasium).

    Episode end: terminated when ``x >= 0.5``; truncated when ``"step_count"`` reaches
    ``max_episode_steps`` (5000 by default; ``None`` for no cap).

    Args:
        batch_size: number of independent copies (int or shape); ``()`` for one unbatched copy.
        seed: seed of the environment's ``torch.Generator`` (used by ``"uniform"`` starts).
        device: device of every tensor.
        dtype: floating dtype of observations and rewards (``torch.float32`` or ``torch.float64``).
        start: ``"fixed"`` or ``"uniform"``.
        max_episode_steps: episode cap, as a truncation; ``None`` for none.

    Example:
        >>> from pts_torchrl.envs import MountainCarEnv
        >>> env = MountainCarEnv(batch_size=4, seed=0)
        >>> rollout = env.rollout(10, break_when_any_done=False)
        >>> rollout["next", "observation"].shape
        torch.Size([4, 10, 2])
    """

    N_ACTIONS = N_ACTIONS
    OBSERVATION_DIMS = OBSERVATION_DIMS
    EPISODE_CAP = EPISODE_CAP
    START_MODES = ("fixed", "uniform")
    PHYSICS_ID = MC2D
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
        params = MountainCarParams()
        super().__init__(
            params=params,
            n_actions=self.N_ACTIONS,
            obs_low=(params.min_position, -params.max_speed),
            obs_high=(params.max_position, params.max_speed),
            batch_size=batch_size,
            seed=seed,
            device=device,
            dtype=dtype,
            start=start,
            max_episode_steps=max_episode_steps,
        )

    def _physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return mountain_car_step(state, action, self.params)

    def _start_states(self) -> Tensor:
        return mountain_car_start(
            self.batch_size,
            self.params,
            start=self.start,
            generator=self._generator,
            dtype=self.dtype,
            device=self.device,
        )
