"""The ``local`` executor: every run in this process, one after the other (no Ray needed)."""
from __future__ import annotations

from pts_torchrl.experiments.blocks import run_block
from pts_torchrl.executors.schedule import Schedule
from pts_torchrl.experiments.experiment import Experiment


class LocalExecutor:
    """Runs experiments in-process: whole runs with mid-run checkpoints, or blocks of ``trials_per_task`` trials.

    Blocks trade a run's memory (tables scale with the trials in one batch) for more, smaller runs.
    """

    def __init__(self, trials_per_task: int | None = None) -> None:
        self.trials_per_task = trials_per_task

    def run(self, experiments: list[Experiment]) -> None:
        """Finish every run of ``experiments`` and write each one's ``episodes.csv``."""
        for experiment in experiments:
            if self.trials_per_task is None:
                experiment.run()
                continue
            schedule = Schedule([experiment], self.trials_per_task)
            while not schedule.finished:
                tasks = schedule.ready()
                if not tasks:
                    raise RuntimeError("no run can start: a target run's source run is missing from the plan")
                for task in tasks:
                    schedule.done(task, run_block(experiment.cfg, task.block, task.source_weights, experiment.progress))
            experiment.write_episodes()

    def close(self) -> None:
        """Nothing to release."""
