"""The neural path: a batched MLP Q head, semi-gradient TD, and PTS/PPR beside it in the online loop."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch
from torch import nn

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.learners import SemiGradientTD
from pts_torchrl.modules import (
    BatchedMLPQ, CallableSourcePolicy, EpsilonGreedy, PolicyReuse, PolicyTransferShaping, TileCoder, identity_mapping,
)
from pts_torchrl.trainers import ClassicControlTask, OnlineTrainer

RANGES = [(-2.4, 2.4), (-6.0, 6.0), (-0.21, 0.21), (-6.0, 6.0)]


def mlp_q(batch: int, seed: int = 0, dtype=torch.float64) -> BatchedMLPQ:
    return BatchedMLPQ(batch, 4, 2, hidden=(8, 8), ranges=RANGES, dtype=dtype, generator=torch.Generator().manual_seed(seed))


def trial_network(q: BatchedMLPQ, b: int) -> nn.Sequential:
    """Trial ``b`` of ``q`` as a plain ``nn.Sequential`` of ``nn.Linear`` and ``nn.Tanh`` (the reference)."""
    layers = []
    for weight, bias in zip(q.weights, q.biases):
        linear = nn.Linear(weight.shape[1], weight.shape[2]).double()
        linear.weight.data.copy_(weight[b].T)
        linear.bias.data.copy_(bias[b])
        layers += [linear, nn.Tanh()]
    return nn.Sequential(*layers[:-1])


def scaled(observation: torch.Tensor) -> torch.Tensor:
    low, high = torch.tensor(RANGES, dtype=torch.float64).T
    return 2 * (observation - low) / (high - low) - 1


def random_transitions(n: int, batch: int, generator: torch.Generator):
    for _ in range(n):
        s = torch.randn((batch, 4), generator=generator, dtype=torch.float64)
        s_next = torch.randn((batch, 4), generator=generator, dtype=torch.float64)
        a = torch.randint(0, 2, (batch,), generator=generator)
        a_next = torch.randint(0, 2, (batch,), generator=generator)
        r = -(torch.rand(batch, generator=generator, dtype=torch.float64) < 0.2).double()
        terminated = r < 0
        yield s, a, r, s_next, a_next, terminated


def test_each_trial_is_the_plain_mlp_of_its_slice():
    q, obs = mlp_q(5), torch.randn(5, 4, dtype=torch.float64)
    expected = torch.stack([trial_network(q, b)(scaled(obs[b])) for b in range(5)])
    torch.testing.assert_close(q.values(obs), expected)
    with pytest.raises(ValueError, match=r"observations must be \[5, \*rest, 4\], got \[5, 3\]"):
        q.values(obs[:, :3])


@pytest.mark.parametrize("algorithm", ["q_learning", "sarsa"])
def test_an_sgd_step_is_theta_plus_alpha_delta_grad_q(algorithm):
    alpha, gamma, generator = 0.05, 0.9, torch.Generator().manual_seed(1)
    q = mlp_q(3)
    learner = SemiGradientTD(q, algorithm, gamma, optimizer=lambda p: torch.optim.SGD(p, lr=alpha))
    references = [trial_network(q, b) for b in range(3)]
    for s, a, r, s_next, a_next, terminated in random_transitions(5, 3, generator):
        next_values = q.values(s_next).detach()
        learner.update(s, a, r, next_values, a_next, torch.ones(3, dtype=torch.bool), terminated, terminated)
        for b, net in enumerate(references):
            q_next = net(scaled(s_next[b])).detach()
            bootstrap = q_next.max() if algorithm == "q_learning" else q_next[a_next[b]]
            q_sa = net(scaled(s[b]))[a[b]]
            delta = r[b] + gamma * (0.0 if terminated[b] else bootstrap) - q_sa
            grads = torch.autograd.grad(q_sa, list(net.parameters()))
            with torch.no_grad():
                for p, g in zip(net.parameters(), grads):
                    p += alpha * delta.detach() * g
    for b, net in enumerate(references):
        torch.testing.assert_close(q.values(s)[b], net(scaled(s[b])))


def test_trials_in_one_batch_learn_as_separate_runs_and_inactive_ones_do_not_learn():
    generator = torch.Generator().manual_seed(2)
    transitions = list(random_transitions(30, 3, generator))
    batched = mlp_q(3)
    singles = [mlp_q(1) for _ in range(3)]
    for b, single in enumerate(singles):
        for p, p_batch in zip(single.parameters(), batched.parameters()):
            p.data.copy_(p_batch.data[b:b + 1])
    frozen = [p.detach().clone()[2] for p in batched.parameters()]
    learn = [SemiGradientTD(q, "q_learning", 0.99) for q in (batched, *singles)]  # Adam, lr 1e-3
    active = torch.tensor([True, True, False])
    for s, a, r, s_next, a_next, terminated in transitions:
        learn[0].update(s, a, r, batched.values(s_next).detach(), a_next, terminated, terminated, terminated, active)
        for b in range(2):
            one = slice(b, b + 1)
            learn[1 + b].update(s[one], a[one], r[one], singles[b].values(s_next[one]).detach(), a_next[one],
                                terminated[one], terminated[one], terminated[one])
    for b in range(2):
        torch.testing.assert_close(batched.values(s)[b], singles[b].values(s[b:b + 1])[0])
    assert all(torch.equal(p[2], p0) for p, p0 in zip(batched.parameters(), frozen))


def test_pts_with_its_own_encoder_equals_pts_given_the_features():
    coder = TileCoder(4, 4, RANGES)
    source = CallableSourcePolicy(lambda obs: torch.softmax(obs[:, :2], -1), 2)

    def pts(encoder):
        return PolicyTransferShaping(source, identity_mapping(2), 3, coder.n_features, coder.n_tilings, 0.1, 0.99, 0.9,
                                     encoder=encoder, dtype=torch.float64)

    own, given, generator = pts(coder), pts(None), torch.Generator().manual_seed(3)
    no_features = torch.zeros(3, 0, dtype=torch.int64)
    for s, a, _, s_next, a_next, terminated in random_transitions(20, 3, generator):
        f_own = own.shaping(no_features, a, s, no_features, a_next, s_next, terminated, terminated)
        f_given = given.shaping(coder.indices(s), a, s, coder.indices(s_next), a_next, s_next, terminated, terminated)
        torch.testing.assert_close(f_own, f_given)
    assert torch.equal(own.phi.weight, given.phi.weight) and bool(own.phi.weight.any())
    torch.testing.assert_close(own.potential(no_features, s), given.potential(coder.indices(s), s))


def neural_trainer(method: str, seed: int, corrected: bool = False) -> OnlineTrainer:
    env = CartPoleEnv(batch_size=4, seed=seed + 1, dtype=torch.float64, pole_mass=1.0, max_episode_steps=60)
    q = mlp_q(4, seed)
    coder = TileCoder(4, 4, RANGES)
    source = CallableSourcePolicy(lambda obs: torch.stack([obs[:, 2] < 0, obs[:, 2] >= 0], -1).double(), 2)
    behaviour = PolicyReuse(source, identity_mapping(2), 4, 0.05, 1.0, 0.9) if "ppr" in method else EpsilonGreedy(0.05)
    shaping = None
    if "pts" in method:
        shaping = PolicyTransferShaping(source, identity_mapping(2), 4, coder.n_features, coder.n_tilings, 0.1, 0.99,
                                        0.9, encoder=coder, dtype=torch.float64)
    return OnlineTrainer(ClassicControlTask(env), q, SemiGradientTD(q, "q_learning", 0.99), behaviour, shaping,
                         episodes=6, seed=seed, corrected_selection=corrected)


@pytest.mark.parametrize("method, corrected", [("base", False), ("pts+ppr", False), ("pts", True)])
def test_the_online_loop_drives_a_neural_q_with_pts_and_ppr_deterministically(method, corrected):
    first, again, other = (neural_trainer(method, seed, corrected).run() for seed in (0, 0, 1))
    assert torch.equal(first.steps, again.steps) and torch.equal(first.returns, again.returns)
    assert not torch.equal(first.steps, other.steps)
    assert ((first.steps >= 1) & (first.steps <= 60)).all()


def test_a_neural_trainer_resumes_from_its_state_dict_with_the_optimiser():
    reference = neural_trainer("pts", 0)
    for _ in range(150):
        reference.step()
    interrupted = neural_trainer("pts", 0)
    for _ in range(70):
        interrupted.step()
    resumed = neural_trainer("pts", 0)
    resumed.load_state_dict(interrupted.state_dict())
    resumed.draws.load_state_dict(interrupted.draws.state_dict())
    resumed.state, resumed.features, resumed.action = interrupted.state, interrupted.features, interrupted.action
    resumed.task.env.generator.set_state(interrupted.task.env.generator.get_state())
    for _ in range(80):
        resumed.step()
    assert torch.equal(resumed.q.weights[0], reference.q.weights[0])
    assert torch.equal(resumed.steps, reference.steps)


@pytest.mark.slow
def test_pts_lets_a_neural_q_learn_heavy_cart_pole_from_a_learned_cart_pole_policy(monkeypatch):
    """examples/neural_q_transfer.py with 4 trials: base stays near 20 steps, PTS climbs past 100 (seed 0)."""
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[2] / "examples"))
    from neural_q_transfer import learn_source, run_method

    torch.set_num_threads(1)
    source = learn_source(trials=4, episodes=50)
    base, pts = (run_method(method, source, episodes=100).steps.double() for method in ("base", "pts"))
    assert pts[:, -30:].mean() > 3 * base[:, -30:].mean()
