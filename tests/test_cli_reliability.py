"""Issue 27's probe of the command line: each defect reproduced (data loss, silently wrong results, late checks)."""
from __future__ import annotations

import errno
import json
import os
import subprocess
from pathlib import Path

import pytest
import torch

from pts_torchrl.cli import main
from pts_torchrl.executors import sweep
from pts_torchrl.experiments.experiment import Experiment, all_finite
from pts_torchrl.trainers.results_dir import DirectoryLock

TINY = ["--set", "trials=2", "--set", "source.episodes=2", "--set", "transfer.source_episodes=[2]",
        "--set", "transfer.methods=[base, pts]", "--set", "target.episodes=2",
        "--set", "target.env.max_episode_steps=300", "--quiet"]
CONFIG = "configs/mountain_car.yaml"


def _run(out: Path, *extra: str) -> int:
    return main(["run", CONFIG, *TINY, *extra, "--out", str(out)])


def _error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("pts-torchrl: error:") and "\n" not in err and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not p.is_symlink() and p.name != ".lock"}


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("finished") / "mc"
    assert _run(out) == 0
    return out


@pytest.fixture(scope="module")
def finished_seed1(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("finished1") / "mc"
    assert _run(out, "--set", "seed=1") == 0
    return out


def _copy(source: Path, to: Path) -> Path:
    subprocess.run(["cp", "-a", str(source), str(to)], check=True)
    return to


# 1. sweep --force deleted the old sweep before the new one was checked
def test_sweep_force_checks_the_new_sweep_before_deleting_the_old_one(finished, tmp_path, capsys):
    out = tmp_path / "S"
    out.mkdir()
    _copy(finished, out / "00-seed=0")
    (out / "grid.json").write_text('{"seed": [0]}\n')
    before = _files(out)
    assert main(["sweep", CONFIG, *TINY, "--grid", "trials=[1000000000]", "--out", str(out), "--force"]) == 2
    _error(capsys, "memory")
    assert _files(out) == before


# 2. symlinks inside a results directory were followed when writing
@pytest.mark.parametrize("name", [".lock", "REPORT.md"])
def test_report_never_writes_through_a_link(finished, tmp_path, capsys, name):
    out = _copy(finished, tmp_path / "D")
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (out / name).unlink(missing_ok=True)
    (out / name).symlink_to(victim)
    assert main(["report", str(out)]) == 2
    _error(capsys, f"{out / name} is a symbolic link", "remove the link")
    assert victim.read_text() == "precious\n"


def test_resume_never_writes_through_a_linked_episodes_csv(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    victim = tmp_path / "victim.csv"
    victim.write_text("precious\n")
    (out / "episodes.csv").unlink()
    (out / "episodes.csv").symlink_to(victim)
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "episodes.csv is a symbolic link")
    assert victim.read_text() == "precious\n"


# 3. an unreachable Ray address: the error comes before anything is written
def test_a_ray_address_that_cannot_be_joined_writes_nothing(tmp_path, monkeypatch, capsys):
    ray = pytest.importorskip("ray")
    import socket

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    address = f"127.0.0.1:{listener.getsockname()[1]}"

    def refuse(*args, **kwargs):
        raise ConnectionError("the GCS at that address does not answer")

    monkeypatch.setattr(ray, "init", refuse)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    try:
        assert _run(tmp_path / "out", "--executor", "ray", "--address", address) == 2
    finally:
        listener.close()
    _error(capsys, f"could not join Ray at {address}")
    assert not (tmp_path / "out").exists()


# 4, 5, 10. values refused before anything runs
@pytest.mark.parametrize(("setting", "words"), [
    ("source.learner.alpha=1e300", ["source.learner.alpha", "must lie in"]),
    ("source.shaping.scale=1e308", ["source.shaping.scale", "must lie in"]),
    ("target.learner.initial_value=1e300", ["target.learner.initial_value", "must lie in"]),
    ("transfer.initial_value_overrides={pts: 1e300}", ["transfer.initial_value_overrides.pts", "must lie in"]),
    ("profile=x/../../../esc", ["--profile NAME, not --set"]),
    ("profile=paper", ["--profile NAME, not --set"]),
])
def test_values_that_would_give_nan_weights_or_a_wrong_label_are_refused(tmp_path, capsys, setting, words):
    assert _run(tmp_path / "out", "--set", setting) == 2
    _error(capsys, *words)
    assert not (tmp_path / "out").exists()


def test_a_run_that_diverges_is_an_error_not_nan_weights(tmp_path, capsys):
    settings = ["trials=4", "source.episodes=4", "transfer.source_episodes=[4]", "target.episodes=3",
                "transfer.methods=[pts]", "source.env.max_episode_steps=300", "target.env.max_episode_steps=200",
                "seed=3", "transfer.pts.beta=0.5"]  # Phi's updates overflow within 3 episodes
    assert main(["run", CONFIG, *[a for s in settings for a in ("--set", s)], "--quiet", "--out", str(tmp_path)]) == 2
    _error(capsys, "run target-4-pts diverged", "lower transfer.pts.beta")
    assert not (tmp_path / "runs" / "target-4-pts.pt").exists()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_divergence_check_finds_one_nan_or_infinity_in_a_table(dtype):
    large = torch.finfo(torch.float32).max / 2 if dtype == torch.float32 else 1e300  # a float32 sum would overflow
    table = torch.full((3, 2, 1000), large, dtype=dtype)
    assert all_finite(table)
    for bad in (float("nan"), float("inf"), -float("inf")):
        spoiled = table.clone()
        spoiled[2, 1, 999] = bad
        assert not all_finite(spoiled)


def test_a_profile_name_in_a_config_file_cannot_leave_results(tmp_path, monkeypatch, capsys):
    text = (Path(CONFIG)).read_text().replace("  quick:", "  x/../../../esc:", 1)
    assert "x/../../../esc:" in text
    (tmp_path / "c.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "c.yaml", "--profile", "x/../../../esc", *TINY]) == 2
    _error(capsys, "profile: must be a name")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


def test_a_mario_state_count_is_checked_before_the_source_phase(tmp_path, capsys):
    assert main(["run", "configs/mario.yaml", "--set", "source.features.n_states=10", "--out", str(tmp_path / "o")]) == 2
    _error(capsys, "source.features.n_states: must be 7072")
    assert not (tmp_path / "o").exists()


# 6. locking: the directory itself, and a sweep's points
def test_deleting_the_lock_file_does_not_let_a_second_process_in(tmp_path):
    with DirectoryLock(tmp_path):
        (tmp_path / ".lock").unlink()
        with pytest.raises(ValueError, match="in use by pts-torchrl process"):
            DirectoryLock(tmp_path)


def test_a_sweep_locks_its_points(finished, tmp_path, monkeypatch, capsys):
    out = tmp_path / "S"
    seen = {}

    def during(points, grid, sweep_out, executor):
        point = points[0].out
        seen["resume"] = main(["resume", str(point), "--quiet"])
        seen["resume_err"] = capsys.readouterr().err
        seen["force"] = _run(point, "--force")
        seen["force_err"] = capsys.readouterr().err
        return sweep_out / "SWEEP.md"

    monkeypatch.setattr(sweep, "run_sweep", during)
    assert main(["sweep", CONFIG, *TINY, "--grid", "seed=[0]", "--out", str(out)]) == 0
    assert seen["resume"] == 2 and "in use by pts-torchrl process" in seen["resume_err"]
    assert seen["force"] == 2 and "in use by pts-torchrl process" in seen["force_err"]


# 7. report and resume read only the files of the run's manifest
def test_report_refuses_an_edited_config(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "config.yaml").write_text((out / "config.yaml").read_text().replace("seed: 0", "seed: 7"))
    assert main(["report", str(out)]) == 2
    _error(capsys, "config.yaml was edited", "seed: 0 -> 7")


def test_report_refuses_another_runs_or_an_edited_episodes_csv(finished, finished_seed1, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "episodes.csv").write_bytes((finished_seed1 / "episodes.csv").read_bytes())
    assert main(["report", str(out)]) == 2
    _error(capsys, "episodes.csv is not the file this run wrote")
    lines = (finished / "episodes.csv").read_text().splitlines()
    lines[1] = ",".join(lines[1].split(",")[:-1] + ["nan"])
    (out / "episodes.csv").write_text("\n".join(lines) + "\n")
    assert main(["report", str(out)]) == 2
    _error(capsys, "episodes.csv is not the file this run wrote")


def test_resume_refuses_a_run_file_of_another_seed(finished, finished_seed1, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "runs" / "target-2-pts.pt").write_bytes((finished_seed1 / "runs" / "target-2-pts.pt").read_bytes())
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "target-2-pts.pt belongs to another run")


def test_resume_refuses_a_policy_of_another_seed(finished, finished_seed1, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "policies" / "source-2.pt").write_bytes((finished_seed1 / "policies" / "source-2.pt").read_bytes())
    (out / "runs" / "target-2-pts.pt").unlink()
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "source-2.pt is the policy of another run")


