"""What one run is (:class:`RunSpec`) and everything an engine needs to build it (:class:`RunSetup`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from pts_torchrl.config.schema import ExperimentConfig, LearnerConfig, SourceConfig, TaskConfig
from pts_torchrl.envs.trial_generators import ENV_STREAM, trial_seeds

Phase = Literal["source", "target"]


@dataclass(frozen=True)
class RunSpec:
    """What one run is: its phase, the source length it transfers from, the method, its seed and length."""

    phase: Phase
    source_episodes: int
    method: str
    seed: int
    episodes: int

    @property
    def name(self) -> str:
        return f"source-{self.episodes}" if self.phase == "source" else f"target-{self.source_episodes}-{self.method}"


@dataclass(frozen=True)
class SourceInputs:
    """The sources of a several-source target run (``transfer.sources``): each entry with its per-trial source Q
    weights ``[B, A_src, F_src]`` (``task`` and ``random`` entries; ``None`` for files, read by the run), sliced
    by trials like a weight tensor (a block's rows)."""

    entries: tuple[SourceConfig, ...]
    weights: tuple[torch.Tensor | None, ...]
    source_env: str

    def __getitem__(self, rows: slice) -> "SourceInputs":
        return SourceInputs(self.entries, tuple(None if w is None else w[rows] for w in self.weights), self.source_env)


@dataclass
class RunSetup:
    """Everything a backend needs to build a run: ``cfg.trials`` trials, ``first_trial`` onwards."""

    task: TaskConfig
    learner: LearnerConfig
    spec: RunSpec
    cfg: ExperimentConfig
    source_weights: torch.Tensor | SourceInputs | None  # [B, A_src, F_src] for transfer methods; several sources
    first_trial: int = 0

    @property
    def env_seeds(self) -> list[int]:
        """The environment seed of each trial (its own stream, independent of the batch)."""
        return trial_seeds(self.spec.seed, self.first_trial, self.cfg.trials, ENV_STREAM)
