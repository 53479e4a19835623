"""A Mario run on the fused path: :class:`~pts_torchrl.kernels.mario_agent.MarioFusedAgent` driven chunk by chunk."""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

from pts_torchrl.kernels.agent import Traces
from pts_torchrl.kernels.mario_agent import MarioArrays, MarioFusedAgent, MarioFusedState
from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.trainers.factories import make_env, make_mapping
from pts_torchrl.trainers.runs import RunSetup

NP_DTYPES = {"float32": np.float32, "float64": np.float64}


class MarioFusedRun:
    """The same run as :class:`~pts_torchrl.trainers.runs.TorchRun` on Mario, computed by the fused kernel.

    The config's ``max_episode_steps`` is the game's time limit (a time-out is a death, a termination);
    there is no trainer cap, as on the torch path (:class:`~pts_torchrl.trainers.mario_task.MarioTask`).
    """

    def __init__(self, setup: RunSetup) -> None:
        cfg, task, learner = setup.cfg, setup.task, setup.learner
        if task.env.name != "mario" or task.features.kind != "tabular":
            raise ValueError("MarioFusedRun runs the tabular Mario tasks")
        batch = cfg.trials
        env = make_env(task.env, batch, setup.spec.seed + 1, torch.float64)
        kwargs: dict = {}
        if setup.uses_pts or setup.uses_ppr:
            mapping = make_mapping(cfg.transfer.mapping, 12)
            if len(mapping.state_maps) != 1 or not getattr(mapping.state_maps[0], "mario_source_state", False):
                raise ValueError("the fused Mario path needs the mario_drop_enemies mapping")
            kwargs.update(source_weights=setup.source_weights.numpy(), chi_a=mapping.action_map.numpy(),
                          rho_a=mapping.reuse_actions.numpy(), rho_prob=mapping.reuse_probabilities.numpy())
        shaping = "none"
        if setup.uses_pts:
            shaping = "static" if cfg.transfer.pts.static else "dynamic"
            kwargs.update(beta=cfg.transfer.pts.beta, corrected=cfg.transfer.pts.corrected_selection)
        if setup.uses_ppr:
            kwargs.update(ppr_decay=cfg.transfer.ppr.decay)
        self.agent = MarioFusedAgent.create(
            env.level_tensors, env.params, batch=batch, algorithm=learner.kind, alpha=learner.alpha,
            gamma=learner.gamma, lam=learner.lmbda, epsilon=learner.epsilon, threshold=learner.trace_threshold,
            shaping=shaping, **kwargs)
        self.state = self.agent.allocate(NP_DTYPES[cfg.engine.dtype], q0=learner.initial_value,
                                         psi0=cfg.transfer.ppr.psi if setup.uses_ppr else 1.0)
        self.episodes = setup.spec.episodes
        self.steps = np.zeros((batch, self.episodes), np.int32)
        self.returns = np.zeros((batch, self.episodes), np.float64)
        self.draws = DrawStream(setup.spec.seed, batch, cfg.engine.chunk_steps)
        self.agent.initial_action(self.state, self.draws.initial().numpy())
        self.chunk = self.draws.next_chunk().numpy()
        self.finished = False

    @property
    def episodes_done(self) -> int:
        return int(self.state.episodes.sum())

    def _agent_steps(self) -> int:
        return int(self.steps.sum(dtype=np.int64) + self.state.t[self.state.episodes < self.episodes].sum())

    def advance(self, seconds: float) -> int:
        """Run whole chunks (at least one) for about ``seconds``, or until finished; returns the agent-steps taken."""
        deadline, before = time.monotonic() + seconds, self._agent_steps()
        torch_threads = torch.get_num_threads()
        while not self.finished:
            self.finished = self.agent.run_chunk(self.state, self.chunk, self.episodes, self.steps, self.returns)
            # numba's OpenMP layer shares torch's libgomp and sets its thread count: give torch its own back
            torch.set_num_threads(torch_threads)
            if not self.finished:
                self.chunk = self.draws.next_chunk().numpy()
                self.state.cursor[:] = 0
            if time.monotonic() >= deadline:
                break
        return self._agent_steps() - before

    def results(self) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        return self.steps.astype(np.int64), self.returns.copy(), torch.from_numpy(self.state.theta.copy())

    def state_dict(self) -> dict:
        arrays = {}
        for field in dataclasses.fields(MarioFusedState):
            value = getattr(self.state, field.name)
            if isinstance(value, tuple):
                arrays.update({f"{field.name}.{k}": torch.from_numpy(v.copy()) for k, v in value._asdict().items()})
            else:
                arrays[field.name] = torch.from_numpy(np.array(value, copy=True))
        return {"arrays": arrays, "steps": torch.from_numpy(self.steps.copy()),
                "returns": torch.from_numpy(self.returns.copy()), "draws": self.draws.state_dict(),
                "chunk": torch.from_numpy(self.chunk.copy()), "finished": self.finished}

    def load_state_dict(self, state: dict) -> None:
        arrays = state["arrays"]
        values = {}
        for field in dataclasses.fields(MarioFusedState):
            kind = {"game": MarioArrays, "traces": Traces, "phi_traces": Traces}.get(field.name)
            if kind is not None:
                values[field.name] = kind(*(arrays[f"{field.name}.{k}"].numpy().copy() for k in kind._fields))
            else:
                values[field.name] = arrays[field.name].numpy().copy()
        self.state = MarioFusedState(**values)
        self.steps, self.returns = state["steps"].numpy().copy(), state["returns"].numpy().copy()
        self.draws.load_state_dict(state["draws"])
        self.chunk, self.finished = state["chunk"].numpy().copy(), state["finished"]
