"""Which engine's run class a setup's config chooses: the one place ``engine.backend`` picks a run class (the config
checks what each engine accepts, config/checks.py)."""
from __future__ import annotations

from pts_torchrl.experiments.fused_run import FusedRun
from pts_torchrl.experiments.mario_fused_run import MarioFusedRun
from pts_torchrl.experiments.run_setup import RunSetup
from pts_torchrl.experiments.runs import TorchRun


def make_run(setup: RunSetup) -> TorchRun | FusedRun | MarioFusedRun:
    """The run of a setup on the config's backend: :class:`TorchRun`, or the fused engine's :class:`FusedRun`
    (classic control) / :class:`MarioFusedRun`."""
    if setup.cfg.engine.backend != "fused":
        return TorchRun(setup)
    if setup.task.env.name == "mario":
        return MarioFusedRun(setup)
    return FusedRun(setup)
