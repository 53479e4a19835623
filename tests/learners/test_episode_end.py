"""The learner option ``episode_end``: a hand-computed three-step episode under each semantics, both engines.

A chain of four one-hot states ``s_0 -> s_1 -> s_2 -> s_3`` (one feature per state, two actions); the agent
takes action 0 at every step. ``alpha = beta = 0.5``, ``gamma = 1``, ``lambda = 0.5``, Q starts at -1 (PPR's
pessimistic value), Phi at 0. Failure: rewards 0, 0, -1 and ``s_3`` terminal. Cap: rewards 0, 0, 0 and a
cap of 3 steps. The numbers are ``Q(s_i, 0)``, i = 0..3, after the episode (docs/authors_code.md section 5).

Without shaping, framework, failure: steps 1-2 have ``delta = 0 + (-1) - (-1) = 0``; step 3 bootstraps on
``s_3``: ``delta = -1 + (-1) - (-1) = -1`` along ``e(s_0, s_1, s_2) = 0.25, 0.5, 1``: Q = -1.125, -1.25,
-1.5; the end update ``delta_end = 0 - Q(s_3, 0) = +1`` along the decayed ``0.125, 0.25, 0.5`` adds
``0.5 e``: -1.0625, -1.125, -1.25, -1. The Mario code also sets the trace of ``(s_3, 0)`` to 1 before its
end update: ``Q(s_3, 0) = -1 + 0.5 = -0.5``. Under ``standard`` the failing step's target is ``r = -1``
and the cap bootstraps with no end update: every delta is 0.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from pts_torchrl.config import ConfigError, load_config
from pts_torchrl.kernels.agent import LearnerParams
from pts_torchrl.kernels.buffers import allocate_traces
from pts_torchrl.kernels.step import (
    SHAPING_DYNAMIC, SHAPING_NONE, SHAPING_STATE, episode_end_id, shape_and_update, shares_phi_traces,
)
from pts_torchrl.kernels.traces import NOW, materialize_kernel, trial_traces, values
from pts_torchrl.learners import TDLambda
from pts_torchrl.modules import CallableSourcePolicy, LinearQ, PolicyTransferShaping, StatePotentialShaping, identity_mapping
from pts_torchrl.modules.egreedy import is_greedy
from pts_torchrl.trainers import OnlineTrainer
from pts_torchrl.experiments.agent_spec import episode_end_semantics
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

ALPHA = BETA = 0.5
GAMMA, LMBDA = 1.0, 0.5
REWARDS = {"failure": [0.0, 0.0, -1.0], "cap": [0.0, 0.0, 0.0]}
SOURCE = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])  # R_pi(s_i, 0) = 1, 0, 1, 1
POTENTIAL = torch.tensor([4.0, 3.0, 2.0, 1.0])  # a state potential P(s_i) for the static shaping case


class Chain:
    """The four-state chain as a Task of the online loop; ``ending`` is ``failure`` or ``cap``."""

    n_actions = 2

    def __init__(self, ending: str) -> None:
        self.rewards = torch.tensor(REWARDS[ending], dtype=torch.float64)
        self.terminal = ending == "failure"
        self.max_episode_steps = 3 if ending == "cap" else None

    def initial(self):
        return torch.zeros(1, dtype=torch.int64)

    def reset(self, state, mask):
        return torch.where(mask, torch.zeros_like(state), state)

    def step(self, state, action):
        next_state = state + 1
        return next_state, self.rewards[state], (next_state == 3) & self.terminal

    def features(self, state):
        return state[:, None]

    def observation(self, state):
        return state[:, None].to(torch.float64)


class ActionZero(nn.Module):
    """A behaviour that always takes action 0, greedy or not (its flag: ``Q(s', 0) == max Q(s', .)``)."""

    def select(self, values, observation, draws):
        action = torch.zeros(values.shape[0], dtype=torch.int64)
        return action, is_greedy(values, action)

    def end_episodes(self, mask):
        pass


def torch_episode(algorithm, semantics, ending, shaping="none", q_s3_a1=-1.0, threshold=1e-3):
    """``Q(s_i, 0)`` and ``Phi(s_i, 0)`` after one episode on the torch path (OnlineTrainer)."""
    q = LinearQ(1, 2, 4, 1, initial_value=-1.0, dtype=torch.float64)
    q.weight.data[0, 1, 3] = q_s3_a1
    learner = TDLambda(q, algorithm, ALPHA, GAMMA, LMBDA, threshold, semantics)
    module = None
    if shaping == "dynamic":
        source = CallableSourcePolicy(lambda obs: SOURCE[obs[:, 0].long()], 2)
        module = PolicyTransferShaping(source, identity_mapping(2), 1, 4, 1, BETA, GAMMA, LMBDA, dtype=torch.float64,
                                       episode_end=semantics)
    elif shaping == "state":
        module = StatePotentialShaping(lambda obs: POTENTIAL[obs[:, 0].long()].to(torch.float64), GAMMA,
                                       episode_end=semantics, batch_size=1)
    trainer = OnlineTrainer(Chain(ending), q, learner, ActionZero(), module, episodes=1, seed=0)
    log = trainer.run()
    assert log.steps.tolist() == [[3]]
    phi = module.phi.weight[0, 0].tolist() if shaping == "dynamic" else None
    return q.weight[0, 0].tolist(), phi


def fused_episode(algorithm, semantics, ending, shaping="none", q_s3_a1=-1.0, threshold=1e-3):
    """The same episode through the fused kernels' step (:func:`shape_and_update`) on the lazily applied traces, as
    ``_run_trial`` calls it; the exact weights (pending updates materialized into copies)."""
    lp = LearnerParams(algorithm == "sarsa_lambda", ALPHA, GAMMA, LMBDA, 0.0, threshold, False,
                       episode_end_id(semantics))
    mode = {"none": SHAPING_NONE, "dynamic": SHAPING_DYNAMIC, "state": SHAPING_STATE}[shaping]
    shared = shares_phi_traces(mode, lp.sarsa, lp.episode_end)
    w, pw, pot0 = np.full((1, 2, 4), -1.0), np.zeros((1, 2, 4)), np.zeros(1)
    w[0, 1, 3] = q_s3_a1
    tr = allocate_traces(1, 4, 1, GAMMA * LMBDA, threshold, 2 if shared else 1)
    ptr = allocate_traces(1, 4, 1, GAMMA * LMBDA, threshold)
    trb, ptrb = trial_traces(tr, 0), trial_traces(ptr, 0)
    q_next = np.empty(2)
    for i, r in enumerate(REWARDS[ending]):
        x, x_next = np.array([i]), np.array([i + 1])
        done = i == 2
        cont = 0.0 if done and ending == "failure" and semantics == "standard" else 1.0
        values(trb, w[0], 0, x_next, trb.clock[NOW], q_next)
        pot = SOURCE[i].numpy().astype(np.float64) if shaping == "dynamic" else np.full(2, float(POTENTIAL[i]))
        pot_next = np.full(2, float(POTENTIAL[i + 1]))
        shape_and_update(w[0], pw[0], trb, ptrb, x, 0, x_next, 0, r, cont, done, i == 0, q_next[0] == q_next.max(),
                         q_next, pot, pot_next, pot0, mode, BETA, lp)
    theta, phi = w.copy(), pw.copy()
    materialize_kernel(tr, theta, phi if shared else theta)
    if mode == SHAPING_DYNAMIC and not shared:
        materialize_kernel(ptr, phi, phi)
    return theta[0, 0].tolist(), phi[0, 0].tolist() if shaping == "dynamic" else None


ENGINES = [torch_episode, fused_episode]

NO_SHAPING = {  # (semantics, ending): Q(s_0..s_3, 0), Q(lambda) and SARSA(lambda) alike (every a' is greedy)
    ("standard", "failure"): [-1.0, -1.0, -1.0, -1.0],
    ("standard", "cap"): [-1.0, -1.0, -1.0, -1.0],
    ("framework", "failure"): [-1.0625, -1.125, -1.25, -1.0],
    # cap: deltas 0, 0, 0; delta_end = +1 along 0.125, 0.25, 0.5
    ("framework", "cap"): [-0.9375, -0.875, -0.75, -1.0],
    ("mario_code", "failure"): [-1.0625, -1.125, -1.25, -0.5],
    ("mario_code", "cap"): [-0.9375, -0.875, -0.75, -0.5],
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
@pytest.mark.parametrize("semantics, ending", sorted(NO_SHAPING))
def test_three_steps_without_shaping(engine, algorithm, semantics, ending):
    q, _ = engine(algorithm, semantics, ending)
    assert q == NO_SHAPING[semantics, ending]


# Q(s_3, 1) = 0 and the agent still takes action 0 at s_3, so a_3 is not greedy. Watkins bootstraps on
# max Q(s_3, .) = 0 and cuts at step 3: failure delta_3 = -1 + 0 + 1 = 0, cap delta_3 = +1 (Q += 0.5 e =
# 0.125, 0.25, 0.5); the framework's end update then has no trace left, the Mario code's still moves
# (s_3, 0) by 0.5. SARSA bootstraps on Q(s_3, 0) = -1 and keeps its traces: the table above. Standard:
# the failing step's target is r (delta 0), the capped Watkins step bootstraps on 0 (delta +1).
NON_GREEDY = {
    ("q_lambda", "standard", "failure"): [-1.0, -1.0, -1.0, -1.0],
    ("q_lambda", "standard", "cap"): [-0.875, -0.75, -0.5, -1.0],
    ("q_lambda", "framework", "failure"): [-1.0, -1.0, -1.0, -1.0],
    ("q_lambda", "framework", "cap"): [-0.875, -0.75, -0.5, -1.0],
    ("q_lambda", "mario_code", "failure"): [-1.0, -1.0, -1.0, -0.5],
    ("q_lambda", "mario_code", "cap"): [-0.875, -0.75, -0.5, -0.5],
    ("sarsa_lambda", "framework", "failure"): NO_SHAPING["framework", "failure"],
    ("sarsa_lambda", "framework", "cap"): NO_SHAPING["framework", "cap"],
    ("sarsa_lambda", "mario_code", "cap"): NO_SHAPING["mario_code", "cap"],
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("algorithm, semantics, ending", sorted(NON_GREEDY))
def test_a_non_greedy_last_action_separates_q_lambda_from_sarsa(engine, algorithm, semantics, ending):
    q, _ = engine(algorithm, semantics, ending, q_s3_a1=0.0)
    assert q == NON_GREEDY[algorithm, semantics, ending]


# A threshold that leaves L = 2 updates per visit (0.5 >= 0.3 > 0.25), capped episode (deltas 0, 0, 0): the
# authors' decay after step 3 drops e(s_1, 0) = 0.25, so the end update (delta_end = 0 - Q(s_3, 0) = +1) reaches
# (s_2, 0) alone: -1 + 0.5 * 0.5 = -0.75. (The eager port's approximation, the end update along step 3's traces
# times gamma lambda, also moved Q(s_1, 0) by 0.5 * 0.5 * 0.5 to -0.875.) The Mario code also moves (s_3, 0) by 0.5.
THRESHOLD = {
    ("q_lambda", "framework"): [-1.0, -1.0, -0.75, -1.0],
    ("sarsa_lambda", "framework"): [-1.0, -1.0, -0.75, -1.0],
    ("q_lambda", "mario_code"): [-1.0, -1.0, -0.75, -0.5],
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("algorithm, semantics", sorted(THRESHOLD))
def test_the_end_update_skips_what_the_decay_drops(engine, algorithm, semantics):
    q, _ = engine(algorithm, semantics, "cap", threshold=0.3)
    assert q == THRESHOLD[algorithm, semantics]


# Dynamic PTS. Phi, every semantics: step 1 delta_phi = -1 + 0 - 0, Phi(s_0) = -0.5; step 2 delta_phi = 0;
# step 3 delta_phi = -1 + Phi(s_3) - Phi(s_2) = -1 along e_phi = 0.25, 0.5, 1 (bootstrapping on s_3 is 0
# here either way): Phi = -0.625, -0.25, -0.5, 0.
# standard: F = gamma Phi_new(s', a') - Phi_old(s, a) = 0, 0, 0 (F = -Phi_old(s_2) = 0 at the failure): Q stays.
# framework: the first step reads Phi(s_0) after the update: F_1 = 0 - (-0.5) = 0.5, F_2 = F_3 = 0, and
#   F_end = gamma Phi_0 - Phi(s_3, 0) = -0.5. Failure: delta = 0.5, 0, -1 (Q = -0.875, -1.25, -1.5), then
#   delta_end = -0.5 + 1 = 0.5 adds 0.25 e = 0.03125, 0.0625, 0.125. Cap: delta = 0.5, 0, 0 (Q(s_0) = -0.75),
#   delta_end = 0.5.
# mario_code: F as standard without the terminal mask (0, 0, 0), F_end = -Phi(s_3, 0) = 0: the table above.
DYNAMIC = {
    ("standard", "failure"): [-1.0, -1.0, -1.0, -1.0],
    ("standard", "cap"): [-1.0, -1.0, -1.0, -1.0],
    ("framework", "failure"): [-0.84375, -1.1875, -1.375, -1.0],
    ("framework", "cap"): [-0.71875, -0.9375, -0.875, -1.0],
    ("mario_code", "failure"): NO_SHAPING["mario_code", "failure"],
    ("mario_code", "cap"): NO_SHAPING["mario_code", "cap"],
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("algorithm", ["q_lambda", "sarsa_lambda"])
@pytest.mark.parametrize("semantics, ending", sorted(DYNAMIC))
def test_three_steps_with_dynamic_pts(engine, algorithm, semantics, ending):
    q, phi = engine(algorithm, semantics, ending, "dynamic")
    assert q == DYNAMIC[semantics, ending]
    assert phi == [-0.625, -0.25, -0.5, 0.0]


# A state potential P = 4, 3, 2, 1, no terminal mask under the framework: F = -1, -1, -1 on every step,
# P_0 = 4 and F_end = gamma P_0 - P(s_3) = +3 (the dummy state has the episode's first potential).
# Failure: deltas -1, -1, -2 -> Q(s_0) = -1.5 - 0.25 - 0.25 = -2, Q(s_1) = -1.5 - 0.5 = -2, Q(s_2) = -2;
#   delta_end = 3 + 1 = 4 adds 2 e = 0.25, 0.5, 1: -1.75, -1.5, -1.
# Cap: deltas -1, -1, -1 -> Q = -1.875, -1.75, -1.5; delta_end = 4: -1.625, -1.25, -0.5.
# Standard failure: F_3 = 0 - P(s_2) = -2, delta_3 = -1 - 2 + 1 = -2 with no bootstrap: -2, -2, -2;
#   standard cap: deltas -1, -1, -1 and no end update: -1.875, -1.75, -1.5.
STATE = {
    ("standard", "failure"): [-2.0, -2.0, -2.0, -1.0],
    ("standard", "cap"): [-1.875, -1.75, -1.5, -1.0],
    ("framework", "failure"): [-1.75, -1.5, -1.0, -1.0],
    ("framework", "cap"): [-1.625, -1.25, -0.5, -1.0],
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("semantics, ending", sorted(STATE))
def test_three_steps_with_a_state_potential_end_in_the_first_potential(engine, semantics, ending):
    q, _ = engine("q_lambda", semantics, ending, "state")
    assert q == STATE[semantics, ending]


def test_unknown_semantics_name_the_allowed_values():
    q = LinearQ(1, 2, 4, 1)
    with pytest.raises(ValueError, match="'standard', 'framework' or 'mario_code'"):
        TDLambda(q, "q_lambda", ALPHA, GAMMA, LMBDA, 1e-3, "authors")
    with pytest.raises(ValueError, match="episode_end must be one of"):
        episode_end_id("authors")


def test_the_config_option_names_its_values_and_resolves_per_domain():
    with pytest.raises(ConfigError, match="'standard', 'authors_code'"):
        load_config("configs/cart_pole.yaml", "quick", ["target.learner.episode_end=authors"])
    for family, semantics in (("cart_pole", "framework"), ("mountain_car", "framework"), ("mario", "mario_code")):
        cfg = load_config(f"configs/{family}.yaml", "quick", ["source.learner.episode_end=authors_code"])
        assert cfg.target.learner.episode_end == "standard"
        assert episode_end_semantics(cfg.target.learner, cfg.target.env) == "standard"
        assert episode_end_semantics(cfg.source.learner, cfg.source.env) == semantics


@pytest.mark.parametrize("backend", ["torch", "fused"])
def test_authors_code_in_the_config_changes_a_run(backend):
    results = []
    for episode_end in ("standard", "authors_code"):
        cfg = load_config("configs/cart_pole.yaml", "quick", [
            "trials=2", "engine.dtype=float64", f"engine.backend={backend}", "source.features.n_tilings=4",
            "source.features.tiles_per_dim=4", f"source.learner.episode_end={episode_end}"])
        run = make_run(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 3, 5), cfg, None))
        while not run.finished:
            run.advance(60.0)
        results.append(run.results()[2].numpy())
    assert not np.array_equal(*results)
