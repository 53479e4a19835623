"""The online loop over batched trials: every trial advances one agent-step per iteration (torch path)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
from torch import nn

from pts_torchrl.envs.truncation import cap_truncation
from pts_torchrl.learners.td_lambda import TDLambda
from pts_torchrl.facts.draw_slots import NEXT, RESET
from pts_torchrl.modules.egreedy import is_greedy
from pts_torchrl.modules.transition import Transition
from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.trainers.task import Task


@dataclass
class EpisodeLog:
    """Per trial and episode: the number of steps and the environment's return (never the shaped one)."""

    steps: torch.Tensor  # [B, episodes] int64
    returns: torch.Tensor  # [B, episodes] float64


class OnlineTrainer(nn.Module):
    """Runs B trials of an online TD(lambda) agent in lockstep until each has finished ``episodes``.

    One iteration is the agent-step of docs/architecture.md for every trial: env step, features and
    Q of ``s'``, the behaviour's ``a'`` (epsilon-greedy or :class:`~pts_torchrl.modules.PolicyReuse`),
    the shaping reward F (PTS or a static potential), the learner's update on ``r + F``, episode
    bookkeeping, and the reset of the copies whose episode ended. Trials that have finished stop
    learning; their copies idle. Same seed and batch size give bit-identical results.

    Args:
        task: the batched dynamics and features (:class:`~pts_torchrl.trainers.ClassicControlTask`).
        q: the learner's Q head, with ``values(features) -> [B, A]``: a :class:`~pts_torchrl.modules.LinearQ`
            or a neural head (:class:`~pts_torchrl.modules.BatchedMLPQ`, whose "features" are observations).
        learner: its update, :class:`~pts_torchrl.learners.TDLambda` or
            :class:`~pts_torchrl.learners.SemiGradientTD`.
        behaviour: ``select(action_value, observation, draws) -> (action, greedy)`` and
            ``end_episodes(mask)``; ``record_returns(ended, returns)`` too where it has one.
        shaping: ``None`` or a module with ``shaping_reward(transition) -> F``.
        episodes: episodes per trial. seed: of the learner's draws. chunk_steps: draws per chunk.
        first_trial: the index of the batch's first trial (each trial draws from its own stream).
        corrected_selection: act on ``Q + Phi`` instead of Q (needs PTS shaping).

    With a learner whose ``episode_end`` is the authors' (``framework`` / ``mario_code``), an ended
    episode takes one more update before its reset: ``learner.end_episodes`` at ``(x_T, a_T)`` with the
    shaping's ``end_shaping`` as ``F_end`` (0 without shaping; docs/authors_code.md).

    An ensemble (:mod:`pts_torchrl.modules.ensemble`) runs through the same step: its Q gives ``[K, B, A]``, its
    shaping ``F`` ``[K, B]``, so ``r + F`` is each learner's reward, and its behaviour votes.

    Everything runs on the device of the task's features; the modules must live there too. Steps run
    without autograd (a neural learner enables it for its own update).
    """

    def __init__(self, task: Task, q: nn.Module, learner: nn.Module, behaviour: nn.Module,
                 shaping: nn.Module | None = None, *, episodes: int, seed: int, chunk_steps: int = 1024,
                 corrected_selection: bool = False, first_trial: int = 0) -> None:
        super().__init__()
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        if corrected_selection and not hasattr(shaping, "potential"):
            raise ValueError("corrected_selection needs PTS shaping (a module with a Phi head)")
        self.task, self.q, self.learner, self.behaviour, self.shaping = task, q, learner, behaviour, shaping
        self.episodes, self.corrected_selection = episodes, corrected_selection
        self.authors_ending = getattr(learner, "episode_end", "standard") != "standard"
        self.state = task.initial()
        self.features = task.features(self.state)
        batch, device = self.features.shape[0], self.features.device
        self.draws = DrawStream(seed, batch, chunk_steps, device, first_trial)
        self.register_buffer("episode", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("episode_step", torch.zeros(batch, dtype=torch.int64, device=device))
        self.register_buffer("episode_return", torch.zeros(batch, dtype=torch.float64, device=device))
        self.register_buffer("steps", torch.zeros(batch, episodes, dtype=torch.int64, device=device))
        self.register_buffer("returns", torch.zeros(batch, episodes, dtype=torch.float64, device=device))
        observation = task.observation(self.state)
        with torch.no_grad():
            self.action, _ = behaviour.select(self.selection_values(self.features, observation), observation,
                                              self.draws.initial())
        self.agent_steps = 0
        self._refresh_active()

    def _refresh_active(self) -> None:
        """The unfinished trials, their number and ``finished``, updated when episodes end (no per-step sync)."""
        self._active = self.episode < self.episodes
        self._n_active = int(self._active.sum())

    def selection_values(self, features: torch.Tensor, observation: torch.Tensor,
                         values: torch.Tensor | None = None) -> torch.Tensor:
        """What the behaviour maximises: Q, or Q + Phi with ``corrected_selection``."""
        values = self.q.values(features) if values is None else values
        return values + self.shaping.potential(features, observation) if self.corrected_selection else values

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        result = super().load_state_dict(state_dict, strict, assign)
        self._refresh_active()
        return result

    @property
    def active(self) -> torch.Tensor:
        return self._active

    @property
    def finished(self) -> bool:
        return self._n_active == 0

    @torch.no_grad()
    def step(self) -> None:
        """One agent-step of every unfinished trial."""
        task, active = self.task, self.active
        state, features, action = self.state, self.features, self.action
        next_state, reward, terminated = task.step(state, action)
        self.episode_step += 1
        truncated, done = cap_truncation(self.episode_step, task.max_episode_steps, terminated)
        next_features = task.features(next_state)
        next_values = self.q.values(next_features)
        draws = self.draws.next_step()
        next_observation = task.observation(next_state)
        next_action, next_greedy = self.behaviour.select(
            self.selection_values(next_features, next_observation, next_values), next_observation, draws[:, NEXT])
        if self.corrected_selection:  # Watkins' cut looks at Q, whatever the selection
            next_greedy = is_greedy(next_values, next_action)
        total_reward = reward.to(torch.float64)
        if self.shaping is not None:
            transition = Transition(features, action, task.observation(state), next_features, next_action,
                                    next_observation, terminated, done, active)
            total_reward = total_reward + self.shaping.shaping_reward(transition)
        self.learner.update(features, action, total_reward, next_values, next_action, next_greedy, terminated, done, active)
        reward = reward.to(torch.float64)
        self.episode_return += reward if self._n_active == active.shape[0] else torch.where(active, reward, 0.0)
        self.agent_steps += self._n_active
        if bool(done.any()):
            if self.authors_ending:
                self._authors_episode_end(done & active, next_features, next_action, next_observation)
            next_state, next_features, next_action = self._end_episodes(done, active, next_state, next_features,
                                                                        next_action, draws[:, RESET])
        self.state, self.features, self.action = next_state, next_features, next_action

    def _authors_episode_end(self, ended, features, action, observation):
        """The authors' extra update of the ``ended`` episodes at ``(s_T, a_T)``, before their reset."""
        if self.shaping is None:
            f_end = torch.zeros(ended.shape, dtype=torch.float64, device=ended.device)
        else:
            f_end = self.shaping.end_shaping(features, action, observation, ended)
        self.learner.end_episodes(features, action, f_end, ended)

    def _end_episodes(self, done, active, next_state, next_features, next_action, draws):
        ended = done & active
        trials = ended.nonzero().squeeze(-1)
        self.steps[trials, self.episode[trials]] = self.episode_step[trials]
        self.returns[trials, self.episode[trials]] = self.episode_return[trials]
        record = getattr(self.behaviour, "record_returns", None)  # PPR over a library of sources
        if record is not None:
            record(ended, self.episode_return)
        self.episode += ended
        self.episode_step.masked_fill_(done, 0)
        self.episode_return.masked_fill_(done, 0.0)
        self.behaviour.end_episodes(ended)
        self._refresh_active()
        if self.finished:  # nothing runs any more: write the pending updates in, retire the visits
            for module in self.modules():
                if isinstance(module, TDLambda):
                    module.flush()
        next_state = self.task.reset(next_state, done)
        next_features = torch.where(done[:, None], self.task.features(next_state), next_features)
        observation = self.task.observation(next_state)
        first_action, _ = self.behaviour.select(self.selection_values(next_features, observation), observation, draws)
        return next_state, next_features, torch.where(done, first_action, next_action)

    def run(self, progress: Callable[["OnlineTrainer"], None] | None = None, every: int = 1000) -> EpisodeLog:
        """Step until every trial has finished its episodes; ``progress(self)`` every ``every`` steps."""
        iteration = 0
        while not self.finished:
            self.step()
            iteration += 1
            if progress is not None and iteration % every == 0:
                progress(self)
        return EpisodeLog(self.steps.clone(), self.returns.clone())
