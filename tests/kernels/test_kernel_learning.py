"""Mountain Car 2D Watkins Q(lambda) with the SPEC parameters learns within 50 episodes (float64 and float32)."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_mc2d_q_lambda_learns(dtype):
    b, n_ep = 20, 50
    agent = FusedAgent.create("mc2d", make_tiles(14, 10, [-1.2, -0.07], [0.6, 0.07]),
                              AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95, epsilon=0.1),
                              batch=b)
    st = agent.allocate(dtype=dtype, initial_value=-250.0)
    assert st.theta.dtype == dtype and st.theta[0, 0, 0] == np.asarray(-250.0 / 14, dtype)
    rng = np.random.default_rng(0)
    agent.initial_action(st, rng.random((b, 6)))
    steps, rets = np.zeros((b, n_ep), np.int32), np.zeros((b, n_ep))
    while not agent.run_chunk(st, rng.random((2000, b, 2, 6)), n_ep, steps, rets):
        st.cursor[:] = 0
    np.testing.assert_array_equal(rets, -steps)  # reward -1 per step
    first, last = steps[:, :5].mean(), steps[:, 40:].mean()
    assert last < 250 < first, (first, last)
    assert (steps[:, 40:] < 5000).all()