# 8. a full disk: a one-line error, no temporary file, the old file intact
def _full_disk_for(monkeypatch, part: str) -> None:
    real = os.write

    def write(fd, data):
        if part in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)


def test_a_full_disk_while_saving_a_run_is_a_one_line_error_and_leaves_no_temporary(tmp_path, monkeypatch, capsys):
    _full_disk_for(monkeypatch, ".source-2.pt.tmp-")
    out = tmp_path / "out"
    assert _run(out) == 2
    _error(capsys, "disk full", "source-2.pt")
    assert not [p for p in tmp_path.rglob("*") if ".tmp-" in p.name]


def test_a_full_disk_while_rewriting_episodes_keeps_the_old_file(finished, tmp_path, monkeypatch, capsys):
    out = _copy(finished, tmp_path / "D")
    before = (out / "episodes.csv").read_bytes()
    _full_disk_for(monkeypatch, ".episodes.csv.tmp-")
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "disk full", "episodes.csv")
    assert (out / "episodes.csv").read_bytes() == before
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


# 11. --force leftovers
def test_resume_names_results_a_force_swap_left_aside(finished, tmp_path, capsys):
    aside = _copy(finished, tmp_path / ".D.old-4242")
    assert main(["resume", str(tmp_path / "D"), "--quiet"]) == 2
    _error(capsys, f"`mv {aside} {tmp_path / 'D'}` restores them")


