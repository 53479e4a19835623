"""Classic control as an env kernel (:mod:`pts_torchrl.kernels.env_kernel`): compiled physics + tile coding.

Mountain Car 2D and 3D and Cart Pole (SPEC section 2; :mod:`pts_torchrl.kernels.physics`), each copy's state
a float64 vector stepped in place, its features the tile coder's ``n_tilings`` indices
(:mod:`pts_torchrl.kernels.tiles`); a source policy and a state potential read the state vector.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from pts_torchrl.facts.mappings import Mapping, identity_tables
from pts_torchrl.facts.envs import CART_POLE, EPISODE_CAP, MC2D, MC3D, N_ACTIONS, STATE_DIM
from pts_torchrl.facts.mountain_car import MountainCarParams
from pts_torchrl.facts.mountain_car_3d import MountainCar3DParams
from pts_torchrl.kernels import env_kernel
from pts_torchrl.kernels._dispatch import implements
from pts_torchrl.kernels.buffers import expect
from pts_torchrl.kernels.physics import env_params, env_step
from pts_torchrl.kernels.sources import TiledSource
from pts_torchrl.kernels.tiles import TileParams, make_tiles, tile_features

EnvName = Literal["mc2d", "mc3d", "cart_pole"]
ENV_IDS = {"mc2d": MC2D, "mc3d": MC3D, "cart_pole": CART_POLE}


class ClassicEnv(NamedTuple):
    """The env kernel record of B classic-control copies."""

    kind: int  # MC2D | MC3D | CART_POLE
    cap: int  # episode cap (truncation)
    params: np.ndarray  # physics.env_params(kind)
    start: np.ndarray  # [B, d] float64 start state of every copy
    state: np.ndarray  # [B, d] float64 current state of every copy (mutated)
    tiles: TileParams


class ClassicTrial(NamedTuple):
    state: np.ndarray  # [d] view of the trial's row of ``ClassicEnv.state``
    previous: np.ndarray  # [d] the state before the last step


@implements(env_kernel.open_trial, ClassicEnv)
def _open_trial(env, b):
    return ClassicTrial(env.state[b], np.empty(env.state.shape[1]))


@implements(env_kernel.n_active, ClassicEnv)
def _n_active(env):
    return env.tiles.n_tilings


@implements(env_kernel.features, ClassicEnv)
def _features(env, trial, x):
    tile_features(env.tiles, trial.state, x)


@implements(env_kernel.step, ClassicEnv)
def _step(env, trial, a):
    for j in range(trial.state.shape[0]):  # element by element: the loop runs without reference counting
        trial.previous[j] = trial.state[j]
    return env_step(env.kind, trial.state, a, env.params)


@implements(env_kernel.reset, ClassicEnv)
def _reset(env, trial, b):
    for j in range(trial.state.shape[0]):
        trial.state[j] = env.start[b, j]


@implements(env_kernel.observation_size, ClassicEnv)
def _observation_size(env):
    return env.state.shape[1]


@implements(env_kernel.observation, ClassicEnv)
def _observation(env, trial, x, out):
    for j in range(out.shape[0]):
        out[j] = trial.state[j]
    return out


@implements(env_kernel.previous_observation, ClassicEnv)
def _previous_observation(env, trial, x, out):
    for j in range(out.shape[0]):
        out[j] = trial.previous[j]
    return out


def start_states(env: EnvName, batch: int, offsets: np.ndarray | None = None) -> np.ndarray:
    """Start state of every copy, ``[B, d]`` float64 (SPEC section 2).

    MC2D ``(-0.5, 0)``; Cart Pole zeros; MC3D ``x = -pi/6 + offsets[:, 0]``, ``y = -pi/6 + offsets[:, 1]``,
    velocities 0, with ``offsets`` ``[B]`` (one offset for both axes) or ``[B, 2]`` (default 0).
    """
    eid = ENV_IDS[env]
    s = np.zeros((batch, STATE_DIM[eid]))
    if eid == MC2D:
        s[:, 0] = MountainCarParams().start_position
    elif eid == MC3D:
        off = np.zeros((batch, 2)) if offsets is None else np.asarray(offsets, dtype=np.float64)
        off = np.broadcast_to(off.reshape(batch, -1), (batch, 2))
        s[:, 0] = MountainCar3DParams().start_position + off[:, 0]
        s[:, 2] = MountainCar3DParams().start_position + off[:, 1]
    return s


@dataclass(frozen=True)
class ClassicControl:
    """The fixed half of a classic-control env kernel: what :class:`~pts_torchrl.kernels.fused.FusedAgent` needs to
    allocate, check and pass the copies' states."""

    kind: int
    cap: int
    params: np.ndarray
    start: np.ndarray
    tiles: TileParams

    @classmethod
    def create(cls, env: EnvName, tiles: TileParams, batch: int, cap: int | None = None, params=None,
               start: np.ndarray | None = None) -> ClassicControl:
        """``env`` with ``tiles`` for ``batch`` copies: ``params`` its ``*Params`` (default: the defaults),
        ``start`` (default :func:`start_states`), ``cap`` (default the env's ``EPISODE_CAP``)."""
        eid = ENV_IDS[env]
        if tiles.dim != STATE_DIM[eid]:
            raise ValueError(f"{env} has {STATE_DIM[eid]} state dimensions, the tile coder {tiles.dim}")
        start = start_states(env, batch) if start is None else np.ascontiguousarray(start, dtype=np.float64)
        if start.shape != (batch, STATE_DIM[eid]):
            raise ValueError(f"start must have shape {(batch, STATE_DIM[eid])}, got {start.shape}")
        return cls(eid, int(EPISODE_CAP[eid] if cap is None else cap), env_params(eid, params), start, tiles)

    @property
    def batch(self) -> int:
        return self.start.shape[0]

    @property
    def n_actions(self) -> int:
        return N_ACTIONS[self.kind]

    @property
    def n_features(self) -> int:
        return self.tiles.n_features

    @property
    def n_active(self) -> int:
        return self.tiles.n_tilings

    def initial_state(self) -> np.ndarray:
        return self.start.copy()

    def kernel(self, state: np.ndarray) -> ClassicEnv:
        return ClassicEnv(self.kind, self.cap, self.params, self.start, state, self.tiles)

    def check_state(self, state: np.ndarray) -> None:
        """Shape, dtype and finiteness (a NaN state's tile index would be ``INT64_MIN``)."""
        expect("state", state, (self.batch, STATE_DIM[self.kind]), np.float64)
        bad = ~np.isfinite(state).all(axis=1)
        if bad.any():
            raise ValueError(f"fused state: state must be finite; trials {np.flatnonzero(bad)[:8].tolist()} are not")


def tiled_source(uses_source: bool, n_actions: int, batch: int, weights: np.ndarray | None,
                 tiles: TileParams | None, mapping: Mapping | None) -> TiledSource:
    """The source record of a classic-control agent: ``weights`` ``[B, A_src, F_src]`` on ``tiles`` through
    ``mapping``'s tables; without a source (``uses_source`` false) a one-feature stand-in the loop never reads."""
    if uses_source:
        if weights is None or tiles is None or mapping is None:
            raise ValueError("PTS and PPR need source_weights, source_tiles and mapping")
        if weights.shape[0] != batch or weights.shape[2] != tiles.n_features:
            raise ValueError(f"source_weights must be [B, A_src, {tiles.n_features}]")
        return TiledSource(weights, tiles, *mapping)
    m = identity_tables(n_actions, 1)
    return TiledSource(np.zeros((batch, 1, 1)), make_tiles(1, 1, [0.0], [1.0]), m.chi_dims, m.chi_cum,
                       np.zeros(n_actions, np.int64), m.rho_a[:1], m.rho_cum[:1])
