"""A comparison of curves from several results directories: one folder, one figure, one claims table.

The paper's reports (:mod:`pts_torchrl.analysis.report`) compare the methods of one run. The experiments beyond
the paper (docs/several_sources.md) compare runs of several configs with the same seed: two sources against the
merged mapping, an ensemble against its single sources. A comparison spec (YAML) names each curve and the
questions asked of them::

    title: Mountain Car 3D from two sources
    metric: steps
    higher_is_better: false
    curves:                                   # label: [results directory, run name(, first N episodes)]
      base: [results/several-mc-mean, target-100-base]
      PTS mean: [results/several-mc-mean, target-100-pts]
      PTS mean, 50: [results/several-mc-mean, target-100-pts, 50]
    questions:                                # a is better than / not worse than / the same as b, in a window
      - {a: PTS mean, b: base, test: better, window: area}
    figures:                                  # optional: file -> the curves it draws (default: all in curves.png)
      pts.png: [base, PTS mean]

:func:`gather` copies the curves into the folder's ``episodes.csv.gz`` (the label as the method, so the folder
stands alone; each results directory's ``config.yaml``, ``runs.json`` and ``versions.json`` into ``runs/``, unless
it is a sibling of the folder);
:func:`write_comparison` writes ``stats.csv``, the figure and ``REPORT.md`` from it. The tests are
the claims' (:mod:`pts_torchrl.analysis.claims`): ``better`` a two-sided Student's t-test significant in the
stated direction; ``not_worse`` a one-sided Welch test that ``a`` is not worse than ``b`` by the margin (5% of
``b``'s mean in the window); ``same`` two one-sided Welch tests (TOST) with that margin. Windows: ``first10``
(jumpstart), ``area`` (all episodes), ``last10pct``.
"""
from __future__ import annotations

import gzip
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from pts_torchrl._atomic import write_atomic
from pts_torchrl.analysis.plots import plot_curves
from pts_torchrl.analysis.results import EpisodeRow, EpisodeTable, read_results_episodes, write_episodes
from pts_torchrl.analysis.stats import EQUIVALENCE_MARGIN, WINDOWS, non_inferiority, student_t, tost, \
    window_values

__all__ = ["ComparisonSpec", "Question", "answer", "gather", "read_spec", "write_comparison"]

TESTS = ("better", "not_worse", "same")
SPEC_NAME = "comparison.yaml"
RUN_FILES = ("config.yaml", "runs.json", "versions.json")
"""What :func:`gather` copies from each results directory into ``runs/<its name>/``: settings, seeds, versions."""


@dataclass(frozen=True)
class Question:
    """``a`` is ``test`` (better than / not worse than / the same as) ``b`` in ``window``."""

    a: str
    b: str
    test: str
    window: str


@dataclass(frozen=True)
class ComparisonSpec:
    title: str
    metric: str
    higher_is_better: bool
    curves: dict[str, tuple]  # label -> (results directory, run name[, episodes kept])
    questions: tuple[Question, ...]
    figures: dict[str, tuple[str, ...]]
    smoothing: int = 10
    notes: str = ""


def read_spec(path: str | Path) -> ComparisonSpec:
    """A comparison spec (the module docstring's YAML); a wrong key, curve or test names the fix."""
    path = Path(path)
    raw = yaml.safe_load(path.read_text())
    known = {"title", "metric", "higher_is_better", "curves", "questions", "figures", "smoothing", "notes"}
    if not isinstance(raw, dict) or set(raw) - known or not {"title", "curves", "questions"} <= set(raw):
        raise ValueError(f"{path}: a comparison spec has keys {sorted(known)} (title, curves and questions needed)")
    curves = {str(label): tuple(entry) for label, entry in raw["curves"].items()}
    if any(len(entry) not in (2, 3) for entry in curves.values()):
        raise ValueError(f"{path}: each curve is [results directory, run name] or [..., first N episodes], e.g. "
                         "[results/x, target-100-pts, 50]")
    questions = []
    for i, q in enumerate(raw["questions"]):
        question = Question(q["a"], q["b"], q["test"], q.get("window", "area"))
        if question.test not in TESTS or question.window not in WINDOWS:
            raise ValueError(f"{path}: questions[{i}]: test must be one of {TESTS}, window one of {WINDOWS}")
        if {question.a, question.b} - set(curves):
            raise ValueError(f"{path}: questions[{i}] names a curve not in curves: {question.a!r} / {question.b!r}")
        questions.append(question)
    raw_figures = raw.get("figures") or {"curves.png": list(curves)}
    figures = {str(name): tuple(labels) for name, labels in raw_figures.items()}
    for name, labels in figures.items():
        if set(labels) - set(curves) or not name.endswith(".png"):
            raise ValueError(f"{path}: figures.{name}: a .png of curves named in curves, got {list(labels)}")
    return ComparisonSpec(raw["title"], raw.get("metric", "steps"), bool(raw.get("higher_is_better", False)),
                          curves, tuple(questions), figures, int(raw.get("smoothing", 10)), raw.get("notes", ""))


def _run_key(run: str) -> tuple[str, int, str]:
    """``source-E`` -> (source, 0, base); ``target-K-METHOD`` -> (target, K, METHOD)."""
    parts = run.split("-", 2)
    if parts[0] == "source" and len(parts) == 2:
        return "source", 0, "base"
    if parts[0] == "target" and len(parts) == 3 and parts[1].isdigit():
        return "target", int(parts[1]), parts[2]
    raise ValueError(f"run name {run!r}: expected source-E or target-K-METHOD")


