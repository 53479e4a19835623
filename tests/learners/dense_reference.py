"""A dense-trace TD(lambda) control learner, one trial at a time: the oracle for the sparse ones."""
from __future__ import annotations

import numpy as np


class DenseTDLambda:
    """Watkins Q(lambda) / SARSA(lambda) with dense traces ``e[A, F]``: replacing (Singh & Sutton 1996) or
    ``accumulating`` (``e[a, x] += 1``, Sutton & Barto 2018 eq. 12.5)."""

    def __init__(self, n_actions, n_features, initial_weight, algorithm, alpha, gamma, lmbda, threshold,
                 traces="replacing"):
        self.w = np.full((n_actions, n_features), initial_weight, dtype=np.float64)
        self.e = np.zeros_like(self.w)
        self.algorithm, self.alpha, self.gamma, self.lmbda, self.threshold = algorithm, alpha, gamma, lmbda, threshold
        self.accumulating = traces == "accumulating"

    def values(self, x):
        return self.w[:, x].sum(1)

    def update(self, x, a, r, q_next, a_next, greedy, terminated, done):
        if self.accumulating:
            self.e[a, x] += 1.0
        else:
            self.e[:, x] = 0.0
            self.e[a, x] = 1.0
        target = q_next.max() if self.algorithm == "q_lambda" else q_next[a_next]
        delta = r + self.gamma * (0.0 if terminated else 1.0) * target - self.w[a, x].sum()
        self.w += self.alpha * delta * self.e
        if done or (self.algorithm == "q_lambda" and not greedy):
            self.e[:] = 0.0
        else:
            self.e *= self.gamma * self.lmbda
            self.e[self.e < self.threshold] = 0.0
        return delta
