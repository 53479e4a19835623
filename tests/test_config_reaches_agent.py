"""Every config key that shapes the agent reaches it: the agent description, the torch path's modules and the
fused kernel's options each read the value set (a table over the keys; issue 27's first mutation survivor,
``beta`` read from Q's ``alpha``, changes nothing the engine-equality tests compare)."""
from __future__ import annotations

import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.blocks import Block, block_setup
from pts_torchrl.experiments.experiment import plan_runs
from pts_torchrl.experiments.factories import make_encoder
from pts_torchrl.experiments.fused_run import agent_options
from pts_torchrl.experiments.runs import TorchRun

CONFIG = "configs/cart_pole.yaml"
SMALL = ["trials=2", "source.episodes=2", "transfer.source_episodes=[2]", "target.episodes=2",
         "source.features.tiles_per_dim=3", "target.features.tiles_per_dim=3", "transfer.methods=[base, ppr, pts, pts+ppr]"]


def _setup(overrides: list[str], method: str):
    cfg = load_config(CONFIG, None, [*SMALL, *overrides])
    spec = next(s for s in plan_runs(cfg) if (s.phase, s.method) in (("source", "base"), ("target", method))
                and (s.phase == "source") == (method == "source"))
    weights = None
    if spec.phase == "target":
        n_features = make_encoder(cfg.source.features, "cpu").n_features
        weights = torch.linspace(-1.0, 1.0, cfg.trials * 2 * n_features, dtype=torch.float64).reshape(
            cfg.trials, 2, n_features)
    return block_setup(cfg, Block(spec, 0, cfg.trials), weights)


def _torch(run: TorchRun):
    trainer = run.trainer
    phi = getattr(trainer.shaping, "learner", None)
    return {"alpha": trainer.learner.alpha, "gamma": trainer.learner.gamma, "lmbda": trainer.learner.lmbda,
            "kind": trainer.learner.algorithm, "beta": None if phi is None else phi.alpha,
            "epsilon": float(trainer.behaviour.epsilon), "corrected": trainer.corrected_selection,
            "decay": getattr(trainer.behaviour, "decay", None),
            "initial": float(trainer.q.weight[0, 0, 0]) * trainer.q.n_active, "episodes": trainer.episodes}


# (override, run, what the description, the torch modules and the kernel options must then read)
CASES = [
    ("transfer.pts.beta=0.0123", "pts", {"beta": 0.0123}, {"beta": 0.0123}, {"beta": 0.0123}),
    ("transfer.pts.beta=0.0123", "pts+ppr", {"beta": 0.0123}, {"beta": 0.0123}, {"beta": 0.0123}),
    ("target.learner.alpha=0.0456", "pts", {"learner.alpha": 0.0456}, {"alpha": 0.0456, "beta": 0.5 / 32}, {"alpha": 0.0456}),
    ("target.learner.gamma=0.9", "pts", {"learner.gamma": 0.9}, {"gamma": 0.9}, {"gamma": 0.9}),
    ("target.learner.lmbda=0.5", "base", {"learner.lmbda": 0.5}, {"lmbda": 0.5}, {"lmbda": 0.5}),
    ("target.learner.epsilon=0.25", "base", {"learner.epsilon": 0.25}, {"epsilon": 0.25}, {"epsilon": 0.25}),
    ("target.learner.kind=sarsa_lambda", "base", {"learner.kind": "sarsa_lambda"}, {"kind": "sarsa_lambda"},
     {"algorithm": "sarsa_lambda"}),
    ("target.learner.initial_value=-3.0", "base", {"learner.initial_value": -3.0}, {"initial": -3.0}, {}),
    ("transfer.initial_value_overrides={pts: -7.0}", "pts", {"learner.initial_value": -7.0}, {"initial": -7.0}, {}),
    ("transfer.pts.corrected_selection=true", "pts", {"corrected_selection": True}, {"corrected": True},
     {"corrected_selection": True}),
    ("transfer.pts.static=true", "pts", {"shaping": "static"}, {}, {"shaping": "static"}),
    ("transfer.ppr.decay=0.5", "ppr", {"ppr.decay": 0.5}, {"decay": 0.5}, {"ppr_decay": 0.5}),
    ("transfer.ppr.psi=0.25", "ppr", {"ppr.psi": 0.25}, {}, {}),
    ("target.learner.episode_end=authors_code", "pts", {"episode_end": "framework"}, {}, {"episode_end": "framework"}),
    ("target.episodes=3", "base", {"episodes": 3}, {"episodes": 3}, {}),
    ("seed=11", "pts", {"seed": "changes", "env_seeds": "changes"}, {}, {}),
    ("engine.chunk_steps=7", "base", {"chunk_steps": 7}, {}, {}),
    ("engine.dtype=float64", "base", {"dtype": "float64"}, {}, {}),
    ("target.env.max_episode_steps=77", "base", {"env.max_episode_steps": 77}, {}, {"cap": 77}),
    ("source.shaping.scale=3.5", "source", {"potential_scale": 3.5}, {}, {"potential_scale": 3.5}),
]


def _get(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize(("override", "method", "agent", "modules", "kernel"), CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_a_config_value_reaches_the_agent_and_both_engines(override, method, agent, modules, kernel):
    before, after = describe(_setup([], method)), describe(_setup([override], method))
    for field, expected in agent.items():
        if expected == "changes":
            assert _get(after, field) != _get(before, field), field
        else:
            assert _get(after, field) == expected and _get(before, field) != expected, field
    if method != "source":
        assert after.beta == load_config(CONFIG, None, [*SMALL, override]).transfer.pts.beta  # never Q's alpha
    options = agent_options(after, after.env.max_episode_steps)  # the fused engines' record
    for key, expected in kernel.items():
        assert getattr(options, key) == expected, key
    if modules:
        read = _torch(TorchRun(describe(_setup([override], method))))
        for key, expected in modules.items():
            assert read[key] == pytest.approx(expected), key
