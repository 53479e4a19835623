"""Policy Transfer using Reward Shaping (Brys, Harutyunyan, Taylor & Nowé, AAMAS 2015) for TorchRL.

Every piece is a batched TensorDict module; the leading batch dimension of every tensor is the trial.
"""
from __future__ import annotations

__version__ = "0.1.0"
