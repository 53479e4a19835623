"""What PTS does to the learned policy, on a random tabular MDP, against dynamic-programming oracles.

Theory checked here (tabular, lambda = 0). Once Phi has converged to Phi^mu, the SARSA value of -R_pi
under the behaviour mu, ``E[F | s, a] = gamma E[Phi(s', a')] - Phi(s, a) = R_pi(s, a)``
(Harutyunyan et al. 2015, section 4). Hence

* Q-learning on ``r + F`` (target ``max_b Q(s', b)``) converges to ``Q*`` of the reward ``r + R_pi``:
  acting on Q alone (the SPEC's default) is policy invariant only where ``R_pi`` cannot flip an action
  gap; an adversarial source does flip it (Behboudian et al. 2022, "Policy invariant explicit shaping",
  show the same for DPBA);
* SARSA on ``r + F`` converges to ``Q^mu - Phi^mu``; acting on ``Q + Phi`` (``corrected_selection``)
  makes its fixed point that of unshaped SARSA, so the greedy policy is preserved exactly.
"""
from __future__ import annotations

import pytest
import torch
from transfer_mdp import RandomMDP, action_gap, table_source

from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import EpsilonGreedy, LinearQ, PolicyTransferShaping, identity_mapping
from pts_torchrl.trainers.online import OnlineTrainer

GAMMA, TRIALS, STEPS = 0.5, 8, 2000
MDP_SEED = 34  # 6 states, 2 actions: a clear optimal gap, and an adversarial source that flips 4 states


@pytest.fixture(scope="module")
def mdp() -> RandomMDP:
    torch.set_num_threads(1)
    return RandomMDP(MDP_SEED, TRIALS, n_actions=2)


def learn(mdp: RandomMDP, source, algorithm: str, epsilon: float, corrected: bool = False):
    """Q and Phi ``[B, S, A]`` after STEPS agent-steps; step sizes fall linearly (alpha 0.3 -> 0.02, beta 0.3 -> 0.05)."""
    q = LinearQ(TRIALS, mdp.n_actions, mdp.n_features, 1, dtype=torch.float64)
    learner = TDLambda(q, algorithm, alpha=0.3, gamma=GAMMA, lmbda=0.0)
    shaping = None if source is None else PolicyTransferShaping(
        source, identity_mapping(mdp.n_actions), TRIALS, mdp.n_features, 1, beta=0.3, gamma=GAMMA, lmbda=0.0,
        dtype=torch.float64)
    trainer = OnlineTrainer(mdp, q, learner, EpsilonGreedy(epsilon), shaping, episodes=STEPS, seed=1,
                            corrected_selection=corrected)
    for step in range(STEPS):
        fraction = step / STEPS
        learner.alpha = 0.3 * (1 - fraction) + 0.02 * fraction
        if shaping is not None:
            shaping.learner.alpha = 0.3 * (1 - fraction) + 0.05 * fraction
        trainer.step()
    phi = None if shaping is None else shaping.phi.weight[:, :, : mdp.n_states].transpose(1, 2)
    return q.weight[:, :, : mdp.n_states].transpose(1, 2), phi


def adversarial(mdp: RandomMDP):
    """The source that always prefers the worst action of Q*, and its R_pi ``[S, A]``."""
    worst = mdp.optimal_q(GAMMA, sweeps=100).argmin(-1)
    return mdp.onehot_policy(worst), torch.nn.functional.one_hot(worst, mdp.n_actions).to(torch.float64)


def random_source(mdp: RandomMDP):
    table = torch.rand((mdp.n_states, mdp.n_actions), generator=torch.Generator().manual_seed(84), dtype=torch.float64)
    table = table / table.sum(-1, keepdim=True)
    return mdp.table_policy(table), table


def test_unshaped_q_learning_finds_the_optimal_policy(mdp):
    optimal = mdp.optimal_q(GAMMA, sweeps=100)
    assert action_gap(optimal) > 0.4
    q, _ = learn(mdp, None, "q_lambda", epsilon=0.3)
    assert torch.equal(q.argmax(-1), optimal.argmax(-1).expand(TRIALS, -1))


@pytest.mark.parametrize("make_source", [adversarial, random_source], ids=["adversarial", "random"])
def test_pts_q_learning_converges_to_the_optimal_q_of_r_plus_r_pi(mdp, make_source):
    source, r_pi = make_source(mdp)
    target = mdp.optimal_q(GAMMA, r_pi, sweeps=100)
    assert action_gap(target) > 0.15  # the oracle's greedy policy is clear at the learner's noise (~0.05)
    q, _ = learn(mdp, source, "q_lambda", epsilon=0.3)
    assert torch.equal(q.argmax(-1), target.argmax(-1).expand(TRIALS, -1))
    # |Q - Q*(r + R_pi)|: 0.13 seen at the end of the step-size schedule; Q*(r) differs from it by up to |R_pi|/(1-gamma) = 2
    assert float((q.mean(0) - target).abs().max()) < 0.25


