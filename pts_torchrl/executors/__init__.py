"""Where an experiment's runs execute: in this process (``local``) or as Ray tasks (``ray``)."""
from __future__ import annotations

EXECUTORS = ("local", "ray")


def make_executor(name: str, *, address: str | None = None, trials_per_task: int | None = None):
    """The executor called ``name`` (``local`` or ``ray``); ``address`` only for Ray."""
    if name == "local":
        from pts_torchrl.executors.local import LocalExecutor

        return LocalExecutor(trials_per_task)
    if name == "ray":
        from pts_torchrl.executors.ray_executor import RayExecutor

        return RayExecutor(address, trials_per_task)
    raise ValueError(f"unknown executor {name!r}: use one of {EXECUTORS}")
