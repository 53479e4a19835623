"""The command line: every verb on tiny settings, user errors as one line, kill -9 then resume."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pts_torchrl.cli import main

TINY = ["--set", "trials=2", "--set", "source.episodes=4", "--set", "transfer.source_episodes=[2, 4]",
        "--set", "target.episodes=2", "--set", "target.env.max_episode_steps=300", "--quiet"]


def test_run_writes_the_results_directory_and_report_rewrites_it(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["run", "configs/mountain_car.yaml", *TINY, "--out", str(out)]) == 0
    for name in ("config.yaml", "versions.json", "runs.json", "episodes.csv", "stats.csv", "REPORT.md",
                 "fig1_mountain_car_source.png", "policies/source-2.pt", "policies/source-4.pt"):
        assert (out / name).exists(), name
    assert len(list(out.glob("extra_mountain_car_target_*.png"))) == 2  # 2 and 4 source episodes: no paper figure
    header = (out / "episodes.csv").read_text().splitlines()[0]
    assert header == "experiment,phase,source_episodes,method,trial,episode,steps,return"
    (out / "REPORT.md").unlink()
    assert main(["report", str(out)]) == 0 and (out / "REPORT.md").exists()
    assert "report" in capsys.readouterr().out


def test_reproduce_names_a_family_and_refuses_to_overwrite_without_force(tmp_path, capsys):
    out = tmp_path / "cp"
    args = ["reproduce", "cart-pole", *TINY, "--set", "transfer.source_episodes=[4]", "--out", str(out)]
    assert main(args) == 0
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0


@pytest.mark.parametrize("arguments, message", [
    (["--set", "learner.alpah=0.1"], "learner"),
    (["--set", "source.learner.alpah=0.1"], "alpha"),
    (["--set", "source.learner.epsilon=1.5"], "epsilon"),
    (["--profile", "huge"], "profile"),
])
def test_config_mistakes_are_one_line_errors_with_exit_status_2(tmp_path, capsys, arguments, message):
    assert main(["run", "configs/mountain_car.yaml", *arguments, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pts-torchrl: error:") and "\n" not in err and message in err
    assert "Traceback" not in err


def test_missing_files_and_directories_are_named(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml" in capsys.readouterr().err
    assert main(["resume", str(tmp_path)]) == 2
    assert "config.yaml" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "episodes.csv" in capsys.readouterr().err


def resumable(target_episodes: int) -> list[str]:
    """One 30-episode source and its PTS target run, 3 trials, short fused chunks (many step boundaries)."""
    return ["--set", "trials=3", "--set", "source.episodes=30", "--set", "transfer.source_episodes=[30]",
            "--set", "transfer.methods=[pts]", "--set", f"target.episodes={target_episodes}",
            "--set", "engine.chunk_steps=256"]


def test_kill_9_at_any_moment_then_resume_gives_the_uninterrupted_results(tmp_path):
    settings = [*resumable(100), "--quiet"]  # a target run of several checkpoints, where a fast machine is fast
    reference = tmp_path / "reference"
    assert main(["run", "configs/mountain_car.yaml", *settings, "--out", str(reference)]) == 0
    interrupted = tmp_path / "interrupted"
    command = [sys.executable, "-m", "pts_torchrl", "run", "configs/mountain_car.yaml", *settings,
               "--set", "checkpoint_every_s=0.05", "--out", str(interrupted)]
    process = subprocess.Popen(command, cwd=Path(__file__).resolve().parent.parent, env={**os.environ,
                               "OMP_NUM_THREADS": "1"})
    while process.poll() is None and not list((interrupted / "checkpoint").glob("target-*.pt")):
        time.sleep(0.02)  # no deadline: a loaded machine only makes the wait longer
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert not (interrupted / "episodes.csv").exists(), "the run finished before it could be killed"
    assert main(["resume", str(interrupted), "--quiet"]) == 0
    assert (interrupted / "episodes.csv").read_text() == (reference / "episodes.csv").read_text()


def test_sigterm_saves_the_run_where_it_stopped_and_resume_gives_the_uninterrupted_results(tmp_path):
    settings = resumable(300)  # no --quiet: the progress bar names the target run before its first step
    reference = tmp_path / "reference"
    assert main(["run", "configs/mountain_car.yaml", *settings, "--quiet", "--out", str(reference)]) == 0
    stopped = tmp_path / "stopped"
    command = [sys.executable, "-m", "pts_torchrl", "run", "configs/mountain_car.yaml", *settings,
               "--set", "checkpoint_every_s=3600", "--out", str(stopped)]  # no checkpoint but the one at the stop
    process = subprocess.Popen(command, cwd=Path(__file__).resolve().parent.parent, stderr=subprocess.PIPE,
                               env={**os.environ, "OMP_NUM_THREADS": "1"})
    err = bytearray()
    reader = threading.Thread(target=lambda: [err.extend(chunk) for chunk in iter(lambda: process.stderr.read1(), b"")])
    reader.start()
    while process.poll() is None and b"target-30-pts" not in err:
        time.sleep(0.02)
    process.send_signal(signal.SIGTERM)
    process.wait()
    reader.join()
    assert not (stopped / "episodes.csv").exists(), "the run finished before it could be stopped"
    assert process.returncode == 143, err.decode(errors="replace")[-2000:]
    assert (stopped / "checkpoint" / "target-30-pts.pt").exists()
    assert main(["resume", str(stopped), "--quiet"]) == 0
    assert (stopped / "episodes.csv").read_text() == (reference / "episodes.csv").read_text()
