"""REPORT.md on a fabricated results directory: claims that clearly hold and clearly fail."""
from __future__ import annotations

import gzip
import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pts_torchrl.analysis.claims import CLAIMS
from pts_torchrl.analysis.report import evaluate_claim, write_report
from pts_torchrl.analysis.results import EpisodeTable, ResultsError, curve_rows, read_results_episodes, write_episodes
from pts_torchrl.config import dump_config, load_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
TRIALS, EPISODES = 10, 100


def _results_dir(tmp_path: Path, *overrides: str) -> Path:
    cfg = load_config(CONFIGS / "cart_pole.yaml", "quick", [f"trials={TRIALS}", f"target.episodes={EPISODES}",
                                                            *overrides])
    tmp_path.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, tmp_path / "config.yaml")
    (tmp_path / "versions.json").write_text(json.dumps({"torch": "2.13", "pts_torchrl": "0.1.0"}))
    rng = np.random.default_rng(0)
    e = np.arange(1, EPISODES + 1)

    def rows(phase, k, method, mean_curve):
        steps = np.clip(np.rint(mean_curve + rng.normal(0, 10, (TRIALS, EPISODES))), 0, 1000).astype(int)
        return curve_rows("cart_pole", phase, k, method, steps, np.where(steps < 1000, -1.0, 0.0))

    flat = np.full(EPISODES, 200.0)
    data = rows("source", 0, "base", 100 + 2 * e)  # far below the 1000-step optimum: claim 4 holds
    # after 25 episodes: PPR jumps ahead, PTS is best overall: claim 5 holds
    data += rows("target", 25, "base", flat) + rows("target", 25, "ppr", np.where(e <= 10, 600.0, 250.0))
    data += rows("target", 25, "pts", flat + 300) + rows("target", 25, "pts+ppr", flat + 100)
    # after 100 episodes: PPR no better than base early: claim 6 fails
    data += rows("target", 100, "base", flat) + rows("target", 100, "ppr", flat)
    data += rows("target", 100, "pts", flat + 50) + rows("target", 100, "pts+ppr", flat)
    write_episodes(tmp_path / "episodes.csv", data)
    return tmp_path


def test_report_states_holds_and_fails(tmp_path):
    results = _results_dir(tmp_path)
    report = write_report(results)
    assert report == results / "REPORT.md"
    text = report.read_text()
    assert "| 4 | Fig. 4 | holds |" in text
    assert "| 5 | Fig. 5 | holds |" in text
    assert "| 6 | Fig. 6 | does not hold |" in text
    for n in (1, 2, 3, 7, 8, 9):
        assert f"| {n} | Fig. {n} | not run (this run is the cart_pole experiment) |" in text
    assert "![Fig. 4: Cart Pole (source task)](fig4_cart_pole_source.png)" in text
    assert "![Fig. 6: Heavy Cart Pole after 100 source episodes](fig6_cart_pole_target_100.png)" in text
    assert "| trials | 10 |" in text and "| seed | 0 |" in text and "| version: torch | 2.13 |" in text
    assert "one-sample t" in text and "Operationalisation:" in text
    assert "two one-sided Welch t-tests (TOST)" in text and "| plain Student's t p | passed |" in text
    assert "one-sided Welch t per block" in text
    for name in ("stats.csv", "fig4_cart_pole_source.png", "fig5_cart_pole_target_25.png",
                 "fig6_cart_pole_target_100.png"):
        assert (results / name).is_file()
    assert len((results / "stats.csv").read_text().splitlines()) == 1 + 2 * 3 * 6


def test_missing_method_is_not_run(tmp_path):
    results = _results_dir(tmp_path)
    cfg = load_config(results / "config.yaml")
    rows = [r for r in curve_rows("cart_pole", "target", 100, "base", np.ones((2, 5)), np.zeros((2, 5)))]
    outcome = evaluate_claim(CLAIMS[6], EpisodeTable.from_rows(rows), cfg)
    assert outcome == "not run (the transfer after 100 episodes lacks method(s) ppr, pts, pts+ppr)"
    assert evaluate_claim(CLAIMS[5], EpisodeTable.from_rows(rows), cfg) == \
        "not run (no transfer after 25 episodes in this run)"


def test_the_settings_name_each_tasks_pole_mass_gamma_and_episode_end(tmp_path):
    text = write_report(_results_dir(tmp_path, "target.learner.gamma=0.99",
                                     "target.learner.episode_end=authors_code")).read_text()
    assert "| source | cart_pole (pole mass 0.1), 100 episodes, q_lambda, gamma 1, lambda 0.95, episode end standard |" \
        in text
    assert (f"| target | cart_pole (pole mass 1), {EPISODES} episodes, q_lambda, gamma 0.99, lambda 0.95, "
            "episode end authors_code |") in text


def test_the_claims_table_script_puts_runs_side_by_side_and_reads_gzipped_episodes(tmp_path, capsys):
    plain = _results_dir(tmp_path / "plain")
    packed = _results_dir(tmp_path / "packed", "seed=1")
    with (packed / "episodes.csv").open("rb") as src, gzip.open(packed / "episodes.csv.gz", "wb") as dst:
        shutil.copyfileobj(src, dst)
    (packed / "episodes.csv").unlink()
    spec = importlib.util.spec_from_file_location("claims_table", CONFIGS.parent / "scripts" / "claims_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main([f"a={plain}", f"b={packed}"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[:5] == ["| claim | a | b |", "|---|---|---|", "| 4 | holds | holds |", "| 5 | holds | holds |",
                         "| 6 | does not hold | does not hold |"]
    assert any(line.startswith("| 5 | b | first 10: PPR better than base | Student's t") for line in lines)
    write_report(plain)  # the table's numbers are REPORT.md's, digit for digit
    report_rows = {line for line in (plain / "REPORT.md").read_text().splitlines() if line.startswith("| first 10:")}
    table_rows = {"|" + line.split("|", 3)[3] for line in lines if line.startswith("| 5 | a | first 10:")}
    assert table_rows and table_rows <= report_rows
    with pytest.raises(ResultsError, match="neither episodes.csv nor episodes.csv.gz"):
        read_results_episodes(tmp_path)


def test_the_against_base_script_faces_each_target_method_with_the_other_runs_base(tmp_path, capsys):
    runs, reference = _results_dir(tmp_path / "runs"), _results_dir(tmp_path / "reference")
    spec = importlib.util.spec_from_file_location("against_base", CONFIGS.parent / "scripts" / "against_base.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    found = {(k, method, window): (mean, base, t, p) for k, method, window, mean, base, t, p
             in module.rows(runs, reference)}
    assert len(found) == 2 * 4 * 3
    mean, base, t, p = found[(25, "pts", "area")]  # PTS's curve is base's + 300 steps, noise sd 10
    assert abs(mean - 500) < 3 and abs(base - 200) < 3 and t > 50 and p < 1e-12
    assert found[(25, "base", "area")][2:] == (0.0, 1.0)  # the same draws: base against itself
    mean, base, _, p = found[(25, "ppr", "first 10")]  # PPR's jumpstart: 600 steps in episodes 1-10
    assert abs(mean - 600) < 5 and abs(base - 200) < 5 and p < 1e-12
    module.main([str(runs), str(reference)])
    assert capsys.readouterr().out.splitlines()[2].startswith("| 25 | base | first 10 | ")
