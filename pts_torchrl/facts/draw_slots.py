"""The layout of the learner's uniform draws, one definition for the torch path and the kernels.

A run's draws are ``[B, N_DRAWS]`` for its first action, then chunks ``[T, B, 2, N_DRAWS]``
(:class:`~pts_torchrl.trainers.draws.DrawStream`): row ``t`` serves step ``t``; along the third axis
``NEXT`` chooses ``a'`` at ``s'`` and ``RESET`` the first action after an episode ends; along the last,
the slots below (docs/architecture.md, *Behaviour and random draws*).
"""
from __future__ import annotations

U_REUSE = 0  # PPR: reuse the source policy when u < psi
U_CHI = 1  # PPR: the chi_S alternative
U_RHO = 2  # PPR: the rho_A alternative
U_EXPLORE = 3  # epsilon-greedy: explore when u < epsilon
U_ACTION = 4  # the exploratory action floor(u A)
U_TIE = 5  # the tied greedy action floor(u n_ties) (target or source)
N_DRAWS = 6

NEXT, RESET = 0, 1
