"""Mario as a :class:`~pts_torchrl.trainers.task.Task`: the pure game step and the 7072-state view."""
from __future__ import annotations

from typing import Literal

import torch

from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mario.abstraction import N_STATES, mario_state_index
from pts_torchrl.envs.mario.physics import (
    N_ACTIONS, MarioState, mario_initial_state, mario_observe, mario_reset, mario_step,
)
from pts_torchrl.envs.mario.physics_numba import mario_step_inplace


def mario_state_indices(state: MarioState, params) -> torch.Tensor:
    """The learner's tabular state (Brys et al. 2015 section 4.3) of every copy, int64 ``[B]``."""
    obs = mario_observe(state, params)
    return mario_state_index(obs["can_jump"], obs["on_ground"], obs["facing_right"], obs["can_shoot"],
                             obs["enemy_offset"])


class MarioTask:
    """B copies of a :class:`~pts_torchrl.envs.mario.MarioEnv` level for the online loop.

    ``state`` is a :class:`~pts_torchrl.envs.mario.physics.MarioState`; the features are the tabular
    index ``[B, 1]`` of :func:`~pts_torchrl.envs.mario.abstraction.mario_state_index` (one active
    feature of 7072), and the observation the transfer modules read is that same index ``[B, 1]``
    int64 (the Mario chi_S maps it with ``mario_source_state``).

    Episode ends come from the game alone: a win, a death, or the time-out after the env's
    ``time_limit`` ticks, which counts as a death and is a termination (SPEC section 2). So
    ``max_episode_steps`` is ``None`` (the trainer never truncates); the config's
    ``max_episode_steps`` sets the game's ``time_limit``.

    ``backend``: ``"torch"`` steps with the pure :func:`~pts_torchrl.envs.mario.physics.mario_step`,
    ``"numba"`` with the equal compiled kernel (on a copy of the state, so a state is never changed
    after it is returned); ``None`` takes the env's backend (numba on CPU).

    Example:
        >>> import torch
        >>> from pts_torchrl.envs.mario import MarioEnv
        >>> task = MarioTask(MarioEnv(batch_size=2, enemies=False, level_length=40))
        >>> state = task.initial()
        >>> next_state, reward, terminated = task.step(state, torch.tensor([2, 5]))
        >>> task.features(next_state).shape, reward.tolist(), terminated.tolist()
        (torch.Size([2, 1]), [-1.0, -1.0], [False, False])
    """

    n_actions = N_ACTIONS
    max_episode_steps = None
    #: TorchRun steps this task with one torch thread: its per-step tensors are ``[B, <= 12]``, and
    #: intra-op threads only add synchronisation (42 ms against 4.5 ms per step at B = 2 on a loaded
    #: 2-core machine, almost all of it in ``max`` over 12 actions).
    single_threaded = True

    def __init__(self, env: MarioEnv, encoder=None, backend: Literal["torch", "numba"] | None = None) -> None:
        if len(env.batch_size) != 1:
            raise ValueError(f"the online loop needs a 1-d batch of copies, got batch_size {tuple(env.batch_size)}")
        if encoder is not None and getattr(encoder, "n_features", N_STATES) != N_STATES:
            raise ValueError(f"Mario's tabular state has {N_STATES} values, the encoder {encoder.n_features}")
        backend = env.backend if backend is None else backend
        if backend not in ("torch", "numba"):
            raise ValueError(f"backend must be 'torch' or 'numba', got {backend!r}")
        self.env, self.backend = env, backend
        self.level, self.params = env.level_tensors, env.params
        self.batch = env.batch_size[0]
        self._initial = mario_initial_state(self.level, self.params, self.batch)
        self._last: tuple[MarioState | None, torch.Tensor | None] = (None, None)

    def initial(self) -> MarioState:
        return MarioState(*(t.clone() for t in self._initial))

    def reset(self, state: MarioState, mask: torch.Tensor) -> MarioState:
        return mario_reset(state, self._initial, mask)

    def step(self, state: MarioState, action: torch.Tensor) -> tuple[MarioState, torch.Tensor, torch.Tensor]:
        if self.backend == "torch":
            return mario_step(self.level, state, action, self.params)
        new = MarioState(*(t.clone() for t in state))
        reward, terminated = mario_step_inplace(self.level, new, action.contiguous(), self.params)
        return new, reward, terminated

    def state_index(self, state: MarioState) -> torch.Tensor:
        """The tabular state ``[B]`` (cached for the last state asked; states are never mutated)."""
        last, index = self._last
        if last is not state:
            index = mario_state_indices(state, self.params)
            self._last = (state, index)
        return index

    def features(self, state: MarioState) -> torch.Tensor:
        return self.state_index(state)[:, None]

    def observation(self, state: MarioState) -> torch.Tensor:
        return self.state_index(state)[:, None]
