#!/usr/bin/env python3
"""One-command set-up and tasks for pts-torchrl (needs only Python 3.10+).

    python3 tasks.py main   # set up .venv, then reproduce Mountain Car (quick profile): plots + REPORT.md
    python3 tasks.py test   # set up .venv, then run the test suite

Set-up installs the CPU build of torch first (a bare ``torch`` requirement can pull a multi-GB CUDA
build), then this package with its ``test`` extra (``test`` also the ``ray`` extra, so the Ray
executor's tests run), into ``.venv`` beside this file. It is skipped when ``pyproject.toml`` has not
changed since a set-up that installed those extras. ``PTS_TORCH`` overrides the torch requirement.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PYTHON = BIN / "python"
STAMP = VENV / ".pts-setup"
TORCH = os.environ.get("PTS_TORCH", "torch==2.13.0")


def run(*cmd: str | Path) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT)


def setup(extras: str) -> None:
    if sys.version_info < (3, 10):
        sys.exit(f"pts-torchrl needs Python 3.10 or newer; this is {sys.version.split()[0]}")
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + TORCH.encode()).hexdigest()
    done = STAMP.read_text().split() if STAMP.exists() else []
    if done[:1] == [digest] and set(extras.split(",")) <= set(done[1:]) and PYTHON.exists():
        return
    if not PYTHON.exists():
        print(f"creating {VENV}", flush=True)
        venv.create(VENV, with_pip=True)
    run(PYTHON, "-m", "pip", "install", "--quiet", "--upgrade", "pip")
    run(PYTHON, "-m", "pip", "install", "--quiet", TORCH)
    run(PYTHON, "-m", "pip", "install", "--quiet", "-e", f".[{extras}]")
    STAMP.write_text(" ".join([digest, *extras.split(",")]))


def main_job() -> None:
    run(BIN / "pts-torchrl", "reproduce", "mountain-car", "--profile", "quick", "--out", "results/quickstart", "--force")


def tests() -> None:
    workers = str(min(os.cpu_count() or 1, 4))  # pytest-xdist: the suite's tests in parallel, a Ray module on one
    run(PYTHON, "-m", "pytest", "-m", "not slow", "-n", workers, "--dist", "loadgroup", *sys.argv[2:])


TASKS = {"main": main_job, "test": tests, "setup": lambda: None}
EXTRAS = {"main": "test", "test": "test,ray", "setup": "test,ray"}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in TASKS:
        sys.exit(f"usage: python3 tasks.py {{{'|'.join(TASKS)}}} [pytest args for test]")
    setup(EXTRAS[sys.argv[1]])
    try:
        TASKS[sys.argv[1]]()
    except subprocess.CalledProcessError as error:
        sys.exit(error.returncode)
