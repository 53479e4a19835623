"""Tiny experiments for the executor tests: the command-line arguments and the files compared."""
from __future__ import annotations

from pathlib import Path

from pts_torchrl.cli import main

TINY = ["--set", "trials=4", "--set", "source.episodes=4", "--set", "transfer.source_episodes=[4]",
        "--set", "target.episodes=3", "--set", "transfer.methods=[base, pts]", "--set", "checkpoint_every_s=0",
        "--set", "source.env.max_episode_steps=300", "--set", "target.env.max_episode_steps=200", "--quiet"]
CONFIG = "configs/mountain_car.yaml"


def results(out: Path) -> dict[str, bytes]:
    """The bytes of ``episodes.csv`` and of every finished run."""
    files = {"episodes.csv": (out / "episodes.csv").read_bytes()}
    files.update({f"runs/{p.name}": p.read_bytes() for p in sorted((out / "runs").glob("*.pt"))})
    return files


def run_local(out: Path, *extra: str) -> dict[str, bytes]:
    assert main(["run", CONFIG, *TINY, "--out", str(out), *extra]) == 0
    return results(out)
