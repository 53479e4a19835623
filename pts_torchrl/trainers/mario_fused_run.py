"""A Mario run on the fused path: :class:`~pts_torchrl.kernels.mario_agent.MarioFusedAgent` driven chunk by chunk."""
from __future__ import annotations

import torch

from pts_torchrl.kernels.mario_agent import MarioFusedAgent
from pts_torchrl.trainers.factories import make_env, make_mapping
from pts_torchrl.trainers.fused_run import NP_DTYPES, ChunkedFusedRun
from pts_torchrl.trainers.runs import RunSetup


class MarioFusedRun(ChunkedFusedRun):
    """The same run as :class:`~pts_torchrl.trainers.runs.TorchRun` on Mario, computed by the fused kernel.

    The config's ``max_episode_steps`` is the game's time limit (a time-out is a death, a termination);
    there is no trainer cap, as on the torch path (:class:`~pts_torchrl.trainers.mario_task.MarioTask`).
    """

    def __init__(self, setup: RunSetup) -> None:
        cfg, task, learner = setup.cfg, setup.task, setup.learner
        if task.env.name != "mario" or task.features.kind != "tabular":
            raise ValueError("MarioFusedRun runs the tabular Mario tasks")
        batch = cfg.trials
        env = make_env(task.env, batch, setup.env_seeds, torch.float64)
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
        self._start(setup, self.agent.allocate(NP_DTYPES[cfg.engine.dtype], q0=learner.initial_value,
                                               psi0=cfg.transfer.ppr.psi if setup.uses_ppr else 1.0))
