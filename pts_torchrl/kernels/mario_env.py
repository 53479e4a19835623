"""Mario as an env kernel (:mod:`pts_torchrl.kernels.env_kernel`): the game tick + the 7072-state abstraction.

Each copy's game state is one row of :class:`~pts_torchrl.kernels.mario_game.MarioArrays`, stepped in place by
the compiled tick (:mod:`pts_torchrl.kernels.mario_tick`, equal to the torch step); its feature is the single
tabular index :func:`~pts_torchrl.kernels.mario_game.state_index`, which a source policy reads too. Episodes
end by the game (win, death, a time-out after ``time_limit`` ticks counted as a death); ``cap`` is an extra
trainer cap, :data:`NO_CAP` by default.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pts_torchrl.facts.mario import N_ACTIONS, N_ENEMY_CELLS, N_STATES, NONE_CELL, MarioParams
from pts_torchrl.kernels import env_kernel
from pts_torchrl.kernels._dispatch import implements
from pts_torchrl.kernels.sources import TabularSource
from pts_torchrl.kernels.mario_game import (
    MarioArrays, MarioLevelArrays, TickScratch, _index_of, _reset, _row, _tick, level_arrays, mario_arrays,
    tick_scratch,
)

NO_CAP = np.iinfo(np.int64).max


class MarioEnv(NamedTuple):
    """The env kernel record of B Mario copies on one level."""

    level: MarioLevelArrays
    game: MarioArrays  # B copies (mutated)
    initial: MarioArrays  # one row: the level's start
    cap: int  # trainer cap (truncation); NO_CAP for the game's own time limit


class MarioTrial(NamedTuple):
    row: MarioArrays  # one-row views of the trial's copy
    action: np.ndarray  # [1] int64, the tick's action buffer
    reward: np.ndarray  # [1] float32
    terminated: np.ndarray  # [1] bool
    scratch: TickScratch


@implements(env_kernel.open_trial, MarioEnv)
def _open_trial(env, b):
    return MarioTrial(_row(env.game, b), np.empty(1, np.int64), np.empty(1, np.float32), np.empty(1, np.bool_),
                      tick_scratch(env.game.x.shape[1]))


@implements(env_kernel.n_active, MarioEnv)
def _n_active(env):
    return 1


@implements(env_kernel.features, MarioEnv)
def _features(env, trial, x):
    x[0] = _index_of(trial.row, env.level.ic[3])


@implements(env_kernel.step, MarioEnv)
def _step(env, trial, a):
    trial.action[0] = a
    _tick(env.level, trial.row, trial.action, trial.reward, trial.terminated, trial.scratch)
    return trial.reward[0], trial.terminated[0]


@implements(env_kernel.reset, MarioEnv)
def _reset_copy(env, trial, b):
    _reset(trial.row, env.initial)


@implements(env_kernel.observation_size, MarioEnv)
def _observation_size(env):
    return 1


@implements(env_kernel.observation, MarioEnv)
def _observation(env, trial, x, out):
    out[0] = x[0]
    return out


@implements(env_kernel.previous_observation, MarioEnv)
def _previous_observation(env, trial, x, out):
    out[0] = x[0]
    return out


def source_state_map() -> np.ndarray:
    """chi_S of the Mario transfer as a table over the 7072 states: the enemy part of an index set to "none"
    (``s - s % 442 + 441``, :func:`~pts_torchrl.envs.mario.mario_source_state`)."""
    s = np.arange(N_STATES, dtype=np.int64)
    return s - s % N_ENEMY_CELLS + NONE_CELL


@dataclass(frozen=True)
class MarioGame:
    """The fixed half of the Mario env kernel: the level, its start and the cap."""

    level: MarioLevelArrays
    initial: MarioArrays
    batch: int
    cap: int

    n_actions = N_ACTIONS
    n_features = N_STATES
    n_active = 1

    @classmethod
    def create(cls, level, params: MarioParams, initial_state, batch: int, cap: int | None = None) -> MarioGame:
        """``batch`` copies of ``level`` (``level_tensors``) starting at ``initial_state`` (one copy's
        :class:`~pts_torchrl.envs.mario.physics.MarioState`); ``cap`` an extra trainer cap."""
        return cls(level_arrays(level, params), mario_arrays(initial_state), int(batch),
                   NO_CAP if cap is None else int(cap))

    def initial_state(self) -> MarioArrays:
        return MarioArrays(*(np.ascontiguousarray(np.repeat(v, self.batch, axis=0)) for v in self.initial))

    def kernel(self, game: MarioArrays) -> MarioEnv:
        return MarioEnv(self.level, game, self.initial, self.cap)

    def check_state(self, game: MarioArrays) -> None:
        for name, value, first in zip(MarioArrays._fields, game, self.initial):
            if value.shape != (self.batch, *first.shape[1:]) or value.dtype != first.dtype \
                    or not value.flags.c_contiguous:
                raise ValueError(f"state.{name} must be C-contiguous {first.dtype} {(self.batch, *first.shape[1:])}")


def mario_source(uses_source: bool, batch: int, weights: np.ndarray | None, chi_a: np.ndarray | None = None,
                 rho_a: np.ndarray | None = None, rho_prob: np.ndarray | None = None) -> TabularSource:
    """The source record of the Mario transfer: ``weights`` ``[B, A_src, 7072]`` greedy at
    :func:`source_state_map`'s chi_S, with ``chi_a`` / ``rho_a`` / ``rho_prob`` (default identity)."""
    if uses_source:
        if weights is None:
            raise ValueError("PTS and PPR need source_weights")
        if weights.shape[0] != batch or weights.shape[2] != N_STATES:
            raise ValueError(f"source_weights must be [B={batch}, A_src, {N_STATES}], got {weights.shape}")
        weights = np.ascontiguousarray(weights)
    else:
        weights = np.zeros((batch, N_ACTIONS, 1))
    n_src = weights.shape[1]
    chi_a = np.arange(N_ACTIONS) if chi_a is None else np.asarray(chi_a)
    rho_a = np.arange(n_src)[:, None] if rho_a is None else np.asarray(rho_a)
    rho_prob = np.ones(rho_a.shape) if rho_prob is None else np.asarray(rho_prob, dtype=np.float64)
    rho_cum = np.cumsum(rho_prob, axis=1)
    rho_cum[:, -1] = 1.0
    if chi_a.shape != (N_ACTIONS,) or rho_a.shape[0] != n_src:
        raise ValueError("chi_a must map the 12 target actions, rho_a every source action")
    state_map = source_state_map() if uses_source else np.zeros(N_STATES, np.int64)
    return TabularSource(weights, state_map, np.ones(1), np.ascontiguousarray(chi_a, dtype=np.int64),
                         np.ascontiguousarray(rho_a, dtype=np.int64), np.ascontiguousarray(rho_cum))
