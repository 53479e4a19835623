"""The task graph of one or more experiments: blocks of every run, targets after their source policy.

Both executors walk it: :class:`Schedule` yields the blocks that can start now (a target run's
blocks once its source run has written ``policies/source-K.pt``), takes each finished block's result
(written to ``runs/blocks/``, so a killed driver loses no finished task), and assembles a run from
its blocks in trial order, which is byte-identical to the run of all trials at once.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import torch

from pts_torchrl.experiments.blocks import Block, BlockResult, concatenate, split
from pts_torchrl.experiments.experiment import Experiment
from pts_torchrl.experiments.run_setup import RunSpec


@dataclass
class Task:
    """One block of one experiment's run, with the source weights it needs (``None`` for a source run)."""

    experiment: Experiment
    block: Block
    source_weights: torch.Tensor | None


@dataclass
class _Run:
    spec: RunSpec
    blocks: list[Block]
    results: dict[int, BlockResult] = field(default_factory=dict)
    started: bool = False


class Schedule:
    """The unfinished runs of ``experiments``, split into blocks of ``trials_per_task`` trials."""

    def __init__(self, experiments: list[Experiment], trials_per_task: int | None) -> None:
        self.runs: list[tuple[Experiment, _Run]] = []
        for experiment in experiments:
            for spec in experiment.plan:
                if not experiment.result_path(spec).exists():
                    blocks = split(spec, experiment.cfg.trials, trials_per_task)
                    self.runs.append((experiment, _Run(spec, blocks)))

    @property
    def finished(self) -> bool:
        return not self.runs

    def ready(self) -> list[Task]:
        """Tasks of runs that can start now and have not yet been handed out; finished blocks are loaded."""
        tasks = []
        for experiment, run in self.runs:
            spec = run.spec
            if run.started or not experiment.sources_ready(spec):
                continue
            run.started = True
            weights = experiment.source_weights(spec)
            for block in run.blocks:
                path = experiment.block_path(block)
                if path.exists():
                    run.results[block.first] = BlockResult.load(path, experiment.tag(path))
                else:
                    tasks.append(Task(experiment, block, weights))
        self._assemble()
        return tasks

    def done(self, task: Task, result: BlockResult) -> None:
        """Record a finished block; a run whose blocks are all done is written to ``runs/``."""
        task.experiment.save_block(task.block, result)
        for experiment, run in self.runs:
            if experiment is task.experiment and run.spec is task.block.spec:
                run.results[task.block.first] = result
        self._assemble()

    def _assemble(self) -> None:
        for experiment, run in list(self.runs):
            if len(run.results) == len(run.blocks):
                experiment.save_run(run.spec, concatenate([run.results[b.first] for b in run.blocks]))
                for stale in experiment.block_path(run.blocks[0]).parent.glob(f"{run.spec.name}.trials-*.pt"):
                    stale.unlink()  # this split's blocks, and any of an earlier split
                self.runs = [(e, r) for e, r in self.runs if r is not run]
