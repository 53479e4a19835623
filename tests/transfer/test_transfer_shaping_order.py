"""The PTS step order of SPEC section 1, by hand; static PTS; PTS beside a non-linear Q head."""
from __future__ import annotations

import torch
from torch import nn
from transfer_mdp import RandomMDP, table_source

from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import LinearQ, PolicyTransferShaping, epsilon_greedy, identity_mapping

# Source preferences: state 0 -> action 1, state 1 -> action 0; state 2 is terminal.
SOURCE = table_source(torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]]))
BETA, GAMMA, LMBDA = 0.5, 0.9, 0.5


def pts_step(pts, s, a, s_next, a_next, terminated):
    x, x_next = torch.tensor(s)[:, None], torch.tensor(s_next)[:, None]
    done = torch.tensor(terminated)
    return pts.shaping(x, torch.tensor(a), x, x_next, torch.tensor(a_next), x_next, done, done)


def test_pts_update_order_by_hand():
    """Two steps of two trials, beta 0.5, gamma 0.9, lambda 0.5, Phi starting at 0.

    Trial 0: (0, 1) -> (0, 1) [self-loop], then (0, 1) -> terminal.
      step 1: Phi_t(0,1) = 0; delta = -R_pi(0,1) + gamma Phi(0,1) - Phi_t(0,1) = -1; Phi(0,1) = -0.5;
              F = gamma Phi_{t+1}(0,1) - Phi_t(0,1) = -0.45 (with the Phi read before the update: 0).
      step 2: Phi_t(0,1) = -0.5; trace of (0,1) replaced by 1 (not 1 + 0.45); delta = -1 + 0 + 0.5 = -0.5;
              Phi(0,1) = -0.75; terminal: F = -Phi_t(0,1) = 0.5, whatever Phi(terminal, .) holds.
    Trial 1: (0, 1) -> (1, 0), then (1, 0) -> terminal.
      step 1: delta = -1; Phi(0,1) = -0.5; F = gamma Phi(1,0) - 0 = 0.
      step 2: delta = -R_pi(1,0) - Phi_t(1,0) = -1; Phi(1,0) = -0.5; Phi(0,1) += beta delta (gamma lambda) = -0.725;
              F = -Phi_t(1,0) = 0.
    """
    pts = PolicyTransferShaping(SOURCE, identity_mapping(2), 2, n_features=3, n_active=1, beta=BETA, gamma=GAMMA,
                                lmbda=LMBDA, dtype=torch.float64)
    pts.phi.weight[:, :, 2] = 7.0  # a terminal potential that must be ignored
    f1 = pts_step(pts, [0, 0], [1, 1], [0, 1], [1, 0], [False, False])
    assert torch.allclose(f1, torch.tensor([-0.45, 0.0], dtype=torch.float64), atol=1e-12)
    assert pts.phi.exact_weight()[:, 1, 0].tolist() == [-0.5, -0.5]
    f2 = pts_step(pts, [0, 1], [1, 0], [2, 2], [0, 1], [True, True])
    assert torch.allclose(f2, torch.tensor([0.5, 0.0], dtype=torch.float64), atol=1e-12)
    assert torch.allclose(pts.phi.exact_weight()[:, 1, 0], torch.tensor([-0.75, -0.725], dtype=torch.float64), atol=1e-12)
    assert torch.allclose(pts.phi.exact_weight()[:, 0, 1], torch.tensor([0.0, -0.5], dtype=torch.float64), atol=1e-12)


def test_static_pts_is_the_difference_of_r_pi():
    """Static PTS (the paper's Eq. 2): F = gamma R_pi(s', a') - R_pi(s, a), and -R_pi(s, a) at a terminal s'."""
    n = 200
    generator = torch.Generator().manual_seed(0)
    table = torch.rand((5, 3), generator=generator, dtype=torch.float64)
    table /= table.sum(-1, keepdim=True)
    pts = PolicyTransferShaping(table_source(table), identity_mapping(3), n, 5, 1, beta=0.1, gamma=GAMMA, lmbda=0.0,
                                static=True)
    s, s_next = torch.randint(5, (2, n, 1), generator=generator)
    a, a_next = torch.randint(3, (2, n), generator=generator)
    terminated = torch.rand(n, generator=generator) < 0.3
    f = pts.shaping(s, a, s, s_next, a_next, s_next, terminated, terminated)
    expected = GAMMA * (~terminated) * table[s_next[:, 0], a_next] - table[s[:, 0], a]
    assert torch.allclose(f, expected, atol=1e-12) and bool(terminated.any())
    assert pts.phi is None and pts.learner is None  # the static potential has no table to learn


