"""Both engines are one agent over the whole option space: identical episodes and final Q and Phi, float64, with
the torch path on either backend (the compiled functions, torch operations everywhere).

Every family x phase/method x learner x {dynamic, static} PTS x {Q, Q + Phi} selection x episode end
(``standard``, ``authors_code``) x trace rule (``replacing``, ``accumulating``), with the PPR and initial-value
overrides, at tiny sizes; the source
policies are random tables rounded to one decimal, so greedy ties (and their tie-breaking draws) are frequent.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from pts_torchrl.config import load_config
from pts_torchrl.learners import LazyTraces
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

TINY = {
    "mountain_car.yaml": ["source.env.max_episode_steps=120", "target.env.max_episode_steps=90",
                          "source.features.n_tilings=4", "target.features.n_tilings=4",
                          "source.learner.alpha=0.5/4", "target.learner.alpha=0.5/4", "transfer.pts.beta=0.5/4",
                          "transfer.initial_value_overrides.pts+ppr=-2"],
    "cart_pole.yaml": ["source.env.max_episode_steps=150", "target.env.max_episode_steps=120",
                       "source.features.n_tilings=4", "target.features.n_tilings=4", "source.features.tiles_per_dim=4",
                       "target.features.tiles_per_dim=4", "transfer.pts.beta=0.5/4"],
    "mario.yaml": ["source.env.level.length=40", "target.env.level.length=40", "source.env.max_episode_steps=120",
                   "target.env.max_episode_steps=160", "transfer.initial_value_overrides.ppr=0.5"],
}
OPTIONS = [("base", False, False), ("ppr", False, False)] + [
    (method, static, corrected) for method in ("pts", "pts+ppr") for static in (False, True)
    for corrected in (False, True)]


def config(family: str, backend: str, kind: str, static: bool, corrected: bool, episode_end: str = "standard",
           traces: str = "replacing"):
    return load_config(f"configs/{family}", "quick", [
        f"source.learner.episode_end={episode_end}", f"target.learner.episode_end={episode_end}",
        f"source.learner.traces={traces}", f"target.learner.traces={traces}",
        "trials=2", "engine.dtype=float64", "engine.chunk_steps=40", f"engine.backend={backend}",
        f"target.learner.kind={kind}", "transfer.ppr.psi=0.8", "transfer.ppr.decay=0.6",
        f"transfer.pts.static={str(static).lower()}", f"transfer.pts.corrected_selection={str(corrected).lower()}",
        *TINY[family]])


def phi_weights(run) -> np.ndarray | None:
    """Phi's final weights (dynamic PTS), else ``None``."""
    if hasattr(run, "trainer"):
        phi = getattr(run.trainer.shaping, "phi", None)
        return None if phi is None or run.trainer.shaping.static else phi.weight.numpy()
    return run.agent.exact_weights(run.state)[1] if run.state.phi.shape[-1] > 1 else None  # pending updates applied


def run_to_end(setup: RunSetup, trace_backend: str = "auto"):
    """``setup`` run to its end; on the torch path the traces on ``trace_backend`` (the compiled functions or
    torch operations, :class:`~pts_torchrl.learners.LazyTraces`), and with ``"torch"`` every other module too
    (tile coder, epsilon-greedy, env physics: :mod:`pts_torchrl.kernels.backends`)."""
    run = make_run(setup)
    trainer = getattr(run, "trainer", None)
    modules = [*trainer.modules(), getattr(trainer.task, "env", None), getattr(trainer.task, "encoder", None)] \
        if trainer is not None else []
    for module in modules:
        if isinstance(module, LazyTraces):
            module.backend = trace_backend
        elif trace_backend == "torch" and hasattr(module, "backend"):
            module.backend = "torch"
    while not run.finished:
        run.advance(60.0)
    return run


def source_weights(cfg, seed: int) -> torch.Tensor:
    """A random source table ``[B, A_src, F_src]``, rounded so that greedy ties are common."""
    probe = make_run(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", 0, 1), cfg, None))
    shape = probe.results()[2].shape
    return torch.randn(shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64).round(decimals=1)


def _cases():
    """Every family x learner x episode end x trace rule; CI (``-m "not slow"``) runs replacing traces with the
    standard end everywhere but Mario's SARSA(lambda) (Mario's learner is Q(lambda)) and ``authors_code`` on Cart
    Pole (the end's hand-computed tests, tests/learners/test_episode_end.py, cover every family on both engines),
    and accumulating traces with Q(lambda) and the standard end on every family plus every Cart Pole case; the
    rest under ``-m slow``."""
    for traces, episode_end, kind, family in itertools.product(
            ["replacing", "accumulating"], ["standard", "authors_code"], ["q_lambda", "sarsa_lambda"], sorted(TINY)):
        if traces == "replacing":
            in_ci = (episode_end == "standard" and (family, kind) != ("mario.yaml", "sarsa_lambda")) or \
                family == "cart_pole.yaml"
        else:
            in_ci = (episode_end, kind) == ("standard", "q_lambda") or family == "cart_pole.yaml"
        yield pytest.param(family, kind, episode_end, traces, marks=() if in_ci else pytest.mark.slow,
                           id=f"{traces}-{episode_end}-{kind}-{family}")


@pytest.mark.parametrize("family, kind, episode_end, traces", list(_cases()))
def test_every_option_gives_identical_episodes_and_weights_on_both_engines(family, kind, episode_end, traces):
    torch.set_num_threads(1)
    source = source_weights(config(family, "torch", kind, False, False, traces=traces), 5)
    cases = [("source", "base", False, False)] + [("target", *option) for option in OPTIONS]
    differ, lengths = [], set()
    for (phase, method, static, corrected), seed in zip(cases, itertools.count(11)):
        results = {}
        for path in ("torch", "torch-ops", "fused"):  # torch-ops: the torch path as torch operations only
            backend, trace_backend = ("torch", "torch") if path == "torch-ops" else (path, "kernels")
            cfg = config(family, backend, kind, static, corrected, episode_end, traces)
            task, learner = (cfg.source, cfg.source.learner) if phase == "source" else \
                (cfg.target, cfg.target_learner(method))
            spec = RunSpec(phase, 4, method, seed, 3)
            run = run_to_end(RunSetup(task, learner, spec, cfg, None if method == "base" else source), trace_backend)
            steps, returns, q = run.results()
            results[path] = (np.asarray(steps), np.asarray(returns), q.numpy(), phi_weights(run))
        lengths.update(results["torch"][0].ravel().tolist())
        expect_phi = method in ("pts", "pts+ppr") and not static
        for path in ("torch", "torch-ops"):
            (steps_t, returns_t, q_t, phi_t), (steps_f, returns_f, q_f, phi_f) = results[path], results["fused"]
            same = (np.array_equal(steps_t, steps_f) and np.array_equal(returns_t, returns_f)
                    and np.array_equal(q_t, q_f) and (phi_t is None) == (phi_f is None)
                    and (phi_t is None or np.array_equal(phi_t, phi_f)))
            if not same or (phi_t is not None) != expect_phi:
                differ.append((path, phase, method, f"static={static}", f"corrected={corrected}"))
    assert not differ, f"{family} {kind} {episode_end} {traces}: the engines differ for {differ}"
    if family != "mountain_car.yaml":  # Mountain Car needs thousands of steps to the goal: every episode is capped
        assert len(lengths) > 3  # episodes end at different steps (not all at the cap)