def test_q_alone_pts_is_not_policy_invariant_under_adversarial_advice(mdp):
    """The paper's default (act on Q alone) with Q-learning: the adversary's action wins in 4 of 6 states."""
    source, r_pi = adversarial(mdp)
    optimal = mdp.optimal_q(GAMMA, sweeps=100).argmax(-1)
    assert int((mdp.optimal_q(GAMMA, r_pi, sweeps=100).argmax(-1) != optimal).sum()) == 4
    q, _ = learn(mdp, source, "q_lambda", epsilon=0.3)
    assert bool((q.argmax(-1) != optimal).any(-1).all())


def test_corrected_sarsa_pts_keeps_the_policy_of_unshaped_sarsa(mdp):
    """SARSA acting on Q + Phi: Q + Phi -> Q^mu of r alone, whatever the (adversarial) source."""
    source, _ = adversarial(mdp)
    soft = mdp.epsilon_soft_q(GAMMA, 0.1, sweeps=100)
    assert action_gap(soft) > 0.4 and torch.equal(soft.argmax(-1), mdp.optimal_q(GAMMA, sweeps=100).argmax(-1))
    q, phi = learn(mdp, source, "sarsa_lambda", epsilon=0.1, corrected=True)
    assert torch.equal((q + phi).argmax(-1), soft.argmax(-1).expand(TRIALS, -1))
    assert bool((q.argmax(-1) != soft.argmax(-1)).any(-1).all())  # Q alone is biased by -Phi


def test_expected_shaping_converges_to_r_pi_under_a_fixed_behaviour():
    """Harutyunyan et al. 2015, Theorem 1: with a fixed behaviour, the average F per (s, a) tends to R_pi(s, a).

    A 5-state chain (action 1 right, 0 left, 10 % slip; terminal past the right end), behaviour
    right with probability 0.7, a stochastic source ``R_pi``, SARSA(0.5) Phi with gamma 0.9 and beta 0.2
    while Phi converges (burn-in), 0.05 while F is averaged.
    """
    torch.set_num_threads(1)
    trials, steps, burn_in, n_states, gamma = 24, 3000, 1000, 5, 0.9
    generator = torch.Generator().manual_seed(3)
    r_pi = torch.rand((n_states + 1, 2), generator=generator, dtype=torch.float64)
    r_pi = r_pi / r_pi.sum(-1, keepdim=True)
    source = table_source(r_pi)
    pts = PolicyTransferShaping(source, identity_mapping(2), trials, n_states + 1, 1, beta=0.2, gamma=gamma, lmbda=0.5,
                                dtype=torch.float64)

    def behaviour() -> torch.Tensor:
        return (torch.rand(trials, generator=generator) < 0.7).to(torch.int64)

    state, action = torch.zeros(trials, dtype=torch.int64), behaviour()
    total = torch.zeros(trials, n_states, 2, dtype=torch.float64)
    count = torch.zeros(trials, n_states, 2, dtype=torch.float64)
    rows = torch.arange(trials)
    for step in range(steps):
        slip = torch.rand(trials, generator=generator) < 0.1
        move = torch.where(slip, 1 - action, action) * 2 - 1
        next_state = (state + move).clamp(min=0)
        terminated = next_state == n_states
        next_action = behaviour()
        f = pts.shaping(state[:, None], action, state[:, None], next_state[:, None], next_action, next_state[:, None],
                        terminated, terminated)
        if step == burn_in:
            pts.learner.alpha = 0.05
        if step >= burn_in:
            total[rows, state, action] += f
            count[rows, state, action] += 1
        state = torch.where(terminated, 0, next_state)
        action = torch.where(terminated, behaviour(), next_action)
    per_trial = total / count  # every (s, a) is visited in every trial after the burn-in
    mean, error = per_trial.mean(0), per_trial.std(0) / trials ** 0.5
    # Tolerance: 4 standard errors of the mean over independent trials (two-sided p ~ 6e-5 per pair, 10 pairs)
    # plus 0.02 for the O(beta) bias of a constant step size (Phi_t is correlated with the states it visits).
    # The standard error is ~0.016 (F is noisy: Phi ranges over ~4), so an offset of 0.1 would be caught.
    assert float(error.max()) < 0.025
    assert bool(((mean - r_pi[:n_states]).abs() <= 4 * error + 0.02).all()), (mean, r_pi[:n_states])