def test_pts_is_the_same_beside_an_mlp_q_head():
    """PTS reads only transitions: beside an MLP Q trained by semi-gradient TD on r + F, F equals the F of a
    second PTS beside a LinearQ learner that is fed the same transitions."""
    torch.manual_seed(0)
    torch.set_num_threads(1)
    trials, steps, epsilon = 4, 300, 0.2
    mdp = RandomMDP(5, trials, n_actions=3)
    source = table_source(torch.rand((mdp.n_features, 3), generator=torch.Generator().manual_seed(1)))
    make_pts = lambda: PolicyTransferShaping(source, identity_mapping(3), trials, mdp.n_features, 1,  # noqa: E731
                                             beta=0.2, gamma=GAMMA, lmbda=0.8, dtype=torch.float64)
    pts_mlp, pts_linear = make_pts(), make_pts()
    mlp = nn.Sequential(nn.Linear(mdp.n_features, 16), nn.Tanh(), nn.Linear(16, 3)).double()
    initial = [p.detach().clone() for p in mlp.parameters()]
    optimiser = torch.optim.SGD(mlp.parameters(), lr=0.05)
    q = LinearQ(trials, 3, mdp.n_features, 1, dtype=torch.float64)
    learner = TDLambda(q, "q_lambda", alpha=0.1, gamma=GAMMA, lmbda=0.8)
    onehot = lambda state: nn.functional.one_hot(state, mdp.n_features).double()  # noqa: E731
    draws = torch.Generator().manual_seed(2)
    state = mdp.initial()
    action, _ = epsilon_greedy(mlp(onehot(state)).detach(), torch.rand((trials, 6), generator=draws, dtype=torch.float64), epsilon)
    for _ in range(steps):
        next_state, reward, terminated = mdp.step(state, action)
        next_values = mlp(onehot(next_state)).detach()
        next_action, next_greedy = epsilon_greedy(next_values, torch.rand((trials, 6), generator=draws, dtype=torch.float64), epsilon)
        transition = (mdp.features(state), action, mdp.observation(state), mdp.features(next_state), next_action,
                      mdp.observation(next_state), terminated, terminated)
        f = pts_mlp.shaping(*transition)
        target = reward + f + GAMMA * (~terminated) * next_values.max(-1).values
        loss = (mlp(onehot(state)).gather(1, action[:, None]).squeeze(1) - target).pow(2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        f_linear = pts_linear.shaping(*transition)
        learner.update(mdp.features(state), action, reward + f_linear, q.values(mdp.features(next_state)), next_action,
                       next_greedy, terminated, terminated)
        assert torch.equal(f, f_linear)
        restart = mdp.reset(next_state, terminated)
        first, _ = epsilon_greedy(mlp(onehot(restart)).detach(), torch.rand((trials, 6), generator=draws, dtype=torch.float64), epsilon)
        state, action = restart, torch.where(terminated, first, next_action)
    assert torch.equal(pts_mlp.phi.exact_weight(), pts_linear.phi.exact_weight()) and bool(pts_mlp.phi.exact_weight().any())
    assert any(not torch.equal(p, p0) for p, p0 in zip(mlp.parameters(), initial))


def test_the_state_potential_at_a_terminal_step_is_minus_phi_of_s():
    """F = gamma Phi(s') - Phi(s) on a continuing step, F = -Phi(s) when s' is terminal (Phi(terminal) = 0)."""
    from pts_torchrl.modules import StatePotentialShaping
    from pts_torchrl.modules.shaping import cart_pole_angle_potential

    shaping = StatePotentialShaping(cart_pole_angle_potential(100.0), gamma=0.9)
    obs = torch.tensor([[0.0, 0.0, 0.1, 0.0], [0.0, 0.0, -0.2, 0.0]], dtype=torch.float64)
    next_obs = torch.tensor([[0.0, 0.0, 0.15, 0.0], [0.0, 0.0, -0.25, 0.0]], dtype=torch.float64)
    f = shaping.shaping(obs, next_obs, torch.tensor([False, True]))
    phi = 100.0 * (torch.pi - obs[:, 2].abs())
    assert f[0].item() == 0.9 * 100.0 * (torch.pi - 0.15) - phi[0].item()
    assert f[1].item() == -phi[1].item()
