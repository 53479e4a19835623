"""examples/dqn_transfer.py --quick runs end to end (both env variants) and prints and saves its table."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "dqn_transfer.py"


@pytest.mark.parametrize("extra, methods", [([], ["base", "ppr", "pts", "pts+ppr"]), (["--gym"], ["base", "pts+ppr"])])
def test_the_quick_dqn_transfer_run_prints_a_table_and_saves_settings_and_seeds(tmp_path, extra, methods):
    args = ["--quick", "--seeds", "2", "--methods", *methods, "--out", str(tmp_path), *extra]
    printed = subprocess.run([sys.executable, str(EXAMPLE), *args], check=True, text=True, stdout=subprocess.PIPE,
                             timeout=1200).stdout
    lines = printed.splitlines()
    header = lines.index(next(line for line in lines if line.startswith("method")))
    rows = lines[header + 1:header + 1 + len(methods)]
    assert [row.split()[0] for row in rows] == methods
    assert all(row.count("+-") == 3 for row in rows) and all(len(row.split(",")) == 3 for row in rows[1:])
    record = json.loads((tmp_path / "results.json").read_text())
    assert record["seeds"] == [0, 1] and record["settings"]["target_frames"] == 1024 and record["table"] in printed
    cap = record["settings"]["max_episode_steps"]
    for per_method in record["results"].values():
        assert list(per_method) == methods
        for r in per_method.values():
            assert 1 <= r["eval"] <= cap and 1 <= r["train"] <= cap and r["episodes"] >= 1024 // cap
            # the unshaped return, not r + F: -1 on a fall (pts_torchrl's Cart Pole), +1 per step (gymnasium's)
            assert r["return"] == r["train"] if extra else -1 <= r["return"] <= 0
    assert "training return, unshaped:" in printed
