"""The local executor: blocks of trials give the same files as whole runs; sweeps; the executor options' errors."""
from __future__ import annotations

import csv
import sys

import pytest
import torch
from executor_cases import CONFIG, TINY, run_local

from pts_torchrl.cli import main
from pts_torchrl.config import ConfigError, load_config
from pts_torchrl.experiments.blocks import Block, BlockResult
from pts_torchrl.executors.sweep import parse_grid
from pts_torchrl.trainers.checkpoint import load_checkpoint
from pts_torchrl.experiments.experiment import Experiment


def test_blocks_of_trials_write_the_same_results_as_whole_runs(tmp_path):
    whole = run_local(tmp_path / "whole")
    blocks = run_local(tmp_path / "blocks", "--trials-per-task", "3")  # blocks of 3 and 1 trials
    assert blocks == whole and len(whole) == 4  # episodes.csv, source-4, two target runs
    assert not list((tmp_path / "blocks" / "runs" / "blocks").glob("*.pt"))


def test_resume_reuses_finished_blocks(tmp_path):
    out = tmp_path / "mc"
    run_local(out, "--trials-per-task", "2")
    target = out / "runs" / "target-4-pts.pt"
    reference = load_checkpoint(target)
    # a driver killed after the first block of a target run: that block's file, no run file, no episodes.csv
    (out / "episodes.csv").unlink()
    target.unlink()
    experiment = Experiment(load_config(out / "config.yaml"), out)
    spec = next(s for s in experiment.plan if s.name == "target-4-pts")
    marked = reference["steps"][:2] + 1000  # a block that is re-used, not recomputed, shows its mark
    experiment.save_block(Block(spec, 0, 2), BlockResult(marked, reference["returns"][:2], None))
    assert main(["resume", str(out), "--trials-per-task", "2", "--quiet"]) == 0
    resumed = load_checkpoint(target)
    assert torch.equal(resumed["steps"][:2], marked) and torch.equal(resumed["steps"][2:], reference["steps"][2:])
    assert f",target,4,pts,0,1,{int(marked[0, 0])}," in (out / "episodes.csv").read_text()


def test_a_two_by_one_sweep_writes_one_directory_per_point_and_a_summary(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["sweep", CONFIG, *TINY, "--grid", "transfer.pts.beta=[0.05, 0.1]", "--grid", "seed=[3]", "--out", str(out)]
    assert main(args) == 0
    points = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert points == ["00-beta=0.05_seed=3", "01-beta=0.1_seed=3"]
    for point in points:
        assert (out / point / "REPORT.md").exists() and (out / point / "stats.csv").exists()
    for name in ("sweep.csv", "sweep.png", "SWEEP.md", "grid.json"):
        assert (out / name).exists(), name
    with (out / "sweep.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    area = {(r["point"], r["method"]): float(r["mean"]) for r in rows if r["window"] == "area"}
    assert area[(points[0], "base")] == area[(points[1], "base")]  # beta changes PTS only
    for point in points:  # the summary is the points' own statistics
        with (out / point / "stats.csv").open() as handle:
            stat = next(r for r in csv.DictReader(handle) if r["window"] == "area" and r["method_b"] == "pts")
        assert area[(point, "pts")] == float(stat["mean_b"]) and area[(point, "base")] == float(stat["mean_a"])
    assert all(r["p_vs_base"] for r in rows if r["method"] == "pts")
    summary = (out / "SWEEP.md").read_text()
    assert "| 01-beta=0.1_seed=3 |" in summary and "## Window `area`" in summary
    before = (out / "sweep.csv").read_bytes()
    assert main(args) == 0  # a finished sweep is re-used, not re-run
    assert (out / "sweep.csv").read_bytes() == before


@pytest.mark.parametrize("args, message", [
    (["--address", "127.0.0.1:6379"], "--executor ray"),
    (["--trials-per-task", "0"], "positive"),
])
def test_bad_executor_options_are_one_line_errors(tmp_path, capsys, args, message):
    assert main(["run", CONFIG, *TINY, "--out", str(tmp_path / "x"), *args]) == 2
    assert message in capsys.readouterr().err


def test_the_ray_executor_without_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    assert main(["run", CONFIG, *TINY, "--out", str(tmp_path / "x"), "--executor", "ray"]) == 2
    assert "pip install 'pts-torchrl[ray]'" in capsys.readouterr().err and not (tmp_path / "x").exists()


@pytest.mark.parametrize("grid, message", [
    (["beta=0.1"], "expected KEY="), (["beta=[]"], "expected"), (["a=[1]", "a=[2]"], "twice"),
])
def test_bad_grids_name_the_problem(grid, message):
    with pytest.raises(ConfigError, match=message):
        parse_grid(grid)
