"""The Ray executor on a local 2-CPU Ray: the same bytes as the local run, worker and driver faults, a sweep."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from executor_cases import CONFIG, TINY, results, run_local

from pts_torchrl.cli import main
from pts_torchrl.executors import schedule

ray = pytest.importorskip("ray", reason="the Ray executor tests need the ray extra: pip install -e '.[test,ray]'")

RAY = ["--executor", "ray", "--trials-per-task", "2"]
pytestmark = pytest.mark.xdist_group("ray")  # under pytest-xdist, one worker runs the module: one local Ray


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    """One local Ray for the whole module (its start-up is the slow part)."""
    ray.init(num_cpus=2, log_to_driver=False, include_dashboard=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, bytes]:
    return run_local(tmp_path_factory.mktemp("local") / "mc")


def test_run_and_reproduce_on_ray_write_the_local_bytes(tmp_path, reference):
    assert main(["run", CONFIG, *TINY, "--out", str(tmp_path / "run"), *RAY]) == 0
    assert results(tmp_path / "run") == reference
    assert main(["reproduce", "mountain-car", "--profile", "quick", *TINY, "--out", str(tmp_path / "rep"), *RAY]) == 0
    assert results(tmp_path / "rep") == reference
    assert not list((tmp_path / "run" / "runs" / "blocks").glob("*.pt"))


def _task_workers() -> list[int]:
    """Pids of Ray workers executing a block (Ray titles a busy worker ``ray::<function>``)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and (entry / "cmdline").read_bytes().startswith(b"ray::run_block_task"):
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds Ray's worker processes through /proc")
def test_a_killed_worker_is_retried_and_the_results_are_identical(tmp_path, reference):
    out, codes = tmp_path / "mc", []
    driver = threading.Thread(target=lambda: codes.append(main(["run", CONFIG, *TINY, "--out", str(out), *RAY])))
    driver.start()
    killed = None
    while driver.is_alive() and killed is None:
        pids = _task_workers()
        if pids:
            killed = pids[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    driver.join()
    assert killed is not None, "no task was seen running"
    assert codes == [0] and results(out) == reference


def test_a_killed_driver_is_resumed_reusing_every_finished_task(tmp_path, local_ray, reference, monkeypatch):
    out = tmp_path / "mc"
    command = [sys.executable, "-m", "pts_torchrl.cli", "run", CONFIG, *TINY, "--out", str(out), "--executor", "ray",
               "--address", local_ray, "--trials-per-task", "1"]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    blocks = out / "runs" / "blocks"
    while driver.poll() is None and not (blocks.is_dir() and any(blocks.glob("*.pt"))):
        time.sleep(0.01)
    driver.send_signal(signal.SIGKILL)
    driver.wait(timeout=600)
    assert not (out / "episodes.csv").exists(), "the run finished before the driver was killed"
    finished = {p.name for p in blocks.glob("*.pt")} | {p.name for p in (out / "runs").glob("*.pt")}
    assert finished
    handed_out, ready = [], schedule.Schedule.ready

    def recording(self):
        tasks = ready(self)
        handed_out.extend(tasks)
        return tasks

    monkeypatch.setattr(schedule.Schedule, "ready", recording)
    assert main(["resume", str(out), *RAY[:2], "--trials-per-task", "1", "--quiet"]) == 0
    assert results(out) == reference
    names = {t.block.name for t in handed_out}
    assert len(names) == len(handed_out) and not names & done_blocks(finished)
    assert len(names) == 3 * 4 - len(done_blocks(finished))  # 3 runs of 4 one-trial blocks


def done_blocks(finished: set[str]) -> set[str]:
    """The one-trial blocks that ``finished`` (block files and whole-run files) stands for."""
    names = set()
    for name in finished:
        stem = name.removesuffix(".pt")
        names |= {stem} if ".trials-" in stem else {f"{stem}.trials-{b}-{b}" for b in range(4)}
    return names


def test_a_two_by_one_sweep_on_ray_writes_the_local_summary(tmp_path):
    grid = ["--grid", "transfer.pts.beta=[0.05, 0.1]", "--grid", "seed=[3]"]
    assert main(["sweep", CONFIG, *TINY, *grid, "--out", str(tmp_path / "local")]) == 0
    assert main(["sweep", CONFIG, *TINY, *grid, "--out", str(tmp_path / "ray"), *RAY]) == 0
    for name in ("sweep.csv", "SWEEP.md"):
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "local" / name).read_bytes(), name
