"""The one place a run's agent is described and its engine's run class chosen (``engine.backend``; the config
checks what each engine accepts, config/checks.py)."""
from __future__ import annotations

from pts_torchrl.experiments.agent_spec import describe
from pts_torchrl.experiments.fused_run import FusedRun
from pts_torchrl.experiments.mario_fused_run import MarioFusedRun
from pts_torchrl.experiments.run_setup import RunSetup
from pts_torchrl.experiments.runs import TorchRun


def make_run(setup: RunSetup) -> TorchRun | FusedRun | MarioFusedRun:
    """The run of a setup: its :class:`~pts_torchrl.experiments.agent_spec.AgentSpec`, built once, translated by
    :class:`TorchRun` or the fused engine's :class:`FusedRun` (classic control) / :class:`MarioFusedRun`."""
    agent = describe(setup)
    if agent.backend != "fused":
        return TorchRun(agent)
    if agent.env.name == "mario":
        return MarioFusedRun(agent)
    return FusedRun(agent)
