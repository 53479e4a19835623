"""Helpers shared by the learner benchmarks (``learners.py``, ``throughput.py``).

- :func:`peak_rss_mb`: this process's peak resident set size; each case runs in its own process
  (:func:`run_cases`) so that one case's peak never shows in another's.
- :func:`config`, :func:`build_run`, :func:`learned_source`: the run the experiment would build for one
  phase/method (``experiment.make_run``: fused or torch, by ``engine.backend``), from a config file with
  overrides (``pts_torchrl.config.load_config``), and learned source weights for transfer methods.
- :func:`measure`: agent-steps/s of a run's ``advance`` after a warm-up, per span.
- :func:`machine`: cores and load, to print beside the numbers (the machine may be shared).

These scripts are run as files (``python benchmarks/NAME.py``), so ``benchmarks/`` is on ``sys.path``.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import torch

from pts_torchrl.config import load_config
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
LOG_ENTRIES = 10**6
"""Episode-log entries of a timed run, over all trials: ``LOG_ENTRIES // B`` episodes per trial (at least
1000), more than a span of seconds reaches, in a log of 16 MB (the torch path zero-fills it)."""


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, in MB (Linux ``ru_maxrss`` is in KiB)."""
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


def machine() -> dict:
    """Logical cores, 1-minute load average and torch's intra-op threads."""
    return {"cores": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2), "torch_threads": torch.get_num_threads()}


def config(name: str, backend: str, batch: int, *overrides: str):
    """``configs/<name>`` (paper profile) with ``trials=batch``, no checkpoints and ``engine.backend``."""
    return load_config(CONFIGS / name, "paper", [f"trials={batch}", "checkpoint_every_s=0", f"engine.backend={backend}",
                                                 *overrides])


def learned_source(cfg, episodes: int, seed: int = 0) -> torch.Tensor:
    """Source weights ``[B, A_src, F_src]`` after ``episodes`` source episodes (the config's backend)."""
    spec = RunSpec("source", 0, "base", seed, episodes)
    run = make_run(RunSetup(cfg.source, cfg.source.learner, spec, cfg, None))
    while not run.finished:
        run.advance(60.0)
    return run.results()[2]


def build_run(cfg, phase: str, method: str = "base", source: torch.Tensor | None = None, seed: int = 0):
    """A run of ``phase`` (``source``: the source task; ``target``: ``method`` on the target) too long to finish
    while timed."""
    episodes = max(1000, LOG_ENTRIES // cfg.trials)
    if phase == "source":
        setup = RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", seed, episodes), cfg, None)
    else:
        setup = RunSetup(cfg.target, cfg.target_learner(method), RunSpec("target", 0, method, seed, episodes), cfg, source)
    return make_run(setup)


def measure(run, seconds: float, repeats: int, warmup: float) -> tuple[list[float], list[float]]:
    """Agent-steps/s of ``repeats`` spans of ``run.advance(seconds)`` after ``advance(warmup)``.

    ``advance`` runs whole chunks (fused) or 64-step groups (torch) until its deadline, so each span's
    rate is its agent-steps over its measured wall time. Returns the wall-clock rates and the rates per
    CPU-second of this process (all threads), which a shared machine disturbs less: with T free cores the
    wall-clock rate is at most T times the CPU rate.
    """
    run.advance(warmup)
    rates, cpu_rates = [], []
    for _ in range(repeats):
        synchronize()
        start, cpu = time.perf_counter(), time.process_time()
        steps = run.advance(seconds)
        synchronize()
        rates.append(steps / (time.perf_counter() - start))
        cpu_rates.append(steps / max(time.process_time() - cpu, 1e-9))
        if run.finished:
            raise RuntimeError("the timed run finished its episodes; raise LOG_ENTRIES or shorten the spans")
    return rates, cpu_rates


def synchronize() -> None:
    """Wait for queued GPU work (a no-op without CUDA), so a span's wall time holds all its work."""
    if torch.cuda.is_available():
        torch.cuda.synchronize()


def run_cases(script: str | Path, cases: list[list[str]], timeout: float | None = None) -> list[dict]:
    """Run ``script --one ARGS... --json`` per case in its own process; returns the JSON rows it printed.

    A case's own stderr passes through; a failing case raises ``CalledProcessError``.
    """
    rows = []
    for args in cases:
        out = subprocess.run([sys.executable, str(script), "--one", *args, "--json"], check=True, text=True,
                             stdout=subprocess.PIPE, timeout=timeout).stdout
        rows.extend(json.loads(line) for line in out.splitlines() if line.startswith("{"))
    return rows
