"""Results safety of the command line: --force, locks, edited configs, checksums, one-line errors, signals."""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from pts_torchrl.cli import main
from pts_torchrl.experiments.experiment import Experiment

ROOT = Path(__file__).resolve().parent.parent
TINY = ["--set", "trials=2", "--set", "source.episodes=2", "--set", "transfer.source_episodes=[2]",
        "--set", "transfer.methods=[base, pts]", "--set", "target.episodes=2",
        "--set", "target.env.max_episode_steps=300", "--quiet"]


def _run(out: Path, *extra: str) -> int:
    return main(["run", "configs/mountain_car.yaml", *TINY, *extra, "--out", str(out)])


def _one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("pts-torchrl: error:") and "\n" not in err and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("finished") / "mc"
    assert _run(out) == 0
    return out


def _copy(finished: Path, tmp_path: Path) -> Path:
    out = tmp_path / "copy"
    subprocess.run(["cp", "-a", str(finished), str(out)], check=True)
    return out


def test_force_refuses_a_directory_that_is_not_a_results_directory(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "sub").mkdir()
    assert _run(tmp_path, "--force") == 2
    _one_line_error(capsys, "not a pts-torchrl results directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "sub"]


def test_force_keeps_the_old_results_until_the_new_run_has_saved(finished, tmp_path, monkeypatch, capsys):
    out = _copy(finished, tmp_path)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"}

    def fail(self, spec):
        raise MemoryError("no room")

    monkeypatch.setattr(Experiment, "run_one", fail)
    assert _run(out, "--force") == 2
    _one_line_error(capsys, "no room")
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"}
    assert after == before and sorted(p.name for p in tmp_path.iterdir()) == ["copy"]  # no temporary left
    monkeypatch.undo()
    assert _run(out, "--force", "--set", "seed=5") == 0  # a recognised results directory is replaced
    assert "seed: 5" in (out / "config.yaml").read_text()


def test_resume_refuses_an_edited_config_and_says_what_changed(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path)
    text = (out / "config.yaml").read_text()
    (out / "config.yaml").write_text(text.replace("seed: 0", "seed: 1").replace("trials: 2", "trials: 3"))
    assert main(["resume", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "config.yaml was edited after the run started", "seed: 0 -> 1", "trials: 2 -> 3")
    (out / "config.yaml").write_text("# a comment\n" + text)  # a layout edit changes no value
    assert main(["resume", str(out), "--quiet"]) == 0


def test_a_tampered_run_file_is_refused(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path)
    run_file = out / "runs" / "target-2-pts.pt"
    with zipfile.ZipFile(run_file) as archive:  # torch.save's zip: flip the bytes of the steps tensor
        member = next(i for i in archive.infolist() if i.filename.endswith("/data/0"))
    data = bytearray(run_file.read_bytes())
    name_length, extra_length = struct.unpack("<HH", data[member.header_offset + 26:member.header_offset + 30])
    start = member.header_offset + 30 + name_length + extra_length  # torch pads the local header's extra field
    data[start:start + 8] = bytes(b ^ 0xFF for b in data[start:start + 8])
    run_file.write_bytes(bytes(data))
    (out / "episodes.csv").unlink()
    assert main(["resume", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "target-2-pts.pt", "checksum mismatch")


def test_report_cross_checks_episodes_against_the_config(finished, tmp_path, capsys):
    from pts_torchrl.analysis.report import write_report

    out = _copy(finished, tmp_path)
    lines = (out / "episodes.csv").read_text().splitlines()
    (out / "episodes.csv").write_text(lines[0] + "\n")
    assert main(["report", str(out)]) == 2  # the command line: not the file the run wrote (its manifest hash)
    _one_line_error(capsys, "episodes.csv is not the file this run wrote", f"pts-torchrl resume {out}")
    with pytest.raises(ValueError, match="holds no episodes"):  # the Python API checks the table itself
        write_report(out)
    (out / "episodes.csv").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(ValueError, match="method=pts\\) should have 2 trials x 2 episodes"):
        write_report(out)


def test_a_damaged_policy_and_a_binary_config_are_one_line_errors_and_debug_shows_the_traceback(
        finished, tmp_path, capsys):
    out = _copy(finished, tmp_path)
    (out / "policies" / "source-2.pt").write_bytes(b"junk")
    (out / "runs" / "target-2-pts.pt").unlink()
    assert main(["resume", str(out), "--quiet"]) == 2
    _one_line_error(capsys, "source-2.pt", "corrupt or truncated")
    (tmp_path / "binary.yaml").write_bytes(bytes(range(256)))
    assert main(["run", str(tmp_path / "binary.yaml")]) == 2
    _one_line_error(capsys, "not UTF-8")
    assert main(["run", str(tmp_path / "binary.yaml"), "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_an_out_under_a_file_and_a_memory_refusal_write_nothing(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert _run(tmp_path / "file" / "out") == 2
    _one_line_error(capsys, "Not a directory")
    assert _run(tmp_path / "huge", "--set", "target.features.tiles_per_dim=100000") == 2
    _one_line_error(capsys, "of memory", "tiles_per_dim")
    assert not (tmp_path / "huge").exists()


def test_sigint_names_the_real_directory(tmp_path, monkeypatch, capsys):
    def interrupt(self, spec):
        raise KeyboardInterrupt

    monkeypatch.setattr(Experiment, "run_one", interrupt)
    assert _run(tmp_path / "fresh") == 130
    assert f"`pts-torchrl resume {tmp_path / 'fresh'}` continues" in capsys.readouterr().err


def test_a_second_run_into_a_locked_directory_is_refused_and_sigterm_gives_the_resume_hint(tmp_path, capsys):
    out = tmp_path / "busy"
    settings = ["--set", "trials=2", "--set", "source.episodes=200", "--set", "transfer.source_episodes=[200]",
                "--set", "transfer.methods=[pts]", "--set", "target.episodes=2000", "--set", "checkpoint_every_s=0.05",
                "--quiet"]
    first = subprocess.Popen([sys.executable, "-m", "pts_torchrl", "run", "configs/mountain_car.yaml", *settings,
                              "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        while not list(out.glob("checkpoint/*.pt")) and first.poll() is None:
            time.sleep(0.05)
        assert first.poll() is None, first.stderr.read()
        assert main(["run", "configs/mountain_car.yaml", *settings, "--out", str(out), "--force"]) == 2
        _one_line_error(capsys, f"in use by pts-torchrl process {first.pid}")
        assert main(["resume", str(out), "--quiet"]) == 2
        _one_line_error(capsys, f"in use by pts-torchrl process {first.pid}")
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 143
    assert err.strip().endswith(f"terminated (SIGTERM); `pts-torchrl resume {out}` continues from the last checkpoint")
