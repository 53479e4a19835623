"""Smoke test of benchmarks/envs.py with tiny settings."""
from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "envs.py"


def test_benchmark_script_prints_one_json_object_per_measurement(monkeypatch, capsys):
    argv = [str(SCRIPT), "--json", "--seconds", "0.01", "--repeats", "1", "--batch-sizes", "1", "3"]
    argv += ["--envs", "mountain_car", "cart_pole"]
    monkeypatch.setattr(sys, "argv", argv)
    runpy.run_path(str(SCRIPT), run_name="__main__")
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 2 * 2 * 3
    assert {row["path"] for row in rows} == {"envbase", "pure_loop", "pure_step"}
    for row in rows:
        assert row["env_steps_per_s"] > 0
        assert abs(row["env_steps_per_s"] - row["calls_per_s"] * row["batch_size"]) < 1.0