def test_force_removes_the_temporary_directory_of_a_killed_force_run(finished, tmp_path):
    out = _copy(finished, tmp_path / "D")
    abandoned = tmp_path / ".D.new-4242"
    abandoned.mkdir()
    (abandoned / "config.yaml").write_text("half a run\n")
    assert _run(out, "--force") == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]


def test_force_refuses_an_out_that_is_a_link(finished, tmp_path, capsys):
    real = _copy(finished, tmp_path / "real")
    before = _files(real)
    (tmp_path / "L").symlink_to(real)
    assert _run(tmp_path / "L", "--force") == 2
    _error(capsys, "is a symbolic link", f"--out {real}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["L", "real"] and _files(real) == before


def test_an_out_that_is_a_link_to_a_directory_is_used_without_force(tmp_path, capsys):
    (tmp_path / "real").mkdir()
    (tmp_path / "L").symlink_to(tmp_path / "real")
    assert _run(tmp_path / "L") == 0
    assert main(["resume", str(tmp_path / "L"), "--quiet"]) == 0 and main(["report", str(tmp_path / "L")]) == 0
    assert (tmp_path / "real" / "REPORT.md").is_file() and (tmp_path / "L").is_symlink()


# 12. smaller points
def test_deeply_nested_yaml_and_manifest_are_one_line_errors(finished, tmp_path, capsys):
    (tmp_path / "deep.yaml").write_text("a: " + "[" * 20000 + "]" * 20000 + "\n")
    assert main(["run", str(tmp_path / "deep.yaml")]) == 2
    _error(capsys, "nested too deeply")
    out = _copy(finished, tmp_path / "D")
    (out / "manifest.json").write_text("[" * 100000 + "]" * 100000)
    assert main(["resume", str(out), "--quiet"]) == 2
    err = _error(capsys, "manifest.json is missing or damaged", "--out NEW_DIR")
    assert "--force" not in err  # --force refuses a directory without a manifest


def test_a_stray_file_in_blocks_is_named(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "runs" / "blocks").mkdir()
    (out / "runs" / "blocks" / "notes.pt").write_text("mine")
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "notes.pt is not a block file", "move it out")


def test_a_deleted_policy_names_the_fix(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "policies" / "source-2.pt").unlink()
    (out / "runs" / "target-2-pts.pt").unlink()
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "source-2.pt is missing", f"delete {out / 'runs' / 'source-2.pt'}", "resume")


def test_ctrl_c_during_report_says_how_to_write_it_again(finished, tmp_path, monkeypatch, capsys):
    import pts_torchrl.analysis.report as report

    out = _copy(finished, tmp_path / "D")

    def interrupt(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_report", interrupt)
    assert main(["report", str(out)]) == 130
    err = capsys.readouterr().err
    assert "nothing was written" not in err and f"`pts-torchrl report {out}` writes" in err


def test_a_damaged_run_file_is_found_before_any_run_is_computed(finished, tmp_path, monkeypatch, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "runs" / "target-2-pts.pt").unlink()
    (out / "runs" / "source-2.pt").write_bytes(b"junk")
    ran = []
    monkeypatch.setattr(Experiment, "run_one", lambda self, spec: ran.append(spec.name))
    assert main(["resume", str(out), "--quiet"]) == 2
    _error(capsys, "source-2.pt is damaged")
    assert ran == []


# the survivor: --force and a foreign file kept inside a results directory
def test_force_refuses_a_results_directory_holding_a_foreign_file(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path / "D")
    (out / "my_notes.txt").write_text("mine")
    assert _run(out, "--force") == 2
    _error(capsys, "not a pts-torchrl results directory")
    assert (out / "my_notes.txt").read_text() == "mine" and json.loads((out / "manifest.json").read_text())
