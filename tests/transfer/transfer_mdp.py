"""A tiny random episodic MDP implementing the trainers' Task protocol, with dynamic-programming oracles."""
from __future__ import annotations

import torch

from pts_torchrl.modules import CallableSourcePolicy


class RandomMDP:
    """``n_states`` non-terminal states plus one absorbing terminal state (index ``n_states``).

    ``P[s, a]`` is a random distribution over next states (weights ``U(0, 1)^sharpness``, normalised)
    with probability ``p_terminal`` of ending the episode; ``R[s, a]`` is a deterministic reward. Episodes start in a uniform non-terminal state.
    The state of a copy is its index ``[B]`` int64; features are the index ``[B, 1]`` (tabular);
    the observation the transfer modules read is the index as ``[B, 1]``.
    """

    def __init__(self, seed: int, batch_size: int, n_states: int = 6, n_actions: int = 3, p_terminal: float = 0.15,
                 sharpness: float = 3.0, max_episode_steps: int | None = 200) -> None:
        generator = torch.Generator().manual_seed(seed)
        self.n_states, self.n_actions, self.batch_size = n_states, n_actions, batch_size
        self.max_episode_steps = max_episode_steps
        weights = torch.rand((n_states, n_actions, n_states), generator=generator, dtype=torch.float64) ** sharpness
        inner = weights / weights.sum(-1, keepdim=True) * (1 - p_terminal)
        self.P = torch.cat([inner, torch.full((n_states, n_actions, 1), p_terminal, dtype=torch.float64)], -1)
        self.R = torch.rand((n_states, n_actions), generator=generator, dtype=torch.float64) * 2 - 1
        self.cumulative = self.P.cumsum(-1)
        self.cumulative[..., -1] = 1.0
        self.generator = torch.Generator().manual_seed(seed + 1)

    @property
    def terminal(self) -> int:
        return self.n_states

    @property
    def n_features(self) -> int:
        return self.n_states + 1

    def _starts(self) -> torch.Tensor:
        return torch.randint(self.n_states, (self.batch_size,), generator=self.generator)

    def initial(self) -> torch.Tensor:
        return self._starts()

    def reset(self, state: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return torch.where(mask, self._starts(), state)

    def step(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        live = state.clamp(max=self.n_states - 1)  # a terminal copy is reset before it steps again
        u = torch.rand((state.shape[0],), generator=self.generator, dtype=torch.float64)
        next_state = (u[:, None] >= self.cumulative[live, action]).sum(-1).clamp(max=self.n_states)
        return next_state, self.R[live, action], next_state == self.terminal

    def features(self, state: torch.Tensor) -> torch.Tensor:
        return state[:, None]

    def observation(self, state: torch.Tensor) -> torch.Tensor:
        return state[:, None]

    # Oracles --------------------------------------------------------------------------------------
    def optimal_q(self, gamma: float, extra_reward: torch.Tensor | None = None, sweeps: int = 2000) -> torch.Tensor:
        """Q* ``[S, A]`` of reward ``R + extra_reward`` by value iteration (terminal value 0)."""
        reward = self.R if extra_reward is None else self.R + extra_reward
        q = torch.zeros_like(self.R)
        for _ in range(sweeps):
            q = reward + gamma * self.P @ torch.cat([q.max(-1).values, q.new_zeros(1)])
        return q

    def epsilon_soft_q(self, gamma: float, epsilon: float, sweeps: int = 2000) -> torch.Tensor:
        """The fixed point of SARSA under epsilon-greedy on its own Q: ``Q = R + gamma P sum_a' mu_Q(a'|s') Q(s', a')``."""
        q = torch.zeros_like(self.R)
        for _ in range(sweeps):
            q = self.R + gamma * self.P @ torch.cat([(epsilon_greedy_probabilities(q, epsilon) * q).sum(-1), q.new_zeros(1)])
        return q

    def onehot_policy(self, action: torch.Tensor) -> CallableSourcePolicy:
        """A source policy that puts probability 1 on ``action[s]`` in every state (terminal: action 0)."""
        return table_source(torch.nn.functional.one_hot(torch.cat([action, action.new_zeros(1)]), self.n_actions))

    def table_policy(self, probabilities: torch.Tensor) -> CallableSourcePolicy:
        """A source policy with the given action probabilities ``[S, A]`` (terminal: uniform)."""
        uniform = torch.full((1, self.n_actions), 1.0 / self.n_actions, dtype=torch.float64)
        return table_source(torch.cat([probabilities, uniform]))


def table_source(table: torch.Tensor) -> CallableSourcePolicy:
    """A source policy reading row ``observation[:, 0]`` of an action-probability table ``[n_obs, A]``."""
    table = table.to(torch.float64)
    return CallableSourcePolicy(lambda observation: table[observation[:, 0]], table.shape[1])


def epsilon_greedy_probabilities(q: torch.Tensor, epsilon: float) -> torch.Tensor:
    """``mu(a | s)`` of epsilon-greedy on ``q`` ``[S, A]`` (a unique maximiser assumed)."""
    n_actions = q.shape[-1]
    mu = torch.full_like(q, epsilon / n_actions)
    mu[torch.arange(q.shape[0]), q.argmax(-1)] += 1 - epsilon
    return mu


def action_gap(q: torch.Tensor) -> float:
    """The smallest gap between the best and second-best action value over states."""
    top = q.topk(2, -1).values
    return float((top[:, 0] - top[:, 1]).min())
