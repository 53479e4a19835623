"""Mario end to end: the torch path (MarioTask + OnlineTrainer) equals the fused Mario kernel; learning; chi_S."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.envs.mario import MarioEnv, mario_source_state
from pts_torchrl.envs.mario.abstraction import N_STATES
from pts_torchrl.kernels.mario_game import _row, mario_arrays, state_index
from pts_torchrl.learners.td_lambda import TDLambda
from pts_torchrl.modules import LinearQ, PolicyReuse, PolicyTransferShaping, TabularEncoder
from pts_torchrl.modules.mappings import mario_drop_enemies
from pts_torchrl.modules.source_policy import GreedySourcePolicy
from pts_torchrl.trainers.checkpoint import load_checkpoint, save_atomic
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.experiment import Experiment
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.mario_fused_run import MarioFusedRun
from pts_torchrl.trainers.mario_task import MarioTask
from pts_torchrl.trainers.online import OnlineTrainer
from pts_torchrl.experiments.runs import TorchRun
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

SHORT = ["source.env.level.length=40", "target.env.level.length=40"]


def tiny(*overrides: str):
    return load_config("configs/mario.yaml", "quick", ["trials=3", "checkpoint_every_s=0", *SHORT, *overrides])


def run_experiment(cfg, out) -> str:
    experiment = Experiment(cfg, out)
    experiment.write_header()
    return experiment.run().read_text()


@pytest.mark.slow  # CI: about 45 s; test_option_space_equality covers every Mario option on both engines
def test_fused_and_torch_paths_write_identical_mario_results(tmp_path):
    torch.set_num_threads(1)
    overrides = ["source.episodes=4", "transfer.source_episodes=[4]", "target.episodes=3",
                 "source.env.max_episode_steps=150", "target.env.max_episode_steps=250", "engine.chunk_steps=64",
                 "transfer.ppr.decay=0.5"]
    fused = run_experiment(tiny(*overrides, "engine.backend=fused"), tmp_path / "fused")
    plain = run_experiment(tiny(*overrides, "engine.backend=torch"), tmp_path / "torch")
    assert fused == plain
    header, *rows = [line.split(",") for line in fused.splitlines()]
    assert header == ["experiment", "phase", "source_episodes", "method", "trial", "episode", "steps", "return"]
    assert len(rows) == 3 * 4 + 4 * 3 * 3
    assert {r[3] for r in rows if r[1] == "target"} == {"base", "ppr", "pts", "pts+ppr"}
    assert len({(r[6], r[7]) for r in rows}) > 2  # not every episode is the same time-out


def test_mario_runs_see_enemies_and_both_paths_learn_the_same_weights():
    """PTS+PPR on the level with enemies: states with an enemy near are visited; Q and Phi equal on both paths."""
    torch.set_num_threads(1)
    cfg = tiny("target.env.max_episode_steps=200", "engine.chunk_steps=50", "transfer.ppr.decay=0.6")
    g = torch.Generator().manual_seed(3)
    source = torch.randn((3, 12, N_STATES), generator=g, dtype=torch.float64).round(decimals=1)
    setup = RunSetup(cfg.target, cfg.target_learner("pts+ppr"), RunSpec("target", 10, "pts+ppr", 11, 3), cfg, source)
    plain, fused = TorchRun(describe(setup)), MarioFusedRun(describe(setup))
    for run in (plain, fused):
        while not run.finished:
            run.advance(10.0)
    for got, want in zip(fused.results(), plain.results()):
        assert np.array_equal(np.asarray(got), np.asarray(want))
    phi = plain.trainer.shaping.phi.weight
    assert torch.equal(torch.from_numpy(fused.agent.exact_weights(fused.state)[1]), phi)
    visited = phi.abs().sum(1).nonzero()[:, 1]
    assert bool((visited % 442 != 441).any()), "no state with an enemy in view was visited"


def test_the_torch_and_numba_game_steps_give_the_same_torch_path_run():
    torch.set_num_threads(1)
    env = MarioEnv(batch_size=2, level_length=40, time_limit=80)

    def run(backend: str):
        task = MarioTask(env, backend=backend)
        q = LinearQ(2, 12, N_STATES, 1, 0.0, dtype=torch.float64)
        learner = TDLambda(q, "q_lambda", 0.01, 0.9, 0.5)
        source = GreedySourcePolicy(TabularEncoder(N_STATES), LinearQ(2, 12, N_STATES, 1, dtype=torch.float64))
        source.q.weight.copy_(torch.randn((2, 12, N_STATES), generator=torch.Generator().manual_seed(0)).double())
        behaviour = PolicyReuse(source, mario_drop_enemies(), 2, 0.05, 1.0, 0.5)
        shaping = PolicyTransferShaping(source, mario_drop_enemies(), 2, N_STATES, 1, 0.05, 0.9, 0.5, dtype=torch.float64)
        trainer = OnlineTrainer(task, q, learner, behaviour, shaping, episodes=2, seed=5, chunk_steps=32)
        trainer.run()
        return trainer.steps, trainer.returns, q.weight

    for got, want in zip(run("torch"), run("numba")):
        assert torch.equal(got, want)


def test_the_fused_state_index_equals_the_abstraction():
    env = MarioEnv(batch_size=6, level_length=40)
    task = MarioTask(env, backend="torch")
    state = task.initial()
    g = torch.Generator().manual_seed(1)
    rightwards = torch.tensor([2, 5, 8, 11, 5, 2])
    seen = set()
    for _ in range(150):
        explore = torch.randint(0, 12, (6,), generator=g)
        state, _, terminated = task.step(state, torch.where(torch.rand(6, generator=g) < 0.3, explore, rightwards))
        state = task.reset(state, terminated)
        want = task.state_index(state)
        arrays = mario_arrays(state)
        got = [state_index(*(getattr(_row(arrays, b), k) for k in
                             ("x", "y", "alive", "awake", "facing", "on_ground", "may_jump", "can_shoot", "mode")),
                           env.params.max_fireballs) for b in range(6)]
        assert got == want.tolist()
        seen.update(got)
    assert any(s % 442 != 441 for s in seen)


def test_mario_mapping_r_pi_is_the_source_policy_at_the_enemy_free_state():
    mapping = mario_drop_enemies()
    assert mapping.action_map.tolist() == list(range(12)) and mapping.reuse_actions[:, 0].tolist() == list(range(12))
    states = torch.tensor([[0], [441], [442 * 5 + 17], [442 * 15 + 3], [7071]])
    assert mapping.state_maps[0](states).squeeze(1).tolist() == [mario_source_state(int(s)) for s in states]
    q = LinearQ(5, 12, N_STATES, 1, dtype=torch.float64)
    g = torch.Generator().manual_seed(2)
    q.weight.copy_(torch.randint(0, 3, (5, 12, N_STATES), generator=g).double())  # many ties
    source = GreedySourcePolicy(TabularEncoder(N_STATES), q)
    pts = PolicyTransferShaping(source, mapping, 5, N_STATES, 1, 0.05, 0.9, 0.5, dtype=torch.float64)
    for a in range(12):
        r_pi = pts.secondary_reward(states, torch.full((5,), a))
        src = mario_source_state(states.squeeze(1))
        values = q.weight[torch.arange(5), :, src]
        assert r_pi.tolist() == (values[:, a] == values.max(1).values).double().tolist()
    ppr = PolicyReuse(source, mapping, 5, epsilon=0.0, psi=1.0)
    action, _ = ppr.select(torch.zeros(5, 12), states, torch.zeros(5, 6))
    src = mario_source_state(states.squeeze(1))
    values = q.weight[torch.arange(5), :, src]
    assert bool((values.gather(1, action[:, None]).squeeze(1) == values.max(1).values).all())


def test_tabular_q_lambda_learns_the_enemy_free_level():
    """Fig. 7's learner (fused path) on the paper's level without enemies, 4 trials x 40 episodes of <= 3000
    ticks: the first episode times out (-513 and a few coins), the last ones mostly reach the exit (+1024).
    (Some trials find the exit within 2-5 episodes: with seed 1, two of the four do by episode 3.)"""
    cfg = load_config("configs/mario.yaml", "quick", ["trials=4", "source.episodes=40", "transfer.source_episodes=[10]"])
    run = make_run(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 1, 40), cfg, None))
    while not run.finished:
        run.advance(10.0)
    _, returns, _ = run.results()
    first, last = returns[:, 0].mean(), returns[:, -10:].mean()
    assert first < -200 and last > 500 and last > first + 1000, (first, last)


@pytest.mark.parametrize("backend", ["fused", "torch"])
def test_a_mario_run_restored_from_its_state_finishes_like_an_uninterrupted_one(backend, tmp_path):
    torch.set_num_threads(1)
    cfg = tiny("engine.chunk_steps=32", f"engine.backend={backend}", "target.env.max_episode_steps=60")
    source = torch.randn((3, 12, N_STATES), generator=torch.Generator().manual_seed(4), dtype=torch.float64)
    setup = RunSetup(cfg.target, cfg.target_learner("pts"), RunSpec("target", 10, "pts", 7, 3), cfg, source)
    reference = make_run(setup)
    while not reference.finished:
        reference.advance(10.0)
    interrupted = make_run(setup)
    if backend == "fused":
        interrupted.advance(0.0)
    else:
        for _ in range(70):
            interrupted.trainer.step()
    assert not interrupted.finished
    save_atomic(interrupted.state_dict(), tmp_path / "checkpoint.pt")  # the weights_only round trip
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    resumed = make_run(setup)
    resumed.load_state_dict(state)
    while not resumed.finished:
        resumed.advance(10.0)
    for got, want in zip(resumed.results(), reference.results()):
        assert np.array_equal(np.asarray(got), np.asarray(want))
