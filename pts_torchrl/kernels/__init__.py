"""The compiled code (numba), a leaf above :mod:`pts_torchrl.facts`, and its one facade.

Everything outside this package reaches compiled code through the names below, never through a submodule
(pyproject.toml's import-linter contracts check both: this package imports only ``facts``, and no other package
imports its submodules). A plain Python facade and not ``torch.library`` custom operators: the kernels take and
write numpy views of the tensors' memory in place, run over a batch's rows or a whole chunk of a trial, and
return status codes; custom operators would add a dispatcher call and schema per step for no device they could
serve (numba is CPU-only), and the GPU path is torch operations anyway.

- The fused engine: :class:`FusedAgent` / :class:`FusedState`, one loop for every env (``FusedAgent.create`` for
  classic control, ``FusedAgent.mario`` for Mario), built from an :class:`AgentOptions` record,
  :func:`allocate_traces`, :func:`start_states`, the tile coder's :class:`TileParams` / :func:`make_tiles`,
  several sources as one :class:`SourceSet` (:func:`make_source_set`).
- The torch path's compiled rows (``backend="auto"``, :mod:`pts_torchrl.kernels.backends`): :func:`tile_rows`,
  :func:`epsilon_greedy_rows`, :func:`env_rows` with :func:`env_params`, the lazily applied traces' step
  functions (:func:`start_step`, :func:`finish_step`, :func:`read_values`, :func:`read_value`,
  :func:`materialize_kernel` over :class:`TraceArrays`), and Mario's tick (:func:`mario_tick_kernel`).
- The learner's draws (``trainers/draws.py``): torch's MT19937 streams drawn by compiled code (:func:`seed_states`,
  :func:`fill_uniform_rows`, :func:`states_from_torch_bytes`, :func:`torch_bytes_from_states`).
"""
from __future__ import annotations

from pts_torchrl.facts.agent_options import AgentOptions
from pts_torchrl.facts.mappings import Mapping
from pts_torchrl.kernels.backends import Backend, check_backend, runs_compiled
from pts_torchrl.kernels.buffers import allocate_traces
from pts_torchrl.kernels.classic_env import start_states
from pts_torchrl.kernels.fused import FusedAgent, FusedState
from pts_torchrl.kernels.mario_tick import tick_constants as mario_tick_constants
from pts_torchrl.kernels.mario_tick import tick_kernel as mario_tick_kernel
from pts_torchrl.kernels.module_rows import env_rows, epsilon_greedy_rows, tile_rows
from pts_torchrl.kernels.physics import env_params
from pts_torchrl.kernels.source_set import SourceSet, make_source_set
from pts_torchrl.kernels.tiles import TileParams, make_tiles, tile_offsets
from pts_torchrl.kernels.trace_steps import DUPLICATE as TRACE_DUPLICATE
from pts_torchrl.kernels.trace_steps import OUT_OF_RANGE as TRACE_OUT_OF_RANGE
from pts_torchrl.kernels.trace_steps import finish_step, read_value, read_values, start_step
from pts_torchrl.kernels.torch_draws import (
    fill_uniform_rows, seed_states, states_from_torch_bytes, torch_bytes_from_states,
)
from pts_torchrl.kernels.traces import LazyTraces as TraceArrays
from pts_torchrl.kernels.traces import materialize_kernel

__all__ = [
    "AgentOptions", "Backend", "FusedAgent", "FusedState", "Mapping", "SourceSet", "TRACE_DUPLICATE",
    "TRACE_OUT_OF_RANGE", "TileParams", "TraceArrays", "allocate_traces", "check_backend", "env_params", "env_rows",
    "epsilon_greedy_rows", "fill_uniform_rows", "finish_step", "make_tiles", "mario_tick_constants",
    "mario_tick_kernel", "materialize_kernel", "read_value", "read_values", "runs_compiled", "seed_states",
    "make_source_set", "start_states", "start_step", "states_from_torch_bytes", "tile_offsets", "tile_rows",
    "torch_bytes_from_states",
]
