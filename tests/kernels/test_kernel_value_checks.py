"""The fused loop's Python wrapper refuses, once per chunk, values the compiled loop would index out of bounds with."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles

B, T = 3, 8


def _agent_and_state():
    agent = FusedAgent.create("mc2d", make_tiles(4, 10, [-1.2, -0.07], [0.6, 0.07]),
                              AgentOptions("q_lambda", alpha=0.1 / 4, gamma=1.0, lmbda=0.9, epsilon=0.1),
                              batch=B)
    st = agent.allocate()
    agent.initial_action(st, np.random.default_rng(0).random((B, 6)))
    return agent, st


@pytest.mark.parametrize("field, index, value, message", [
    ("state", (1, 0), np.nan, r"state must be finite; trials \[1\]"),
    ("action", 2, 3, r"action must be in \[0, 3\); trials \[2\]"),
    ("cursor", 0, T + 1, r"cursor must be in \[0, 8\]"),
    ("episodes", 1, -1, r"episodes must be >= 0; trials \[1\]"),
])
def test_run_chunk_refuses_values_it_cannot_index_with(field, index, value, message):
    agent, st = _agent_and_state()
    getattr(st, field)[index] = value
    draws = np.random.default_rng(1).random((T, B, 2, 6))
    steps, returns = np.zeros((B, 2), np.int32), np.zeros((B, 2))
    with pytest.raises(ValueError, match=message):
        agent.run_chunk(st, draws, 2, steps, returns)
    assert not steps.any()  # refused before the kernel ran


def test_a_valid_state_runs():
    agent, st = _agent_and_state()
    steps, returns = np.zeros((B, 1), np.int32), np.zeros((B, 1))
    agent.run_chunk(st, np.random.default_rng(1).random((T, B, 2, 6)), 1, steps, returns)
    assert (st.cursor == T).all() and (st.t == T).all()  # 8 steps, no Mountain Car episode ends
