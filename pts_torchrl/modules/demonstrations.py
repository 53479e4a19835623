"""Demonstrations as a PTS / PPR source: a file of (state, action) pairs and its policy (Brys et al., IJCAI 2015).

**The file** (npz, ``numpy.savez``; :func:`save_demonstrations` / :func:`load_demonstrations`):

=================  ==========  =============================================================
``observations``   float64     ``[N, d]``: the states, in the demonstrated task's observation units
``actions``        int64       ``[N]``: the action taken in each state, in ``[0, n_actions)``
``episodes``       int64       ``[N]``: the episode of each pair (0, 1, ...; non-decreasing)
``returns``        float64     ``[E]``: each episode's return (informative only)
``n_actions``      int64       scalar: the task's number of actions
``env``            str         scalar: the env's config name (e.g. ``mountain_car_2d``)
=================  ==========  =============================================================

**R_pi.** Brys, Harutyunyan, Suay, Chernova, Taylor & Nowe ("Reinforcement learning from demonstration through
shaping", IJCAI 2015) shape with a Gaussian similarity to the nearest demonstrated pair of the same action. Here
the demonstrator's policy is instead its tile-coded action frequency,

    ``pi_D(s, a) = 1/n_t sum_k n_k(s, a) / max(1, n_k(s))``,

``n_k(s, a)`` the demonstrated pairs whose state falls in ``s``'s tile of tiling ``k`` with action ``a``, ``n_k(s)``
all pairs in that tile (a tile without any contributes 0). Why: ``pi_D`` is a probability in ``[0, 1]`` like a
learned source's ``pi_src``, so PTS's ``R_pi = pi_D`` and its step size ``beta`` keep the paper's scale; it costs one
lookup per tiling, whatever the number of demonstrations (the Gaussian costs O(N) per step and needs a width
tuned per task); and it generalises over the same tiles the learner uses.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from pts_torchrl._atomic import write_atomic
from pts_torchrl.modules.egreedy import greedy_action

_KEYS = ("observations", "actions", "episodes", "returns", "n_actions", "env")


@dataclass(frozen=True)
class Demonstrations:
    """The content of a demonstrations file (the module docstring's table)."""

    observations: np.ndarray
    actions: np.ndarray
    episodes: np.ndarray
    returns: np.ndarray
    n_actions: int
    env: str

    def __post_init__(self) -> None:
        n = self.observations.shape[0]
        if self.observations.ndim != 2 or self.actions.shape != (n,) or self.episodes.shape != (n,):
            raise ValueError(f"demonstrations need observations [N, d], actions [N] and episodes [N], got "
                             f"{list(self.observations.shape)}, {list(self.actions.shape)}, {list(self.episodes.shape)}")
        if n and not (0 <= self.actions.min() and self.actions.max() < self.n_actions):
            raise ValueError(f"demonstrated actions must lie in [0, {self.n_actions}), got {self.actions.min()}.."
                             f"{self.actions.max()}")
        if not np.isfinite(self.observations).all():
            raise ValueError("demonstrated observations must be finite")


def save_demonstrations(path: str | Path, demos: Demonstrations) -> Path:
    """Write ``demos`` as an npz file (atomically)."""
    import io

    buffer = io.BytesIO()
    np.savez(buffer, observations=demos.observations.astype(np.float64), actions=demos.actions.astype(np.int64),
             episodes=demos.episodes.astype(np.int64), returns=demos.returns.astype(np.float64),
             n_actions=np.int64(demos.n_actions), env=np.str_(demos.env))
    path = Path(path)
    write_atomic(path, buffer.getvalue())
    return path


def load_demonstrations(path: str | Path, expected_env: str | None = None) -> Demonstrations:
    """Read a demonstrations file (no pickles); ``expected_env`` refuses one of another env."""
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [key for key in _KEYS if key not in data.files]
            if missing:
                raise ValueError(f"{path}: not a demonstrations file (lacks {', '.join(missing)})")
            demos = Demonstrations(data["observations"].astype(np.float64), data["actions"].astype(np.int64),
                                   data["episodes"].astype(np.int64), data["returns"].astype(np.float64),
                                   int(data["n_actions"]), str(data["env"]))
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: cannot read demonstrations ({error})") from None
    if expected_env is not None and demos.env != expected_env:
        raise ValueError(f"{path}: demonstrations of {demos.env!r}, the source task is {expected_env!r}")
    return demos


class DemonstrationPolicy(nn.Module):
    """The demonstrator's tile-coded action frequency ``pi_D(s, a)`` (module docstring) as a source policy.

    ``action_weights`` is ``pi_D(s, .)`` (PTS's ``R_pi``); :meth:`sample` (PPR) the most demonstrated action,
    ties (and states far from any demonstration) broken uniformly by ``u``.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import TileCoder
        >>> coder = TileCoder(1, 2, [(0.0, 1.0)])  # one tiling, tiles [0, .5), [.5, 1) (+ the edge)
        >>> policy = DemonstrationPolicy(coder, torch.tensor([[0.1], [0.2], [0.3], [0.9]]), torch.tensor([0, 0, 1, 1]), 2)
        >>> policy.action_weights(torch.tensor([[0.4], [0.6]]))
        tensor([[0.6667, 0.3333],
                [0.0000, 1.0000]], dtype=torch.float64)
    """

    def __init__(self, coder: nn.Module, observations: torch.Tensor, actions: torch.Tensor, n_actions: int) -> None:
        super().__init__()
        self.coder, self.n_actions = coder, n_actions
        device = coder.low.device if hasattr(coder, "low") else None
        counts = torch.zeros(coder.n_features, n_actions, dtype=torch.float64, device=device)
        if observations.shape[0]:
            features = coder.indices(observations.to(device=device, dtype=torch.float64))
            pairs = features * n_actions + actions.to(device)[:, None]
            counts.view(-1).index_add_(0, pairs.reshape(-1), torch.ones(pairs.numel(), dtype=torch.float64, device=device))
        self.register_buffer("frequency", counts / counts.sum(-1, keepdim=True).clamp(min=1.0))

    @classmethod
    def from_file(cls, coder: nn.Module, path: str | Path, expected_env: str | None = None) -> "DemonstrationPolicy":
        demos = load_demonstrations(path, expected_env)
        return cls(coder, torch.from_numpy(demos.observations), torch.from_numpy(demos.actions), demos.n_actions)

    def action_weights(self, source_observation: torch.Tensor) -> torch.Tensor:
        """``pi_D(s, .)`` ``[B, A]``, summed in tiling order (the fused engine's floats)."""
        rows = self.frequency[self.coder.indices(source_observation)]
        total = rows[:, 0]
        for k in range(1, rows.shape[1]):
            total = total + rows[:, k]
        return total / rows.shape[1]

    def sample(self, source_observation: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        return greedy_action(self.action_weights(source_observation), u)
