"""A batch of B trials equals B single-trial runs; PPR and R_pi behave as specified."""
from __future__ import annotations

import math

import numpy as np
import pytest
from kernel_reference import q_values, ref_features

from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
from pts_torchrl.modules.mappings import kernel_mapping
from pts_torchrl.kernels.behaviour import r_pi_all as _r_pi_all
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.sources import TiledScratch, TiledSource
from pts_torchrl.modules import mountain_car_3d_to_2d

MC3D_TO_2D = kernel_mapping(mountain_car_3d_to_2d(), 2)

MC = ([-1.2, -0.07], [0.6, 0.07])
MC3 = ([-1.2, -0.07, -1.2, -0.07], [0.6, 0.07, 0.6, 0.07])
SRC_TILES = make_tiles(4, 10, *MC)


def mc3d_agent(batch, source_w, start, *, epsilon=0.05, ppr_decay=0.99, cap=4000):
    return FusedAgent.create("mc3d", make_tiles(4, 6, *MC3),
                             AgentOptions("sarsa_lambda", alpha=0.2 / 4, gamma=1.0, lmbda=0.95,
                                          epsilon=epsilon, cap=cap, shaping="dynamic", beta=0.5 / 4,
                                          ppr_decay=ppr_decay),
                             batch=batch, start=start,
                             source_weights=source_w, source_tiles=SRC_TILES, mapping=MC3D_TO_2D)


def run(agent, draws0, chunks, q0=-50.0, max_ep=50, psi0=1.0):
    st = agent.allocate(initial_value=q0, psi0=psi0)
    agent.initial_action(st, draws0)
    steps, rets = np.zeros((agent.batch, max_ep), np.int32), np.zeros((agent.batch, max_ep))
    for draws in chunks:
        st.cursor[:] = 0
        agent.run_chunk(st, draws, max_ep, steps, rets)
    return st, steps, rets


def test_batch_equals_single_runs():
    rng = np.random.default_rng(0)
    b = 3
    w = rng.normal(size=(b, 3, SRC_TILES.n_features))
    start = np.zeros((b, 4))
    start[:, 0] = start[:, 2] = -math.pi / 6 + rng.uniform(-0.005, 0.005, b)
    draws0 = rng.random((b, 6))
    chunks = [rng.random((700, b, 2, 6)) for _ in range(3)]
    st, steps, rets = run(mc3d_agent(b, w, start, cap=300), draws0, chunks)
    assert st.episodes.min() >= 2
    for i in range(b):
        one, s1, r1 = run(mc3d_agent(1, w[i:i + 1].copy(), start[i:i + 1].copy(), cap=300), draws0[i:i + 1].copy(),
                          [np.ascontiguousarray(c[:, i:i + 1]) for c in chunks])
        np.testing.assert_array_equal(one.theta[0], st.theta[i])
        np.testing.assert_array_equal(one.phi[0], st.phi[i])
        np.testing.assert_array_equal(s1[0], steps[i])
        np.testing.assert_array_equal(r1[0], rets[i])
        assert one.psi[0] == st.psi[i] and one.action[0] == st.action[i]


def _source_q(w, s_src):
    t = SRC_TILES
    return q_values(w, ref_features(s_src, t.n_tilings, t.n, t.lows, t.highs, t.offsets))


@pytest.mark.parametrize("psi0", [1.0, 0.0])
def test_ppr_reuses_with_probability_psi(psi0):
    """psi = 1: every action is rho_A(pi_src(chi_S(s))); psi = 0: never (epsilon = 1 makes it uniform)."""
    rng = np.random.default_rng(1)
    w = rng.normal(size=(1, 3, SRC_TILES.n_features))
    agent = mc3d_agent(1, w, None, epsilon=1.0, ppr_decay=1.0)
    st = agent.allocate(initial_value=-50.0, psi0=psi0)
    agent.initial_action(st, rng.random((1, 6)))
    steps, rets = np.zeros((1, 5), np.int32), np.zeros((1, 5))
    chi_a = np.array([1, 0, 2, 0, 2])
    for _ in range(300):  # one row per call, so each chosen action can be checked (no episode ends)
        draws = rng.random((1, 1, 2, 6))
        st.cursor[:] = 0
        agent.run_chunk(st, draws, 5, steps, rets)
        s, u, a = st.state[0], draws[0, 0, 0], int(st.action[0])
        if psi0 == 1.0:
            dims = [(0, 1), (2, 3)][0 if u[1] < 0.5 else 1]
            q = _source_q(w[0], s[list(dims)])
            a_src = int(np.argmax(q))
            assert chi_a[a] == a_src  # a mapped image of the source's greedy action
            expected = {0: [1, 3], 1: [0, 0], 2: [2, 4]}[a_src][0 if u[2] < 0.5 else 1]
            assert a == expected
        else:
            assert a == math.floor(u[4] * 5)


def test_psi_decays_once_per_episode_per_trial():
    rng = np.random.default_rng(2)
    w = rng.normal(size=(2, 3, SRC_TILES.n_features))
    start = np.array([[-math.pi / 6, 0.0, -math.pi / 6, 0.0], [0.3, 0.03, 0.3, 0.03]])  # trial 1 ends in ~7 steps
    st, steps, _ = run(mc3d_agent(2, w, start, cap=40, ppr_decay=0.9), rng.random((2, 6)),
                       [rng.random((300, 2, 2, 6))], max_ep=100)
    assert st.episodes[1] > 2 * st.episodes[0] > 0
    np.testing.assert_allclose(st.psi, 0.9 ** st.episodes.astype(float), rtol=1e-12)


@leaf
def r_pi_all(src, w_src, obs, sc, out):
    """The protocol function, called from Python."""
    _r_pi_all(src, w_src, obs, sc, out)


def test_r_pi_takes_values_0_half_1():
    rng = np.random.default_rng(3)
    m = MC3D_TO_2D
    seen = set()
    for trial in range(4):
        w = rng.normal(size=(1, 3, SRC_TILES.n_features)) if trial else np.zeros((1, 3, SRC_TILES.n_features))
        src = TiledSource(w, SRC_TILES, *m)
        sc = TiledScratch(np.empty(2), np.empty(SRC_TILES.n_tilings, np.int64), np.empty(3))
        out = np.empty(5)
        for _ in range(300):
            s = rng.uniform(MC3[0], MC3[1])
            r_pi_all(src, w[0], s, sc, out)
            seen.update(out.tolist())
            # Neutral maps to Neutral under both alternatives; a 2D action and its two 3D images agree.
            qx = _source_q(w[0], s[[0, 1]])
            qy = _source_q(w[0], s[[2, 3]])
            g = lambda q, a: float(q[a] == q.max())  # noqa: E731
            expect = [(g(qx, m.chi_a[a]) + g(qy, m.chi_a[a])) / 2 for a in range(5)]
            assert out.tolist() == expect
        if trial == 0:
            assert out.tolist() == [1.0] * 5  # all-zero source Q: every action ties, every action greedy
    assert seen == {0.0, 0.5, 1.0}
