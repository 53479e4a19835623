"""Watkins Q(lambda) and SARSA(lambda) with sparse replacing or accumulating traces over a batched LinearQ."""
from __future__ import annotations

import math

import torch
from torch import nn

from typing import get_args

from pts_torchrl.facts.agent_options import Algorithm, EpisodeEnd, Traces
from pts_torchrl.learners.accumulating_traces import AccumulatingTraces
from pts_torchrl.learners.lazy_traces import LazyTraces
from pts_torchrl.learners.td_errors import q_learning_td_error, sarsa_td_error


class TDLambda(nn.Module):
    """Online TD(lambda) control for a batched :class:`LinearQ` (Sutton & Barto 2018, ch. 12).

    One :meth:`update` per transition ``(s, a, r, s', a')`` of every trial:

    1. replacing traces: ``e`` of the active features of ``(s, a)`` set to 1, of the same features
       under the other actions to 0 (Singh & Sutton 1996); with ``traces="accumulating"`` ``e(s, a) += 1``, the
       other actions' untouched (Sutton & Barto 2018, eq. 12.5);
    2. ``delta = r + gamma (1 - terminated) target - Q(s, a)``, ``target = max_b Q(s', b)`` for
       Watkins' Q(lambda) or ``Q(s', a')`` for SARSA(lambda), Q(s', .) read before this update;
    3. ``theta += alpha delta e``;
    4. ``e <- 0`` at the end of an episode and, for Q(lambda), after a non-greedy ``a'`` (Watkins' cut);
       otherwise ``e <- gamma lambda e``, traces under ``trace_threshold`` dropped.

    The traces are applied lazily (:class:`~pts_torchrl.learners.lazy_traces.LazyTraces`): per step the
    work is O(n_active x actions); ``q``'s reads and ``q.weight`` see the pending updates, :meth:`flush` writes
    them into ``q.applied_weight`` once every trial's last step has ended (the online trainer does at a run's end). With float64
    tables on the CPU a step is two compiled calls (``LazyTraces``' ``"kernels"`` backend, the fused engine's
    trace functions); ``learner.traces.backend = "torch"`` runs torch operations instead, with the same bits.
    Accumulating traces are applied eagerly (:class:`~pts_torchrl.learners.accumulating_traces.AccumulatingTraces`:
    per step O(live traces) torch operations, ``q`` not attached, its weights always exact).

    A truncated episode bootstraps from ``s'`` (pass ``terminated=False``, ``done=True``).

    ``episode_end`` other than ``standard`` is the authors' Java code (docs/authors_code.md): step 2
    bootstraps whatever ``terminated`` says, step 4 decays the traces at ``done`` too (Watkins' cut still
    applies), and the trainer then calls :meth:`end_episodes` for the extra end update (``mario_code``'s visit of
    ``(s_T, a_T)`` follows ``traces``: set to 1, or 1 added).

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import LinearQ
        >>> q = LinearQ(1, n_actions=2, n_features=4, n_active=1)
        >>> learner = TDLambda(q, "q_lambda", alpha=0.5, gamma=1.0, lmbda=0.9)
        >>> features, nothing = torch.tensor([[2]]), torch.tensor([False])
        >>> delta = learner.update(features, torch.tensor([1]), torch.tensor([-1.0]), torch.zeros(1, 2),
        ...                        torch.tensor([0]), torch.tensor([True]), nothing, nothing)
        >>> delta, q.weight[0, 1, 2]  # exact: q.applied_weight holds the update as pending until a flush
        (tensor([-1.], dtype=torch.float64), tensor(-0.5000))
    """

    def __init__(self, q: nn.Module, algorithm: Algorithm, alpha: float, gamma: float, lmbda: float,
                 trace_threshold: float = 1e-3, episode_end: EpisodeEnd = "standard",
                 traces: Traces = "replacing") -> None:
        super().__init__()
        if episode_end not in ("standard", "framework", "mario_code"):
            raise ValueError(f"unknown episode_end {episode_end!r}; use 'standard', 'framework' or 'mario_code'")
        self.episode_end = episode_end
        if algorithm not in ("q_lambda", "sarsa_lambda"):
            raise ValueError(f"unknown algorithm {algorithm!r}; use 'q_lambda' or 'sarsa_lambda'")
        if traces not in get_args(Traces):
            raise ValueError(f"unknown traces {traces!r}; use 'replacing' or 'accumulating'")
        if not 0 < alpha < math.inf or not 0 < gamma <= 1 or not 0 <= lmbda <= 1:
            raise ValueError(f"need alpha > 0, 0 < gamma <= 1, 0 <= lambda <= 1; got {alpha}, {gamma}, {lmbda}")
        self.q, self.algorithm = q, algorithm
        self.alpha, self.gamma, self.lmbda = alpha, gamma, lmbda
        sizes = (q.applied_weight.shape[0], q.n_actions, q.n_features, q.n_active, gamma * lmbda, trace_threshold)
        if traces == "accumulating":  # applied eagerly: q reads its weights as they are
            self.traces = AccumulatingTraces(*sizes, device=q.applied_weight.device)
        else:
            self.traces = LazyTraces(*sizes, device=q.applied_weight.device)
            q.attach(self.traces)

    def update(self, features: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, next_action_value: torch.Tensor,
               next_action: torch.Tensor, next_greedy: torch.Tensor, terminated: torch.Tensor, done: torch.Tensor,
               active: torch.Tensor | None = None) -> torch.Tensor:
        """Apply one transition to every ``active`` trial; returns ``delta`` ``[B]`` (0 where inactive).

        ``next_action_value`` ``[B, A]`` is ``Q(s', .)`` before this update; ``next_action`` and
        ``next_greedy`` the behaviour's ``a'`` and whether it was greedy; ``reward`` may include shaping.
        """
        batch, n_actions = self.q.applied_weight.shape[0], self.q.n_actions
        if reward.shape != (batch,) or next_action_value.shape != (batch, n_actions):
            raise ValueError(f"TDLambda.update: reward must be [B={batch}] and next_action_value [B={batch}, "
                             f"n_actions={n_actions}], got {list(reward.shape)} and {list(next_action_value.shape)}")
        if active is None:
            active = torch.ones_like(done)
        weights = [self.q.applied_weight]
        q_sa = self._start(weights, features, action, active, True)
        standard = self.episode_end == "standard"
        discount = self.gamma * (~terminated | (not standard)).to(torch.float64)
        ending = done if standard else torch.zeros_like(done)
        reward = reward.to(torch.float64)
        next_action_value = next_action_value.to(torch.float64)
        if self.algorithm == "q_lambda":
            delta = q_learning_td_error(q_sa, reward, discount, next_action_value)
            cut = ending | ~next_greedy
        else:
            delta = sarsa_td_error(q_sa, reward, discount, next_action_value, next_action)
            cut = ending
        delta = torch.where(active, delta, torch.zeros_like(delta))
        self.traces.finish(weights, (self.alpha * delta)[None], cut, active)
        return delta

    def end_episodes(self, features: torch.Tensor, action: torch.Tensor, shaping: torch.Tensor,
                     ended: torch.Tensor) -> torch.Tensor:
        """The authors' extra update at the end of the ``ended`` trials' episodes; returns ``delta_end`` ``[B]``.

        Called after :meth:`update` of the last step with ``(x_T, a_T)`` (``features``, ``action``) and
        the end's shaping ``F_end`` (``shaping``): one more step of the ended trials' trace clock,
        ``delta_end = F_end - Q(x_T, a_T)`` (reward 0, no bootstrap; ``QLambdaAgent.endEpisode``),
        ``theta += alpha delta_end e`` along the traces after the last step's decay (a visit of step ``t_f``
        receives ``alpha delta_end (gamma lambda)^(T + 1 - t_f)`` while within ``L`` steps and uncut: exactly
        the framework's decay, its threshold drop included, then its update), then a cut (``e <- 0``).
        ``mario_code`` sets the trace of ``(x_T, a_T)`` to 1 first (a visit, replacing: its code sets the
        trace after each update).
        """
        weights = [self.q.applied_weight]
        mario_code = self.episode_end == "mario_code"
        q_end = self._start(weights, features, action, ended, mario_code)
        delta = torch.where(ended, shaping.to(torch.float64) - q_end, torch.zeros_like(q_end))
        self.traces.finish(weights, (self.alpha * delta)[None], ended, ended)
        return delta

    def _start(self, weights, features, action, active, visit) -> torch.Tensor:
        """The traces' :meth:`~LazyTraces.start`, after ``q``'s range check (no index reaches another trial), which
        the compiled functions make themselves: on their refusal ``q`` names the problem."""
        if not self.traces.uses_kernels(weights):
            self.q.flat_index(features, action)
        try:
            return self.traces.start(weights, features, action, active, visit).to(torch.float64)
        except RuntimeError:
            self.q.flat_index(features, action)
            raise

    def flush(self) -> None:
        """Write every pending update into ``q.applied_weight`` and retire the visits (once nothing more runs)."""
        self.traces.materialize([self.q.applied_weight], in_place=True)


def WatkinsQLambda(q: nn.Module, alpha: float, gamma: float, lmbda: float, trace_threshold: float = 1e-3) -> TDLambda:
    """Watkins' Q(lambda) with replacing traces (Watkins 1989; Singh & Sutton 1996)."""
    return TDLambda(q, "q_lambda", alpha, gamma, lmbda, trace_threshold)


def SarsaLambda(q: nn.Module, alpha: float, gamma: float, lmbda: float, trace_threshold: float = 1e-3) -> TDLambda:
    """SARSA(lambda) with replacing traces (Rummery & Niranjan 1994; Singh & Sutton 1996)."""
    return TDLambda(q, "sarsa_lambda", alpha, gamma, lmbda, trace_threshold)
