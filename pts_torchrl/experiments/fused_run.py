"""A run on the fused path: the numba kernels of :mod:`pts_torchrl.kernels` driven chunk by chunk."""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
import torch

from pts_torchrl.envs.registry import FUSED_KERNELS
from pts_torchrl.kernels import AgentOptions, FusedAgent, SourceSet, make_source_set, make_tiles
from pts_torchrl.modules.mappings import kernel_mapping
from pts_torchrl.experiments.agent_spec import AgentSpec
from pts_torchrl.experiments.several_sources import demonstration_policy, library_draws
from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.experiments.factories import make_env, make_mapping as make_torch_mapping

NP_DTYPES = {"float32": np.float32, "float64": np.float64}


def _tiles(features):
    lows = [r[0] for r in features.ranges]
    highs = [r[1] for r in features.ranges]
    return make_tiles(features.n_tilings, features.tiles_per_dim, lows, highs, features.offsets)


class ChunkedFusedRun:
    """What every fused run shares: the draw chunks, the outputs, ``advance``, results and state.

    Subclasses build ``self.agent`` (with ``allocate``, ``initial_action`` and ``run_chunk``) from the
    :class:`~pts_torchrl.experiments.agent_spec.AgentSpec` and call :meth:`_start` with it.
    """

    def _start(self, agent: AgentSpec) -> None:
        self.state = self.agent.allocate(NP_DTYPES[agent.dtype], initial_value=agent.learner.initial_value,
                                         psi0=1.0 if agent.ppr is None else agent.ppr.psi)
        self.episodes = agent.episodes
        self.steps = np.zeros((agent.trials, self.episodes), np.int32)
        self.returns = np.zeros((agent.trials, self.episodes), np.float64)
        self.draws = DrawStream(agent.seed, agent.trials, agent.chunk_steps, first_trial=agent.first_trial)
        self.agent.initial_action(self.state, self.draws.initial().numpy())
        self.chunk = self.draws.next_chunk().numpy()
        self.finished = False

    @property
    def episodes_done(self) -> int:
        return int(self.state.episodes.sum())

    def _agent_steps(self) -> int:
        return int(self.steps.sum(dtype=np.int64) + self.state.t[self.state.episodes < self.episodes].sum())

    def advance(self, seconds: float, interrupted: Callable[[], bool] | None = None) -> int:
        """Run whole chunks (at least one) for about ``seconds``, until finished, or until ``interrupted()`` is true
        after a chunk; returns the agent-steps taken."""
        deadline, before = time.monotonic() + seconds, self._agent_steps()
        torch_threads = torch.get_num_threads()
        while not self.finished:
            self.finished = self.agent.run_chunk(self.state, self.chunk, self.episodes, self.steps, self.returns)
            # numba's OpenMP layer shares torch's libgomp and sets its thread count: give torch its own back
            torch.set_num_threads(torch_threads)
            if not self.finished:
                self.chunk = self.draws.next_chunk().numpy()
                self.state.cursor[:] = 0
            if time.monotonic() >= deadline or (interrupted is not None and interrupted()):
                break
        return self._agent_steps() - before

    def results(self) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        """Steps ``[B, E]``, returns ``[B, E]`` and the final Q weights ``[B, A, F]`` (the traces' pending updates
        applied: the exact weights)."""
        theta, _ = self.agent.exact_weights(self.state)
        return self.steps.astype(np.int64), self.returns.copy(), torch.from_numpy(theta)

    def state_dict(self) -> dict:
        arrays = {}
        for field in dataclasses.fields(self.state):
            value = getattr(self.state, field.name)
            if isinstance(value, tuple):
                arrays.update({f"{field.name}.{k}": torch.from_numpy(v.copy()) for k, v in value._asdict().items()})
            else:
                arrays[field.name] = torch.from_numpy(np.array(value, copy=True))
        return {"arrays": arrays, "steps": torch.from_numpy(self.steps.copy()),
                "returns": torch.from_numpy(self.returns.copy()), "draws": self.draws.state_dict(),
                "chunk": torch.from_numpy(self.chunk.copy()), "finished": self.finished}

    def load_state_dict(self, state: dict) -> None:
        arrays, values = state["arrays"], {}
        for field in dataclasses.fields(self.state):
            current = getattr(self.state, field.name)
            if isinstance(current, tuple):
                values[field.name] = type(current)(*(arrays[f"{field.name}.{k}"].numpy().copy() for k in current._fields))
            else:
                values[field.name] = arrays[field.name].numpy().copy()
        self.state = type(self.state)(**values)
        self.steps, self.returns = state["steps"].numpy().copy(), state["returns"].numpy().copy()
        self.draws.load_state_dict(state["draws"])
        self.chunk, self.finished = state["chunk"].numpy().copy(), state["finished"]


