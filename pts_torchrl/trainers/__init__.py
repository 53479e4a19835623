"""The online loop over batched trials, the source -> target protocol, checkpoints."""
from __future__ import annotations

from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.trainers.experiment import Experiment, plan_runs
from pts_torchrl.trainers.online import EpisodeLog, OnlineTrainer
from pts_torchrl.trainers.task import ClassicControlTask, Task

__all__ = ["ClassicControlTask", "DrawStream", "EpisodeLog", "Experiment", "OnlineTrainer", "Task", "plan_runs"]
