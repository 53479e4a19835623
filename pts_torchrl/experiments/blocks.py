"""Blocks of a run's trials: the unit of work an executor hands out.

Every trial draws from its own streams (``pts_torchrl.envs.trial_generators``), so a run of trials
``0 .. B-1`` is the concatenation of runs over any partition of them into blocks ``[first, first + n)``:
a block is a run of ``n`` trials whose first trial is ``first`` (a target block also takes rows
``first .. first + n - 1`` of the source policy's per-trial weights).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from pts_torchrl.config import ExperimentConfig
from pts_torchrl.trainers.checkpoint import load_checkpoint
from pts_torchrl.trainers.deferred_stop import DeferredStop
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class Block:
    """Trials ``first .. first + n - 1`` of the run ``spec``."""

    spec: RunSpec
    first: int
    n: int

    @property
    def name(self) -> str:
        return f"{self.spec.name}.trials-{self.first}-{self.first + self.n - 1}"


@dataclass
class BlockResult:
    """Steps and returns ``[n, E]``; the final Q weights ``[n, A, F]`` (kept for source runs only)."""

    steps: torch.Tensor
    returns: torch.Tensor
    weights: torch.Tensor | None
    agent_steps: int = 0

    def state(self) -> dict:
        """What a block file holds (read back by :meth:`load`)."""
        return {"steps": self.steps, "returns": self.returns, "weights": self.weights, "agent_steps": self.agent_steps}

    @classmethod
    def load(cls, path: Path, tag: str | None = None) -> "BlockResult":
        return cls(**load_checkpoint(path, tag))


def check_trials_per_task(per_task: int | None) -> None:
    """Refuse a block size below one trial (``None``: one block per run)."""
    if per_task is not None and per_task < 1:
        raise ValueError(f"--trials-per-task must be a positive number of trials, got {per_task}")


def split(spec: RunSpec, trials: int, per_task: int | None) -> list[Block]:
    """The blocks of ``per_task`` trials (the last one shorter) that make up ``spec``; one block if ``None``."""
    check_trials_per_task(per_task)
    size = trials if per_task is None else min(per_task, trials)
    return [Block(spec, first, min(size, trials - first)) for first in range(0, trials, size)]


def concatenate(results: list[BlockResult]) -> BlockResult:
    """One result of the blocks, in trial order."""
    weights = None if results[0].weights is None else torch.cat([r.weights for r in results])
    return BlockResult(torch.cat([r.steps for r in results]), torch.cat([r.returns for r in results]), weights,
                       sum(r.agent_steps for r in results))


def block_setup(cfg: ExperimentConfig, block: Block, source_weights: torch.Tensor | None) -> RunSetup:
    """The :class:`RunSetup` of a block: ``cfg`` with ``trials = n``, its rows of the source weights."""
    spec = block.spec
    task, learner = (cfg.source, cfg.source.learner) if spec.phase == "source" else (cfg.target,
                                                                                    cfg.target_learner(spec.method))
    rows = None if source_weights is None else source_weights[block.first:block.first + block.n]
    return RunSetup(task, learner, spec, dataclasses.replace(cfg, trials=block.n), rows, block.first)


def drive(run, name: str, progress: Progress | None = None, save: Callable[[dict], None] | None = None,
          every: float = 0.0, stop: DeferredStop | None = None) -> int:
    """Advance ``run`` to its end, reporting progress and passing its state to ``save`` every ``every`` s;
    returns its agent-steps. When ``stop`` holds a request (Ctrl-C, SIGTERM) at a step boundary of an
    unfinished run, the state goes to ``save`` first, then the stop acts; a request ends the stepping at the next
    chunk. ``progress`` hears the run's name before its first step."""
    last_checkpoint, reported, total = time.monotonic(), run.episodes_done, 0
    interrupted = None if stop is None else (lambda: stop.requested)
    if progress is not None and not run.finished:
        progress(name, 0, 0)
    while not run.finished:
        if stop is not None and stop.requested:
            if save is not None:
                save(run.state_dict())
            stop.stop()
        agent_steps = run.advance(min(every, 1.0) if every else 1.0, interrupted)
        total += agent_steps
        if progress is not None:
            done = run.episodes_done
            progress(name, done - reported, agent_steps)
            reported = done
        if save is not None and every and not run.finished and time.monotonic() - last_checkpoint >= every:
            save(run.state_dict())
            last_checkpoint = time.monotonic()
    return total


def run_block(cfg: ExperimentConfig, block: Block, source_weights: torch.Tensor | None,
              progress: Progress | None = None) -> BlockResult:
    """Run one block to its end, in this process."""
    run = make_run(block_setup(cfg, block, source_weights))
    agent_steps = drive(run, block.spec.name, progress)
    steps, returns, weights = run.results()
    keep = weights if block.spec.phase == "source" else None
    return BlockResult(torch.from_numpy(np.asarray(steps)), torch.from_numpy(np.asarray(returns)), keep, agent_steps)
