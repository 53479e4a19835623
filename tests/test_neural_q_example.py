"""examples/neural_q_transfer.py runs end to end at its smallest setting and writes the CSV it describes."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "neural_q_transfer.py"


def test_the_neural_q_example_writes_tidy_episodes_and_a_summary(tmp_path):
    out = tmp_path / "neural.csv"
    args = ["--trials", "2", "--episodes", "4", "--source-episodes", "2", "--methods", "base", "pts+ppr", "--out", str(out)]
    printed = subprocess.run([sys.executable, str(EXAMPLE), *args], check=True, text=True, stdout=subprocess.PIPE,
                             timeout=1800).stdout
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["trial"], r["episode"]) for r in rows] == [
        (m, str(b), str(e)) for m in ("base", "pts+ppr") for b in range(2) for e in range(1, 5)]
    assert all(1 <= int(r["steps"]) <= 1000 for r in rows)
    summary = subprocess.run([sys.executable, str(EXAMPLE), "--summarise", str(out)], check=True, text=True,
                             stdout=subprocess.PIPE, timeout=1800).stdout
    assert summary.splitlines()[1:] == printed.splitlines()[-3:-1]
    assert "p(last)" in summary.splitlines()[2] and "p(" not in summary.splitlines()[1]
