"""Single Watkins Q(lambda) and SARSA(lambda) steps of the fused loop, computed by hand.

Set-up (B = 1): Mountain Car 2D, 2 tilings of 10 over (x, v), alpha = 0.1, gamma = 1, lambda = 0.9.
s = (-0.5, 0), a = 2 (Right). Physics: v' = 0.001 - 0.0025 cos(-1.5) = 0.000823.., x' = -0.499177..
Both s and s' have features x = x' = [58, 180] (see test_kernel_tiles.test_hand_computed_features; for s',
z_x = 3.893.., z_v = 5.059.. give the same cells). Weights: w[0] = (1, 2), w[1] = (0.5, 0.5), w[2] = (-1, 0)
on features (58, 180), all else 0, so q' = (3, 1, -1) and Q(x, a) = -1; r = -1.
Live traces before the step: (58, action 0) and (7, action 1), visited one step earlier with nothing applied
yet (the traces' clock at 1, so each trace is gamma lambda = 0.9).
Replacing at (x, a = 2): e[2, 58] = e[2, 180] = 1, e[0, 58] -> 0 (same feature, other action), e[1, 7] stays.
"""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles

GREEDY = [0.0, 0.0, 0.0, 0.9, 0.0, 0.0]  # u_explore = 0.9 >= epsilon: greedy a' = 0 (q' = 3)
EXPLORE = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0]  # u_explore = 0 < epsilon: a' = floor(0.5 * 3) = 1


def one_step(algorithm, u, cap=5000, gamma=1.0):
    agent = FusedAgent.create("mc2d", make_tiles(2, 10, [-1.2, -0.07], [0.6, 0.07]),
                              AgentOptions(algorithm, alpha=0.1, gamma=gamma, lmbda=0.9, epsilon=0.1,
                                           cap=cap),
                              batch=1)
    st = agent.allocate()
    st.theta[0, :, 58] = [1.0, 0.5, -1.0]
    st.theta[0, :, 180] = [2.0, 0.5, 0.0]
    st.action[0] = 2
    tr = st.traces
    tr.clock[0] = [1, 0]  # step 0 done, no cut: its coefficient (sums[0, 0, 0]) is 0
    tr.vis_t[0, [58, 7]], tr.vis_a[0, [58, 7]] = 0, [0, 1]
    tr.ring[0, 0, :] = [58, 7]
    draws = np.array([[[u, u]]], dtype=np.float64)  # [T=1, B=1, 2, 6]
    steps, rets = np.zeros((1, 2), np.int32), np.zeros((1, 2))
    agent.run_chunk(st, draws, 2, steps, rets)
    return st, agent.exact_weights(st)[0], live_traces(tr, gamma * 0.9), steps, rets


def live_traces(tr, gl):
    """``{(f, a): e[a, f]}`` of trial 0's live visits: ``gl^(now - t_f)`` unless a cut came at or after ``t_f``."""
    now, n_cuts = tr.clock[0]
    mask = tr.cut_time.shape[1] - 1
    live = {}
    for f in np.flatnonzero(tr.vis_t[0] >= 0):
        tf = int(tr.vis_t[0, f])
        if tr.cuts_before[0, tf & mask] == n_cuts and now - tf < tr.powers.shape[0]:
            live[(int(f), int(tr.vis_a[0, f]))] = gl ** (now - tf)
    return live


def expect_weights(theta, step):
    """``theta``: the exact weights (raw plus the traces' pending updates)."""
    w = np.zeros_like(theta[0])
    w[:, 58] = [1.0, 0.5, -1.0 + step]  # w[2, 58] += alpha delta * 1; w[0, 58] untouched (trace replaced)
    w[:, 180] = [2.0, 0.5, 0.0 + step]
    w[1, 7] = 0.9 * step  # e[1, 7] = 0.9
    np.testing.assert_allclose(theta[0], w, rtol=0, atol=1e-12)


def test_q_lambda_greedy_step():
    # delta = r + gamma max q' - Q(x, a) = -1 + 3 - (-1) = 3; alpha delta = 0.3. Greedy: decay by 0.9.
    st, theta, live, _, _ = one_step("q_lambda", GREEDY)
    expect_weights(theta, 0.3)
    assert live == pytest.approx({(58, 2): 0.9, (180, 2): 0.9, (7, 1): 0.81})
    assert st.action[0] == 0 and st.t[0] == 1 and st.ret[0] == -1.0


def test_q_lambda_exploratory_step_cuts():
    # a' = 1 is not greedy: the target is still max q' (delta = 3), then Watkins cuts every trace.
    st, theta, live, _, _ = one_step("q_lambda", EXPLORE)
    expect_weights(theta, 0.3)
    assert live == {}
    assert st.action[0] == 1


def test_sarsa_lambda_step():
    # delta = r + gamma q'[a'] - Q(x, a) = -1 + q'[1] + 1 = -1 + 1 + 1 = 1; alpha delta = 0.1; no cut.
    st, theta, live, _, _ = one_step("sarsa_lambda", EXPLORE)
    expect_weights(theta, 0.1)
    assert live == pytest.approx({(58, 2): 0.9, (180, 2): 0.9, (7, 1): 0.81})
    assert st.action[0] == 1


def test_truncation_bootstraps_and_resets():
    # cap = 1: the step is a truncation: delta = -1 + 3 + 1 = 3 as above (bootstrap from s'), traces cleared,
    # episode 0 recorded (1 step, return -1), the copy back at (-0.5, 0) with a' chosen there by row slot 1.
    st, theta, live, steps, rets = one_step("q_lambda", GREEDY, cap=1)
    expect_weights(theta, 0.3)
    assert live == {} and st.episodes[0] == 1 and steps[0, 0] == 1 and rets[0, 0] == -1.0
    assert st.state[0].tolist() == [-0.5, 0.0] and st.t[0] == 0 and st.ret[0] == 0.0
    assert st.action[0] == 0  # at s0 = s the new weights give Q = (3, 1, -0.7): greedy 0