def gather(spec_path: str | Path, out: str | Path) -> Path:
    """Copy every curve of the spec from its results directory into ``out/episodes.csv.gz`` (method = label)."""
    spec = read_spec(spec_path)
    rows = []
    for label, (directory, run, *first) in spec.curves.items():
        phase, source_episodes, method = _run_key(run)
        table = read_results_episodes(directory)
        mask = (table.phase == phase) & (table.source_episodes == source_episodes) & (table.method == method)
        if first:
            mask &= table.episode <= int(first[0])
        if not mask.any():
            raise ValueError(f"curve {label!r}: {directory} holds no run {run}")
        for i in np.flatnonzero(mask):
            row = table.row(int(i))
            rows.append(EpisodeRow("comparison", row.phase, row.source_episodes, label, row.trial, row.episode,
                                   row.steps, row.return_))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for directory in sorted({entry[0] for entry in spec.curves.values()}):  # settings and seeds beside the curves
        if Path(directory).resolve().parent == out.resolve().parent:
            continue  # a sibling folder (docs/experiments/...) keeps its own
        (out / "runs" / Path(directory).name).mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:
            if (Path(directory) / name).is_file():
                write_atomic(out / "runs" / Path(directory).name / name, (Path(directory) / name).read_bytes())
    with tempfile.TemporaryDirectory() as tmp:
        plain = write_episodes(Path(tmp) / "episodes.csv", rows)
        return write_atomic(out / "episodes.csv.gz", gzip.compress(plain.read_bytes(), mtime=0))


def _curves(spec: ComparisonSpec, table: EpisodeTable) -> dict[str, np.ndarray]:
    """Each label's ``[trials, episodes]`` curve of the gathered table (the label is its method)."""
    keys = {method: (phase, source_episodes) for _, phase, source_episodes, method in table.groups()}
    missing = set(spec.curves) - set(keys)
    if missing:
        raise ValueError(f"episodes.csv.gz lacks the curves {sorted(missing)}: gather them again (--gather)")
    return {label: table.curves(keys[label][0], label, keys[label][1], spec.metric) for label in spec.curves}


def answer(question: Question, curves: dict[str, np.ndarray], higher_is_better: bool,
           alpha: float = 0.05) -> tuple[bool, str]:
    """Whether ``question`` holds on the curves, and its test as text."""
    a = window_values(curves[question.a], question.window)
    b = window_values(curves[question.b], question.window)
    sign = 1.0 if higher_is_better else -1.0
    margin = EQUIVALENCE_MARGIN * abs(float(b.mean()))
    if question.test == "better":
        r = student_t(a, b)
        holds = r.p < alpha and sign * (r.mean_a - r.mean_b) > 0
        return holds, f"Student's t = {r.t:.3g}, p = {r.p:.3g}"
    if question.test == "not_worse":
        r = non_inferiority(sign * a, sign * b, margin)
        return bool(r.p < alpha), f"one-sided Welch t = {r.t:.3g}, p = {r.p:.3g}, margin {margin:.3g}"
    r = tost(a, b, margin)
    return bool(r.p < alpha), f"TOST t = {r.t:.3g}, p = {r.p:.3g}, margin {margin:.3g}"


_PHRASE = {"better": "better than", "not_worse": "not worse than", "same": "the same as"}
_WINDOW = {"first10": "episodes 1-10", "area": "all episodes", "last10pct": "the last 10% of episodes"}


def _fmt(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.4g}"


def write_comparison(folder: str | Path, spec_path: str | Path | None = None) -> Path:
    """``stats.csv``, the figures and ``REPORT.md`` of a folder holding a spec and its ``episodes.csv.gz``."""
    folder = Path(folder)
    spec = read_spec(spec_path or folder / SPEC_NAME)
    curves = _curves(spec, read_results_episodes(folder))
    for name, labels in spec.figures.items():
        plot_curves({label: curves[label] for label in labels}, folder / name, title=spec.title,
                    y_label=f"{spec.metric.capitalize()} per episode (moving mean of {spec.smoothing})",
                    smoothing=spec.smoothing)
    stats = ["curve,trials,episodes," + ",".join(f"mean_{w},sd_{w}" for w in WINDOWS)]
    table = ["| curve | trials | episodes | " + " | ".join(_WINDOW[w] for w in WINDOWS) + " |",
             "|---|---|---|" + "---|" * len(WINDOWS)]
    for label, values in curves.items():
        means = [window_values(values, w) for w in WINDOWS]
        stats.append(f"{label},{values.shape[0]},{values.shape[1]}," + ",".join(
            f"{m.mean():.6g},{m.std(ddof=1):.6g}" for m in means))
        table.append(f"| {label} | {values.shape[0]} | {values.shape[1]} | " + " | ".join(
            f"{_fmt(float(m.mean()))} ± {_fmt(float(m.std(ddof=1)))}" for m in means) + " |")
    write_atomic(folder / "stats.csv", ("\n".join(stats) + "\n").encode())
    claims = ["| question | test | verdict |", "|---|---|---|"]
    for q in spec.questions:
        holds, text = answer(q, curves, spec.higher_is_better)
        claims.append(f"| {q.a} is {_PHRASE[q.test]} {q.b} ({_WINDOW[q.window]}) | {text} | "
                      f"{'holds' if holds else 'does not hold'} |")
    direction = "higher" if spec.higher_is_better else "lower"
    lines = [f"# {spec.title}", "", spec.notes.strip(), "",
             f"Per-trial means of {spec.metric} per episode ({direction} is better), mean ± sd over trials.", "",
             *table, "", "## Claims", "",
             "Tests as in the paper's reports (alpha 0.05; margins 5% of the second curve's mean in the window).", "",
             *claims, "", *(f"![{name}]({name})" for name in spec.figures), ""]
    return write_atomic(folder / "REPORT.md", "\n".join(lines).encode())
