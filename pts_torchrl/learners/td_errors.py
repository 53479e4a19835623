"""Temporal-difference errors as pure functions (rlax-style, time-indexed names)."""
from __future__ import annotations

import torch


def q_learning_td_error(q_tm1_a: torch.Tensor, r_t: torch.Tensor, discount_t: torch.Tensor, q_t: torch.Tensor) -> torch.Tensor:
    """Watkins' Q-learning error ``delta = r_t + discount_t max_a q_t[a] - q_tm1[a_tm1]`` (Watkins 1989).

    ``q_tm1_a`` ``[B]`` is ``Q(s_{t-1}, a_{t-1})``, ``q_t`` ``[B, A]`` the values of ``s_t``;
    ``discount_t`` is ``gamma`` or 0 at a terminal ``s_t`` (terminal states have value 0).
    """
    return r_t + discount_t * q_t.max(-1).values - q_tm1_a


def sarsa_td_error(q_tm1_a: torch.Tensor, r_t: torch.Tensor, discount_t: torch.Tensor, q_t: torch.Tensor,
                   a_t: torch.Tensor) -> torch.Tensor:
    """SARSA's error ``delta = r_t + discount_t q_t[a_t] - q_tm1[a_tm1]`` (Rummery & Niranjan 1994)."""
    return r_t + discount_t * q_t.gather(-1, a_t[:, None]).squeeze(-1) - q_tm1_a
