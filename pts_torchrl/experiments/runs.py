"""One run: B trials of one phase and method, on the torch path or the fused path, from the config."""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch

from pts_torchrl.learners.td_lambda import TDLambda
from pts_torchrl.modules import EpsilonGreedy, LinearQ, PolicyReuse, PolicyTransferShaping, StatePotentialShaping
from pts_torchrl.modules.shaping import cart_pole_angle_potential
from pts_torchrl.experiments.agent_spec import AgentSpec
from pts_torchrl.experiments.factories import DTYPES, make_encoder, make_env, make_mapping, make_source_policy, make_task
from pts_torchrl.experiments.several_sources import several_source_agent
from pts_torchrl.trainers.online import OnlineTrainer


class TorchRun:
    """A run on the torch path: :class:`~pts_torchrl.trainers.OnlineTrainer` over TensorDict modules, translated
    from the run's :class:`~pts_torchrl.experiments.agent_spec.AgentSpec`."""

    def __init__(self, agent: AgentSpec) -> None:
        learner_cfg, batch, dtype = agent.learner, agent.trials, DTYPES[agent.dtype]
        device = torch.device(agent.device)
        env = make_env(agent.env, batch, agent.env_seeds, dtype, device)
        encoder = make_encoder(agent.features, device)
        self.env = env
        task = make_task(env, encoder)
        n_active = agent.features.n_active

        def new_learner():
            q = LinearQ(batch, task.n_actions, encoder.n_features, n_active, learner_cfg.initial_value, dtype=dtype,
                        device=device)
            return q, TDLambda(q, learner_cfg.kind, learner_cfg.alpha, learner_cfg.gamma, learner_cfg.lmbda,
                               learner_cfg.trace_threshold, agent.episode_end, learner_cfg.traces)

        def new_pts(source, mapping):
            return PolicyTransferShaping(source, mapping, batch, encoder.n_features, n_active, agent.beta,
                                         learner_cfg.gamma, learner_cfg.lmbda, learner_cfg.trace_threshold,
                                         agent.shaping == "static", dtype=dtype, device=device,
                                         episode_end=agent.episode_end, traces=learner_cfg.traces)

        q, learner = new_learner()
        behaviour, shaping = EpsilonGreedy(learner_cfg.epsilon, device=device), None
        if agent.shaping == "state":
            shaping = StatePotentialShaping(cart_pole_angle_potential(agent.potential_scale), learner_cfg.gamma,
                                            episode_end=agent.episode_end, batch_size=batch, device=device)
        if agent.sources is not None:
            q, learner, behaviour, shaping = several_source_agent(agent, task.n_actions, q, learner, shaping,
                                                                  new_learner, new_pts, device)
        elif agent.uses_source:
            source = make_source_policy(agent.source_features, agent.source_weights.to(device))
            mapping = make_mapping(agent.mapping, task.n_actions, device)
            if agent.ppr is not None:
                behaviour = PolicyReuse(source, mapping, batch, learner_cfg.epsilon, agent.ppr.psi, agent.ppr.decay,
                                        device=device)
            if agent.shaping in ("dynamic", "static"):
                shaping = new_pts(source, mapping)
        self.trainer = OnlineTrainer(task, q, learner, behaviour, shaping, episodes=agent.episodes, seed=agent.seed,
                                     first_trial=agent.first_trial, chunk_steps=agent.chunk_steps,
                                     corrected_selection=agent.corrected_selection)

    @property
    def finished(self) -> bool:
        return self.trainer.finished

    @property
    def episodes_done(self) -> int:
        return int(self.trainer.episode.sum())

    def advance(self, seconds: float, interrupted: Callable[[], bool] | None = None) -> int:
        """Step (at least 64 steps) for about ``seconds``, until finished, or until ``interrupted()`` is true after 64
        steps; returns the agent-steps taken."""
        deadline, before = time.monotonic() + seconds, self.trainer.agent_steps
        threads = torch.get_num_threads()
        if getattr(self.trainer.task, "single_threaded", False):
            torch.set_num_threads(1)  # tiny per-step tensors: intra-op threads only add synchronisation
        try:
            while not self.trainer.finished:
                for _ in range(64):
                    if self.trainer.finished:
                        break
                    self.trainer.step()
                if time.monotonic() >= deadline or (interrupted is not None and interrupted()):
                    break
        finally:
            torch.set_num_threads(threads)
        return self.trainer.agent_steps - before

    def results(self) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        """Steps ``[B, E]``, returns ``[B, E]`` and the final Q weights ``[B, A, F]``."""
        t = self.trainer
        return t.steps.cpu().numpy().copy(), t.returns.cpu().numpy().copy(), t.q.exact_weight().detach().cpu().clone()

    def state_dict(self) -> dict:
        t = self.trainer
        rng = getattr(self.env, "generator", None)  # Mario has no randomness; its state is a tuple of tensors
        state = tuple(t.state) if isinstance(t.state, tuple) else t.state
        return {"modules": t.state_dict(), "draws": t.draws.state_dict(), "state": state, "features": t.features,
                "action": t.action, "agent_steps": t.agent_steps, "env_rng": None if rng is None else rng.get_state()}

    def load_state_dict(self, state: dict) -> None:
        t = self.trainer
        t.load_state_dict(state["modules"])
        t.draws.load_state_dict(state["draws"])
        task_state = state["state"]
        if isinstance(t.state, tuple):
            task_state = type(t.state)(*task_state)
        t.state, t.features, t.action, t.agent_steps = task_state, state["features"], state["action"], state["agent_steps"]
        if state["env_rng"] is not None:
            self.env.generator.set_state(state["env_rng"])
