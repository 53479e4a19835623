"""Action selection by a vote over an ensemble of Q learners (Brys et al. 2017; Wiering & van Hasselt 2008)."""
from __future__ import annotations

from typing import Callable, Literal

import torch
from torch import nn

from pts_torchrl.modules.egreedy import is_greedy

Vote = Literal["majority", "rank", "sum"]


def majority_vote(values: torch.Tensor) -> torch.Tensor:
    """``score(a) = sum_k [Q_k(a) = max_b Q_k(b)]``: each learner votes for its greedy action(s) (every tied maximum
    gets the vote, as a greedy source's ``pi_src``). ``values`` ``[K, B, A]`` -> ``[B, A]``."""
    return (values == values.max(-1, keepdim=True).values).to(torch.float64).sum(0)


def rank_vote(values: torch.Tensor) -> torch.Tensor:
    """``score(a) = sum_k #{b : Q_k(b) < Q_k(a)}``: each learner gives an action as many points as it has actions
    ranked strictly below it (0 for its worst, ``A - 1`` for its best; tied actions share the lower rank)."""
    return (values[..., :, None] > values[..., None, :]).to(torch.float64).sum(-1).sum(0)


def sum_vote(values: torch.Tensor) -> torch.Tensor:
    """``score(a) = sum_k (Q_k(a) - min_b Q_k(b)) / (max_b Q_k(b) - min_b Q_k(b))`` (0 for a learner whose actions
    tie): the plain sum of Q values, each learner's first scaled to [0, 1] so that no shaping dominates by its scale."""
    values = values.to(torch.float64)
    low, high = values.min(-1, keepdim=True).values, values.max(-1, keepdim=True).values
    spread = high - low
    return torch.where(spread > 0, (values - low) / torch.where(spread > 0, spread, 1.0), 0.0).sum(0)


VOTES: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"majority": majority_vote, "rank": rank_vote,
                                                             "sum": sum_vote}


class VotingBehaviour(nn.Module):
    """The behaviour of an ensemble: ``exploration`` (epsilon-greedy, or PPR) over the vote's scores.

    ``select(values [K, B, A], observation, draws)`` gives the action ``[B]`` that ``exploration`` chooses on the
    scores ``[B, A]`` of ``vote`` (ties among the best scores broken uniformly by its draws), and per learner whether
    that action is greedy for it, ``[K, B]`` (each Watkins Q(lambda) learner cuts its own traces). Every learner of
    the ensemble learns off-policy from this one stream of experience (Harutyunyan et al. 2015; Brys et al. 2017).

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import EpsilonGreedy
        >>> values = torch.tensor([[[1.0, 0.0, 0.0]], [[0.0, 2.0, 0.0]], [[0.0, 3.0, 1.0]]])  # K = 3, B = 1, A = 3
        >>> action, greedy = VotingBehaviour(EpsilonGreedy(0.0), "majority").select(values, None, torch.zeros(1, 6))
        >>> action.tolist(), greedy.tolist()
        ([1], [[False], [True], [True]])
    """

    def __init__(self, exploration: nn.Module, vote: Vote) -> None:
        super().__init__()
        if vote not in VOTES:
            raise ValueError(f"vote must be one of {', '.join(VOTES)}, got {vote!r}")
        self.exploration, self.vote = exploration, vote

    def select(self, values: torch.Tensor, observation: torch.Tensor | None,
               draws: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        action, _ = self.exploration.select(VOTES[self.vote](values), observation, draws)
        return action, is_greedy(values, action.expand(values.shape[:-1]))

    def end_episodes(self, mask: torch.Tensor) -> None:
        self.exploration.end_episodes(mask)

    def record_returns(self, ended: torch.Tensor, returns: torch.Tensor) -> None:
        """Pass the ended episodes' returns on to an exploration that reads them (:class:`PolicyLibraryReuse`)."""
        record = getattr(self.exploration, "record_returns", None)
        if record is not None:
            record(ended, returns)
