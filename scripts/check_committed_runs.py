#!/usr/bin/env python3
"""Check that the committed runs under docs/experiments still reproduce, bit for bit, on their first trials.

Every trial draws from its own streams (``(seed, run label, trial index)``, docs/architecture.md *Seeds*), so
trials ``0 .. K-1`` of a run with ``trials=K`` are those of the committed 100- or 30-trial run. For each folder
with a ``config.yaml`` and an ``episodes.csv.gz``, this runs its config with ``--set trials=K`` (and the
folder's other settings unchanged) and compares every row of trials ``< K``: steps and returns, as text.

    python scripts/check_committed_runs.py --trials 2                    # every folder
    python scripts/check_committed_runs.py --trials 1 mountain-car-30-trials cart-pole-30-trials

Exit status 0 when every checked folder matches, 1 otherwise; one line per folder.
"""
from __future__ import annotations

import argparse
import csv
import gzip
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "docs" / "experiments"


def committed_folders(names: list[str]) -> list[Path]:
    """The folders to check: those named, else every folder holding a config and its episodes."""
    folders = [EXPERIMENTS / name for name in names] if names else sorted(EXPERIMENTS.iterdir())
    missing = [f.name for f in folders if not (f / "config.yaml").is_file() or not (f / "episodes.csv.gz").is_file()]
    if names and missing:
        sys.exit(f"no config.yaml and episodes.csv.gz in {', '.join(missing)} (under {EXPERIMENTS})")
    return [f for f in folders if f.name not in missing]


def first_trials(rows: csv.DictReader, trials: int) -> list[tuple[str, ...]]:
    """The rows of trials ``< trials``, in file order."""
    return [tuple(row.values()) for row in rows if int(row["trial"]) < trials]


def check(folder: Path, trials: int, work: Path) -> tuple[bool, str]:
    """Run ``folder``'s config for ``trials`` trials into ``work`` and compare its rows with the committed ones."""
    out = work / folder.name
    command = [sys.executable, "-m", "pts_torchrl", "run", str(folder / "config.yaml"), "--set", f"trials={trials}",
               "--out", str(out), "--quiet"]
    start = time.monotonic()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    seconds = time.monotonic() - start
    if done.returncode != 0:
        return False, f"the run failed ({done.returncode}): {done.stderr.strip().splitlines()[-1:]}"
    with gzip.open(folder / "episodes.csv.gz", "rt", newline="") as committed_file:
        committed = first_trials(csv.DictReader(committed_file), trials)
    fresh = first_trials(csv.DictReader(io.StringIO((out / "episodes.csv").read_text())), trials)
    if fresh == committed:
        return True, f"{len(fresh)} rows equal ({seconds:.0f} s)"
    differ = next((i for i, (a, b) in enumerate(zip(fresh, committed)) if a != b), min(len(fresh), len(committed)))
    return False, (f"{sum(a != b for a, b in zip(fresh, committed))} of {len(committed)} rows differ, the first at "
                   f"row {differ} (fresh {fresh[differ:differ + 1]}, committed {committed[differ:differ + 1]}); "
                   f"{len(fresh)} fresh rows")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="*", help="folder names under docs/experiments (default: all)")
    parser.add_argument("--trials", type=int, default=2, help="trials 0 .. K-1 to rerun (default 2)")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    ok = True
    with tempfile.TemporaryDirectory(prefix="pts-check-") as work:
        for folder in committed_folders(args.folders):
            same, what = check(folder, args.trials, Path(work))
            ok &= same
            print(f"{'ok  ' if same else 'DIFF'} {folder.name}: {what}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
