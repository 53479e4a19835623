"""PPR from a library of sources: which source to reuse, chosen per episode (Fernandez & Veloso 2006, PRQ-Learning)."""
from __future__ import annotations

import math
from typing import Literal, Sequence

import torch

from pts_torchrl.modules.mappings import InterTaskMapping, pick_alternative
from pts_torchrl.modules.policy_reuse import PolicyReuse, reused_action
from pts_torchrl.modules.source_policy import SourcePolicy

Library = Literal["prq", "uniform"]


class PolicyLibraryReuse(PolicyReuse):
    """PPR with several sources: each episode reuses one source ``k`` of the library, chosen at the episode's start.

    Within an episode this is :class:`PolicyReuse` with source ``k`` (probability psi, decayed per episode). The
    choice follows PRQ-Learning's library selection (Fernandez & Veloso, "Probabilistic policy reuse in a
    reinforcement learning agent", AAMAS 2006): each trial keeps the reuse gain ``W_k``, the mean return of the
    episodes that reused source ``k`` (``W_k <- (W_k U_k + R) / (U_k + 1)``, ``U_k += 1``, :meth:`record_returns`),
    and picks ``k`` with probability ``exp(tau W_k) / sum_j exp(tau W_j)``, the temperature growing by ``tau_step``
    per episode (``tau = tau_step x episodes done``). ``library="uniform"`` draws ``k`` uniformly each episode.
    Unlike PRQ-Learning the library holds only the sources (the learner's own policy takes over as psi decays, the
    paper's PPR) and psi is not reset per episode. The per-episode uniforms ``selection_draws`` ``[B, E + 1]`` come
    from their own stream, so the draws of the learner are those of one-source PPR.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import CallableSourcePolicy, identity_mapping
        >>> go = [CallableSourcePolicy(lambda obs, a=a: torch.eye(2)[a].expand(obs.shape[0], 2), 2) for a in (0, 1)]
        >>> ppr = PolicyLibraryReuse([(go[0], identity_mapping(2)), (go[1], identity_mapping(2))], 1, epsilon=0.0,
        ...                          selection_draws=torch.tensor([[0.9, 0.1]]), library="uniform")
        >>> ppr.choice.tolist(), ppr.select(torch.zeros(1, 2), torch.zeros(1, 1), torch.zeros(1, 6))[0].tolist()
        ([1], [1])
    """

    def __init__(self, sources: Sequence[tuple[SourcePolicy, InterTaskMapping]], batch_size: int,
                 epsilon: float = 0.0, psi: float = 1.0, decay: float = 0.99, *, selection_draws: torch.Tensor,
                 library: Library = "prq", tau_step: float = 0.05, device: torch.device | str | None = None) -> None:
        if library not in ("prq", "uniform"):
            raise ValueError(f"library must be 'prq' or 'uniform', got {library!r}")
        if selection_draws.ndim != 2 or selection_draws.shape[0] != batch_size:
            raise ValueError(f"selection_draws must be [B={batch_size}, episodes + 1], got {list(selection_draws.shape)}")
        super().__init__(sources[0][0], sources[0][1], batch_size, epsilon, psi, decay, device=device)
        self.sources = torch.nn.ModuleList(policy for policy, _ in sources)
        self.mappings = torch.nn.ModuleList(mapping for _, mapping in sources)
        self.library, self.tau_step = library, tau_step
        n = len(sources)
        self.register_buffer("selection_draws", selection_draws.to(device=device, dtype=torch.float64))
        self.register_buffer("gain", torch.zeros(batch_size, n, dtype=torch.float64, device=device))
        self.register_buffer("uses", torch.zeros(batch_size, n, dtype=torch.float64, device=device))
        self.register_buffer("episode", torch.zeros(batch_size, dtype=torch.int64, device=device))
        self.register_buffer("choice", self._choose())

    def probabilities(self) -> torch.Tensor:
        """``P(k)`` ``[B, K]`` of the next choice: PRQ's softmax of ``tau W``, or uniform.

        The softmax is ``exp(x_k - max x) / sum_j exp(x_j - max x)`` with the C library's ``exp`` (PyTorch's
        vectorised one differs from it in the last bit) and the sum in source order: the fused engine's floats.
        """
        if self.library == "uniform":
            return torch.full_like(self.gain, 1.0 / self.gain.shape[1])
        x = self.tau_step * self.episode[:, None].to(torch.float64) * self.gain
        shifted = (x - x.amax(-1, keepdim=True)).tolist()
        e = torch.tensor([[math.exp(v) for v in row] for row in shifted], dtype=torch.float64, device=x.device)
        total = e[:, 0]
        for k in range(1, e.shape[1]):
            total = total + e[:, k]
        return e / total[:, None]

    def _choose(self) -> torch.Tensor:
        u = self.selection_draws.gather(1, self.episode.clamp(max=self.selection_draws.shape[1] - 1)[:, None])
        return pick_alternative(self.probabilities().cumsum(-1), u.squeeze(1))

    def reused_action(self, observation: torch.Tensor, draws: torch.Tensor) -> torch.Tensor:
        """The chosen source's ``rho_A(pi_src(chi_S(s)))`` ``[B]``."""
        actions = torch.stack([reused_action(p, m, observation, draws) for p, m in zip(self.sources, self.mappings)])
        return actions.gather(0, self.choice[None]).squeeze(0)

    def record_returns(self, ended: torch.Tensor, returns: torch.Tensor) -> None:
        """Fold the ``ended`` episodes' returns ``[B]`` into the chosen source's gain (called before
        :meth:`end_episodes`)."""
        taken = torch.nn.functional.one_hot(self.choice, self.gain.shape[1]).bool() & ended[:, None]
        updated = (self.gain * self.uses + returns.to(torch.float64)[:, None]) / (self.uses + 1)
        self.gain.copy_(torch.where(taken, updated, self.gain))
        self.uses.add_(taken.to(torch.float64))

    def end_episodes(self, mask: torch.Tensor) -> None:
        """psi's decay, then a new choice for the next episode of the ``mask`` trials."""
        super().end_episodes(mask)
        self.episode.add_(mask.to(torch.int64))
        self.choice.copy_(torch.where(mask, self._choose(), self.choice))
