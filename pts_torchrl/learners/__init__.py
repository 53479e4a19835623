"""Eligibility traces and the TD(lambda) control learners."""
from __future__ import annotations

from pts_torchrl.learners.semi_gradient import SemiGradientTD
from pts_torchrl.learners.td_errors import q_learning_td_error, sarsa_td_error
from pts_torchrl.learners.td_lambda import SarsaLambda, TDLambda, WatkinsQLambda
from pts_torchrl.learners.lazy_traces import LazyTraces
from pts_torchrl.facts.traces import trace_length

__all__ = ["LazyTraces", "SarsaLambda", "SemiGradientTD", "TDLambda", "WatkinsQLambda", "q_learning_td_error",
           "sarsa_td_error", "trace_length"]
