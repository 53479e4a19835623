"""The fused loop equals the dense numpy oracle of the agent-step contract, step for step."""
from __future__ import annotations

import math

import numpy as np
import pytest
from kernel_reference import RefAgent

from pts_torchrl.envs import CartPoleParams
from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
from pts_torchrl.modules.mappings import kernel_mapping
from pts_torchrl.modules import identity_mapping, mountain_car_3d_to_2d

HEAVY_CART_POLE = CartPoleParams(pole_mass=1.0)

MC3D_TO_2D = kernel_mapping(mountain_car_3d_to_2d(), 2)
CP_IDENTITY = kernel_mapping(identity_mapping(2), 4)

MC = ([-1.2, -0.07], [0.6, 0.07])
MC3 = ([-1.2, -0.07, -1.2, -0.07], [0.6, 0.07, 0.6, 0.07])
TH = 12 * 2 * math.pi / 360
CP = ([-2.4, -6.0, -TH, -6.0], [2.4, 6.0, TH, 6.0])
B = 2


def _mc3d_start():
    return np.array([[-math.pi / 6 + 0.003, 0.0, -math.pi / 6 - 0.002, 0.0], [0.3, 0.03, 0.3, 0.03]])


def make_case(name, rng):
    """(agent, q0, psi0) of one configuration; integer source weights make source ties frequent."""
    if name == "mc2d_q_lambda":
        return FusedAgent.create("mc2d", make_tiles(4, 10, *MC),
                                 AgentOptions("q_lambda", alpha=0.1 / 4, gamma=1.0, lmbda=0.95,
                                              epsilon=0.1, cap=300),
                                 batch=B), -250.0, 1.0
    if name == "cart_pole_sarsa_state_potential":
        return FusedAgent.create("cart_pole", make_tiles(4, 4, *CP, offsets="asymmetric"),
                                 AgentOptions("sarsa_lambda", alpha=0.05 / 4, gamma=0.99, lmbda=0.9,
                                              epsilon=0.05, cap=150, shaping="state", potential_scale=100.0),
                                 batch=B, params=HEAVY_CART_POLE), 0.0, 1.0
    src_mc = make_tiles(3, 4, *MC)
    if name == "mc3d_sarsa_pts_ppr":
        w = rng.integers(-1, 1, size=(B, 3, src_mc.n_features)).astype(np.float64)
        return FusedAgent.create("mc3d", make_tiles(3, 4, *MC3),
                                 AgentOptions("sarsa_lambda", alpha=0.2 / 3, gamma=1.0, lmbda=0.95,
                                              epsilon=0.05, cap=100, shaping="dynamic", beta=0.5 / 3, ppr_decay=0.9),
                                 batch=B, start=_mc3d_start(),
                                 source_weights=w, source_tiles=src_mc, mapping=MC3D_TO_2D), -10.0, 1.0
    if name == "mc3d_q_lambda_static_corrected":
        w = rng.integers(-1, 1, size=(B, 3, src_mc.n_features)).astype(np.float64)
        return FusedAgent.create("mc3d", make_tiles(3, 4, *MC3),
                                 AgentOptions("q_lambda", alpha=0.2 / 3, gamma=1.0, lmbda=0.95,
                                              epsilon=0.1, cap=100, shaping="static", corrected_selection=True),
                                 batch=B, start=_mc3d_start(),
                                 source_weights=w, source_tiles=src_mc, mapping=MC3D_TO_2D), -10.0, 1.0
    cp = make_tiles(3, 4, *CP)
    w = rng.normal(size=(B, 2, cp.n_features))
    return FusedAgent.create("cart_pole", cp,
                             AgentOptions("q_lambda", alpha=0.05 / 3, gamma=1.0, lmbda=0.95, epsilon=0.05,
                                          cap=200, shaping="dynamic", beta=0.5 / 3, ppr_decay=0.95,
                                          corrected_selection=True),
                             batch=B, params=HEAVY_CART_POLE,
                             source_weights=w, source_tiles=cp, mapping=CP_IDENTITY), -1.0, 0.8


CASES = ["mc2d_q_lambda", "cart_pole_sarsa_state_potential", "mc3d_sarsa_pts_ppr", "mc3d_q_lambda_static_corrected",
         "heavy_cp_q_lambda_pts_ppr_corrected"]


@pytest.mark.parametrize("name", CASES)
def test_fused_equals_dense_reference(name):
    rng = np.random.default_rng(CASES.index(name))
    agent, q0, psi0 = make_case(name, rng)
    st = agent.allocate(initial_value=q0, psi0=psi0)
    init = rng.random((B, 6))
    refs = [RefAgent(agent, b, st.theta[b], st.phi[b], psi0, init[b]) for b in range(B)]
    agent.initial_action(st, init)
    assert st.action.tolist() == [r.a for r in refs]
    max_ep = 1000
    steps, rets = np.zeros((B, max_ep), np.int32), np.zeros((B, max_ep))
    for _ in range(3):
        draws = rng.random((400, B, 2, 6))
        st.cursor[:] = 0
        agent.run_chunk(st, draws, max_ep, steps, rets)
        theta, phi = agent.exact_weights(st)  # the raw tables plus the traces' pending updates
        for b, ref in enumerate(refs):
            for row in draws[:, b]:
                ref.step(row)
            n = len(ref.steps)
            assert st.episodes[b] == n
            assert steps[b, :n].tolist() == ref.steps
            np.testing.assert_array_equal(rets[b, :n], ref.returns)
            assert st.action[b] == ref.a and st.t[b] == ref.t
            np.testing.assert_array_equal(st.state[b], ref.s)
            ref_theta, ref_phi = ref.exact_weights()
            np.testing.assert_array_equal(theta[b], ref_theta)
            if agent.shaping.mode == 1:
                np.testing.assert_array_equal(phi[b], ref_phi)
            assert st.psi[b] == pytest.approx(ref.psi, abs=1e-15)
    assert st.episodes.min() >= 2, "the comparison should cross episode boundaries"
