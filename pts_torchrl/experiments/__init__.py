"""Experiments from configs: the run description (``AgentSpec``) built once from a config, each engine's run
class that translates it (``TorchRun``, ``FusedRun``, ``MarioFusedRun``), blocks of a run's trials, and the
source -> target plan with its results and checkpoints (``Experiment``).

The layer above :mod:`pts_torchrl.config` and :mod:`pts_torchrl.analysis`: everything that reads a config to build
an agent lives here, so the loops below (:mod:`pts_torchrl.trainers`) take plain arguments.
"""
from __future__ import annotations

from pts_torchrl.experiments.experiment import Experiment, plan_runs

__all__ = ["Experiment", "plan_runs"]
