"""A Mario run on the fused path: ``FusedAgent.mario`` (:mod:`pts_torchrl.kernels`) driven chunk by chunk."""
from __future__ import annotations

import torch

from pts_torchrl.envs.mario.physics import N_ACTIONS, mario_initial_state
from pts_torchrl.kernels import FusedAgent
from pts_torchrl.modules.mappings import MarioDropEnemies
from pts_torchrl.experiments.agent_spec import AgentSpec
from pts_torchrl.experiments.factories import make_env, make_mapping
from pts_torchrl.experiments.fused_run import ChunkedFusedRun, agent_options


class MarioFusedRun(ChunkedFusedRun):
    """The same run as :class:`~pts_torchrl.experiments.runs.TorchRun` on Mario, computed by the fused kernel.

    The config's ``max_episode_steps`` is the game's time limit (a time-out is a death, a termination);
    there is no trainer cap, as on the torch path (:class:`~pts_torchrl.trainers.mario_task.MarioTask`).
    """

    def __init__(self, agent: AgentSpec) -> None:
        if agent.env.name != "mario" or agent.features.kind != "tabular":
            raise ValueError("MarioFusedRun runs the tabular Mario tasks")
        env = make_env(agent.env, agent.trials, agent.env_seeds, torch.float64)
        source = {}
        if agent.uses_source:
            mapping = make_mapping(agent.mapping, N_ACTIONS)
            if len(mapping.state_maps) != 1 or not isinstance(mapping.state_maps[0], MarioDropEnemies):
                raise ValueError("the fused Mario path needs the mario_drop_enemies mapping")
            source = dict(source_weights=agent.source_weights.numpy(), chi_a=mapping.action_map.numpy(),
                          rho_a=mapping.reuse_actions.numpy(), rho_prob=mapping.reuse_probabilities.numpy())
        self.agent = FusedAgent.mario(
            env.level_tensors, env.params, mario_initial_state(env.level_tensors, env.params, 1),
            agent_options(agent, None), batch=agent.trials, **source)
        self._start(agent)