def agent_options(agent: AgentSpec, cap: int | None) -> AgentOptions:
    """The fused engines' options record of the agent description (``cap``: the trainer's episode cap, ``None``
    for the env's own)."""
    learner = agent.learner
    return AgentOptions(
        learner.kind, alpha=learner.alpha, gamma=learner.gamma, lmbda=learner.lmbda, epsilon=learner.epsilon,
        trace_threshold=learner.trace_threshold, traces=learner.traces, shaping=agent.shaping, beta=agent.beta,
        potential_scale=agent.potential_scale, corrected_selection=agent.corrected_selection,
        ppr_decay=None if agent.ppr is None else agent.ppr.decay, episode_end=agent.episode_end, cap=cap)


def fused_sources(agent: AgentSpec, n_actions: int) -> SourceSet:
    """The fused engine's record of several sources (``combine.rule: mean``; task, random and demonstrations
    entries): each entry's weights or demonstrated frequency, its mapping's tables, PPR's library and its draws."""
    if len(agent.sources.entries) > 1 and agent.combine.rule != "mean":
        raise ValueError(f"combine.rule {agent.combine.rule!r} needs engine.backend=torch; the fused engine runs "
                         "'mean'")
    n_dims = len(agent.source_features.ranges)
    weights, frequency, mappings = [], [], []
    for entry, w in zip(agent.sources.entries, agent.sources.weights):
        if entry.kind == "demonstrations":
            table = demonstration_policy(agent, entry.path).frequency.T.numpy()
            w = np.broadcast_to(table, (agent.trials, *table.shape))
        elif w is None:
            raise ValueError(f"{entry.kind} sources need engine.backend=torch")
        else:
            w = w.numpy()
        weights.append(w)
        frequency.append(entry.kind == "demonstrations")
        mappings.append(kernel_mapping(make_torch_mapping(entry.mapping or agent.mapping, n_actions), n_dims))
    return make_source_set(weights, frequency, _tiles(agent.source_features), mappings, agent.combine.library,
                           agent.combine.tau_step, library_draws(agent).numpy())


class FusedRun(ChunkedFusedRun):
    """The same run as :class:`~pts_torchrl.experiments.runs.TorchRun`, computed by the fused kernels."""

    def __init__(self, agent: AgentSpec) -> None:
        if agent.env.name not in FUSED_KERNELS or agent.features.kind != "tile_coding":
            raise ValueError(f"the fused engine runs tile-coded {sorted(FUSED_KERNELS)}; use engine.backend=torch "
                             f"for {agent.env.name}")
        if agent.env.start != "fixed":
            raise ValueError("the fused engine runs fixed starts only; use engine.backend=torch for start: uniform")
        env = make_env(agent.env, agent.trials, agent.env_seeds, torch.float64)
        source = {}
        if agent.sources is not None:
            source = dict(sources=fused_sources(agent, env.n_actions))
        elif agent.uses_source:
            n_dims = len(agent.source_features.ranges)
            mapping = kernel_mapping(make_torch_mapping(agent.mapping, env.n_actions), n_dims)
            source = dict(source_weights=np.ascontiguousarray(agent.source_weights.numpy()),
                          source_tiles=_tiles(agent.source_features), mapping=mapping)
        self.agent = FusedAgent.create(FUSED_KERNELS[agent.env.name], _tiles(agent.features),
                                       agent_options(agent, agent.env.max_episode_steps), batch=agent.trials,
                                       params=env.params, start=env.start_states().numpy(), **source)
        self._start(agent)
