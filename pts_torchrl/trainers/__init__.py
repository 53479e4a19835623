"""The online loop over batched trials (the torch path), its tasks and draws, checkpoints and held signals."""
from __future__ import annotations

from pts_torchrl.trainers.draws import DrawStream
from pts_torchrl.trainers.online import EpisodeLog, OnlineTrainer
from pts_torchrl.trainers.task import ClassicControlTask, Task

__all__ = ["ClassicControlTask", "DrawStream", "EpisodeLog", "OnlineTrainer", "Task"]
