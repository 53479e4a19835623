"""The comparison of curves from several results directories: gathering, the questions' verdicts, the report."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.analysis.comparison import Question, answer, gather, read_spec, write_comparison
from pts_torchrl.analysis.results import curve_rows, read_results_episodes, write_episodes


def results_dir(path, method, steps):
    path.mkdir(parents=True)
    write_episodes(path / "episodes.csv", curve_rows("x", "target", 100, method, steps, -steps.astype(float)))
    return path


def test_gathered_curves_answer_their_questions(tmp_path):
    rng = np.random.default_rng(0)
    fast = results_dir(tmp_path / "results" / "fast", "pts", (200 + rng.normal(0, 5, (30, 40))).round().astype(np.int64))
    slow = results_dir(tmp_path / "results" / "slow", "base", (400 + rng.normal(0, 5, (30, 40))).round().astype(np.int64))
    spec = tmp_path / "out" / "comparison.yaml"
    spec.parent.mkdir()
    spec.write_text(f"""title: t
curves:
  PTS: [{fast}, target-100-pts]
  base: [{slow}, target-100-base]
questions:
  - {{a: PTS, b: base, test: better}}
  - {{a: base, b: PTS, test: better}}
  - {{a: base, b: PTS, test: not_worse, window: first10}}
  - {{a: PTS, b: PTS, test: same}}
""")
    (fast / "config.yaml").write_text("seed: 3\n")
    gather(spec, spec.parent)
    assert (spec.parent / "runs" / "fast" / "config.yaml").read_text() == "seed: 3\n"
    table = read_results_episodes(spec.parent)
    assert sorted(set(table.method)) == ["PTS", "base"] and len(table) == 2 * 30 * 40
    report = write_comparison(spec.parent).read_text()
    verdicts = [line.rsplit("|", 2)[1].strip() for line in report.splitlines() if line.startswith("| PTS is")
                or line.startswith("| base is")]
    assert verdicts == ["holds", "does not hold", "does not hold", "holds"]
    assert (spec.parent / "curves.png").stat().st_size > 0
    assert (spec.parent / "stats.csv").read_text().splitlines()[1].startswith("PTS,30,40,")


@pytest.mark.parametrize("higher, expected", [(False, True), (True, False)])
def test_better_follows_the_metric_direction(higher, expected):
    curves = {"a": np.full((5, 3), 100.0) + np.arange(5)[:, None], "b": np.full((5, 3), 200.0) + np.arange(5)[:, None]}
    assert answer(Question("a", "b", "better", "area"), curves, higher)[0] is expected


def test_not_worse_uses_five_percent_of_the_reference():
    base = np.tile(np.linspace(99.0, 101.0, 20)[:, None], (1, 4))
    curves = {"near": base + 3.0, "far": base + 8.0, "base": base}  # lower is better: +3 within 5, +8 beyond
    assert answer(Question("near", "base", "not_worse", "area"), curves, False)[0]
    assert not answer(Question("far", "base", "not_worse", "area"), curves, False)[0]


def test_a_spec_naming_an_unknown_curve_is_refused(tmp_path):
    spec = tmp_path / "comparison.yaml"
    spec.write_text("title: t\ncurves: {a: [x, target-1-pts]}\nquestions: [{a: a, b: c, test: better}]\n")
    with pytest.raises(ValueError, match="not in curves"):
        read_spec(spec)
