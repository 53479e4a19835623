"""Smoke tests of benchmarks/learners.py, throughput.py and parts.py at their smallest setting (--quick)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def run_json(script: str, *args: str) -> list[dict]:
    # a generous limit: CI is a loaded 2-core machine, where --quick takes minutes, not seconds
    out = subprocess.run([sys.executable, str(BENCHMARKS / script), "--quick", "--json", *args], check=True, text=True,
                         stdout=subprocess.PIPE, timeout=1800).stdout
    return [json.loads(line) for line in out.splitlines()]


@pytest.mark.slow  # CI: about 2 min (compiles and times every case); the torch-path smoke test below stays
def test_learners_script_measures_both_paths():
    rows = run_json("learners.py")
    assert {(row["case"], row["path"]) for row in rows} == {(c, p) for c in ("mc2d-qlambda", "mc3d-sarsa")
                                                            for p in ("fused", "torch")}
    for row in rows:
        assert set(row) == {"case", "path", "batch", "agent_steps_per_s", "peak_rss_mb", "agent_steps_per_cpu_s"}
        assert row["agent_steps_per_s"] > 0 and row["peak_rss_mb"] > 0


@pytest.mark.slow  # CI: about 4 min (compiles and times every case)
def test_throughput_script_measures_every_case_or_notes_a_skip_and_estimates_the_paper():
    rows = run_json("throughput.py")
    *cases, estimate = rows
    assert [row["case"] for row in cases][:5] == ["mc2d-qlambda", "mc3d-sarsa-pts-ppr", "heavy-cartpole-qlambda-pts",
                                                 "mario-qlambda-pts", "mushroomrl-mc2d"]
    assert len(cases) == 5 + 11  # then every other phase and method of the three plans
    for row in cases:
        assert {"case", "batch", "agent_steps_per_s", "peak_rss_mb"} <= set(row)
        if "skipped" in row:
            assert row["case"] in ("mario-qlambda-pts", "mushroomrl-mc2d") and row["skipped"]
        else:
            assert row["agent_steps_per_s"] > 0 and row["peak_rss_mb"] > 0
    assert estimate["estimate"] == "reproduce all --profile paper" and estimate["minutes"] > 0
    assert {"mountain_car/mc2d-qlambda", "mountain_car/mc3d-sarsa-base", "cart_pole/cartpole-qlambda-angle",
            "cart_pole/heavy-cartpole-qlambda-pts-ppr"} <= set(estimate["parts"])


def test_the_paper_estimate_times_each_run_at_the_rate_of_its_phase_and_method(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import throughput
    from pts_torchrl.config import load_config
    from pts_torchrl.experiments.experiment import plan_runs

    cases = [*throughput.CASES, *throughput.RUN_CASES]
    rows = [{"case": case, "batch": 100, "agent_steps_per_s": 1000 * (i + 1)} for i, case in enumerate(cases)]
    rate = {row["case"]: row["agent_steps_per_s"] for row in rows}
    source_case = {"mountain_car": "mc2d-qlambda", "cart_pole": "cartpole-qlambda-angle", "mario": "mario-source-qlambda"}
    target_case = {"mountain_car": "mc3d-sarsa", "cart_pole": "heavy-cartpole-qlambda", "mario": "mario-qlambda"}
    by_hand = {}
    for family, name in throughput.FAMILIES.items():
        cfg = load_config(throughput.CONFIGS / name, "paper")
        for spec in plan_runs(cfg):  # each run: trials x episodes x its mean length, at its own case's rate
            case = source_case[family] if spec.phase == "source" else \
                f"{target_case[family]}-{spec.method.replace('+', '-')}"
            steps = cfg.trials * spec.episodes * throughput.MEAN_EPISODE_STEPS[family][spec.name]
            by_hand[family] = by_hand.get(family, 0.0) + steps / rate[case] / 60
    estimate = throughput.paper_estimate(rows)
    assert estimate["not_included"] == []
    assert estimate["families"] == {family: round(minutes, 1) for family, minutes in by_hand.items()}
    assert estimate["minutes"] == round(sum(by_hand.values()), 1)
    missing = throughput.paper_estimate([row for row in rows if row["case"] != "mc3d-sarsa-ppr"])
    assert missing["not_included"] == ["mountain_car (no mc3d-sarsa-ppr rate)"]


def test_parts_script_times_every_part_and_the_loop():
    (row,) = run_json("parts.py")
    ns = row["ns_per_agent_step"]
    assert list(ns) == ["env", "tiles", "q_reads", "choose", "update", "draws", "sum", "loop", "loop_cpu"]
    assert all(value > 0 for value in ns.values())
    assert ns["sum"] == pytest.approx(sum(ns[part] for part in ("env", "tiles", "q_reads", "choose", "update", "draws")),
                                      abs=0.2)


def test_throughput_script_runs_the_torch_path():
    rows = run_json("throughput.py", "--backend", "torch", "--cases", "mc2d-qlambda", "mc3d-sarsa-pts-ppr")
    assert [(row["case"], row["path"]) for row in rows[:-1]] == [("mc2d-qlambda", "torch"), ("mc3d-sarsa-pts-ppr", "torch")]
    assert all(row["agent_steps_per_s"] > 0 for row in rows[:-1])


def test_the_torch_paths_source_tables_are_learned_in_blocks_and_repeated(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import throughput

    monkeypatch.setattr(throughput, "SOURCE_EPISODES", 2)
    monkeypatch.setattr(throughput, "SOURCE_BATCH", 2)
    table = throughput.source_table("mc3d-sarsa-pts-ppr", 5, "torch")
    assert table.shape == (5, 3, 1694)
    assert torch.equal(table[0], table[2]) and torch.equal(table[0], table[4]) and torch.equal(table[1], table[3])
    assert not torch.equal(table[0], table[1])
    assert throughput.table_bytes("mc3d-sarsa-pts-ppr", 10, "cpu") == 2 * 10 * 5 * 14 * 11**4 * 8


def test_throughput_script_applies_config_overrides_and_then_gives_no_estimate():
    rows = run_json("throughput.py", "--cases", "mc2d-qlambda", "--set", "source.learner.lmbda=0")
    assert len(rows) == 1 and rows[0]["case"] == "mc2d-qlambda" and rows[0]["agent_steps_per_s"] > 0
    assert rows[0]["overrides"] == ["source.learner.lmbda=0"]


def test_floors_script_times_the_draws_and_the_torch_paths_trace_calls():
    draws, traces = run_json("floors.py")
    assert draws["floor"] == "draws" and draws["ns_per_agent_step"] > 0 and draws["max_agent_steps_per_s_per_core"] > 0
    assert traces["floor"] == "torch-traces" and traces["case"] == "mc2d-qlambda" and traces["batch"] == 2
    assert set(traces["calls_us"]) == {"start_step", "read_values", "finish_step"}
    assert 0 < traces["trace_calls_us"] <= traces["step_us_profiled"]


def test_profile_run_names_numba_symbols_and_maps_a_compiled_function_to_its_address(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    import shutil

    import numba
    import profile_run

    mangled = "_ZN11pts_torchrl7kernels6traces6valuesB3v44B40c8tJTIeFIjxB2IKSgI4CrvSCKg1MMVC_2fAwA_3dE309LazyTraces"
    assert profile_run.python_name(mangled) == "kernels.traces.values"
    assert profile_run.python_name("__cos_fma") == "__cos_fma"
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) is not installed")

    @numba.njit  # compiled here, not loaded from a cache: numba keeps its object code
    def triple(x):
        return 3 * x

    assert triple(2) == 6
    assert profile_run.write_perf_map(tmp_path / "perf.map") > 0
    (cres,) = triple.overloads.values()
    entry = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    rows = [row.split() for row in (tmp_path / "perf.map").read_text().splitlines()]
    named = {int(address, 16): name for address, _, name in rows}
    assert named[entry].startswith("test_benchmark_scripts.") and named[entry].endswith(".triple")  # not its wrapper


def test_run_rates_clocks_every_run_of_the_plan_and_sets_it_beside_its_case(tmp_path):
    from pts_torchrl.trainers.checkpoint import load_checkpoint

    cases = tmp_path / "rows.jsonl"
    cases.write_text(json.dumps({"case": "heavy-cartpole-qlambda-pts", "batch": 100, "agent_steps_per_s": 1000}) + "\n")
    out = subprocess.run([sys.executable, str(BENCHMARKS / "run_rates.py"), "cart_pole.yaml", "--profile", "quick",
                          "--set", "trials=2", "--cases", str(cases), "--out", str(tmp_path / "run")], check=True,
                         text=True, stdout=subprocess.PIPE, timeout=1800).stdout
    header, *runs, whole = [json.loads(line) for line in out.splitlines()]
    assert header["config"] == "cart_pole.yaml" and header["overrides"] == ["trials=2"]
    plan = json.loads((tmp_path / "run" / "runs.json").read_text())
    assert [row["run"] for row in runs] == [spec["name"] for spec in plan]
    for row in runs:  # the clocked agent-steps are the run's own: every step of every episode of every trial
        steps = load_checkpoint(tmp_path / "run" / "runs" / f"{row['run']}.pt")["steps"]
        assert row["agent_steps"] == int(steps.sum()) > 0
        assert row["wall_s"] > 0 and row["cpu_s"] > 0
    pts = next(row for row in runs if row["run"] == "target-100-pts")
    assert pts["case"] == "heavy-cartpole-qlambda-pts" and pts["run_over_case"] == round(pts["agent_steps_per_s"] / 1000, 3)
    assert "run_over_case" not in next(row for row in runs if row["run"] == "target-100-base")
    assert whole["agent_steps"] == sum(row["agent_steps"] for row in runs)
    assert whole["wall_s"] >= sum(row["wall_s"] for row in runs) - 0.1 and "estimate_min" not in whole
