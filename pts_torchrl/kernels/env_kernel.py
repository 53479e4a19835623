"""The env kernel protocol: what the one fused loop (:mod:`pts_torchrl.kernels.agent`) asks of an env.

An env kernel is a NamedTuple record of numba-passable fields: the env's constants, the B copies' state
arrays (mutated in place) and ``cap``, the step count that truncates an episode (the one place truncation is
decided on the fused engine: ``done = terminated or t >= cap``). Its module registers, with
:func:`~pts_torchrl.kernels._dispatch.implements`, one plain function per protocol function below; the loop
calls the protocol functions and numba compiles it per record type. Implementations:
:mod:`pts_torchrl.kernels.classic_env` (Mountain Car 2D/3D, Cart Pole: physics + tile coding) and
:mod:`pts_torchrl.kernels.mario_env` (the game tick + the 7072-state abstraction).
"""
from __future__ import annotations

from pts_torchrl.kernels._dispatch import protocol


@protocol
def open_trial(env, b):
    """Trial ``b``'s working set: views of its state in ``env``'s arrays and its scratch, made once per chunk."""


@protocol
def n_active(env):
    """The number of active features of a state (a tile coder's tilings; 1 for a tabular index)."""


@protocol
def features(env, trial, x):
    """Write the active features of the trial's current state into ``x`` ``[n_active]`` int64."""


@protocol
def step(env, trial, a):
    """Advance the current state in place by action ``a``; returns ``(reward, terminated)``. Keeps what
    :func:`previous_observation` needs."""


@protocol
def reset(env, trial, b):
    """Set the trial's current state to copy ``b``'s start."""


@protocol
def observation_size(env):
    """The length of an :func:`observation` (the state dimension; 1 for a tabular index)."""


@protocol
def observation(env, trial, x, out):
    """Write what a source policy and a state potential read of the current state (given its features ``x``) into
    ``out`` float64 and return ``out``: the state vector, or the tabular index. Written into a buffer the loop owns,
    so the loop (compiled without reference counting) returns only its own arguments."""


@protocol
def previous_observation(env, trial, x, out):
    """:func:`observation` of the state before the last :func:`step`, given that state's features ``x``."""

