"""``pts-torchrl sweep``: one experiment per point of a grid of config values, and a summary comparing them.

Every point is a full results directory ``<sweep>/<NN>-<key=value,...>/`` (its own ``REPORT.md``);
an executor runs all the points' runs (on Ray, all at once). Re-running the same sweep command
finishes only what is missing: a point's runs and blocks are re-used as ``resume`` re-uses them. The
summary is ``sweep.csv`` (per point, transfer point, window and method: the mean of the per-trial
window values and the p-value of Student's t-test against ``base``, from the point's ``stats.csv``),
``sweep.png`` (the area window per method and point) and ``SWEEP.md`` (those tables).
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import yaml

from pts_torchrl._atomic import save_figure, write_atomic
from pts_torchrl.config import ConfigError, ExperimentConfig, load_config
from pts_torchrl.experiments.experiment import Experiment
from pts_torchrl.trainers.results_dir import LOCK, DirectoryLock, ResultsDirError, is_results_dir

_SAFE = re.compile(r"[^A-Za-z0-9._=+-]+")


def parse_grid(texts: list[str]) -> list[tuple[str, list]]:
    """``["a.b=[1,2]", ...]`` as ``[("a.b", [1, 2]), ...]``; every key once, every list non-empty."""
    grid, seen = [], set()
    for text in texts:
        key, sep, values_text = text.partition("=")
        key = key.strip()
        try:
            values = yaml.safe_load(values_text) if sep else None
        except yaml.YAMLError:
            values = None
        if not key or not isinstance(values, list) or not values:
            raise ConfigError(f"--grid {text!r}: expected KEY=[V1,V2,...], e.g. --grid transfer.pts.beta=[0.1,0.5]")
        if key in seen:
            raise ConfigError(f"--grid names {key} twice; give all its values in one list")
        seen.add(key)
        grid.append((key, values))
    return grid


@dataclass
class Point:
    """One grid point: its values, overrides, directory and experiment."""

    values: dict
    out: Path
    cfg: ExperimentConfig
    experiment: Experiment | None = None


def _label(index: int, values: dict) -> str:
    parts = "_".join(f"{key.rsplit('.', 1)[-1]}={json.dumps(value, separators=(',', ':'))}"
                     for key, value in values.items())
    return f"{index:02d}-{_SAFE.sub('-', parts)}"[:120]


_SWEEP_FILES = {"grid.json", "sweep.csv", "sweep.png", "SWEEP.md", LOCK}


class PointLocks:
    """The locks of a sweep's point directories, held until the sweep ends: a ``resume`` or a ``run --force`` of
    a point is refused meanwhile."""

    def __init__(self) -> None:
        self.held: dict[Path, DirectoryLock] = {}

    def take(self, path: Path) -> None:
        if path not in self.held:
            self.held[path] = DirectoryLock(path)

    def drop(self, path: Path) -> None:
        lock = self.held.pop(path, None)
        if lock is not None:
            lock.release()

    def __enter__(self) -> PointLocks:
        return self

    def __exit__(self, *exc_info: object) -> None:
        for path in list(self.held):
            self.drop(path)


def clear_sweep_dir(out: Path, locks: PointLocks) -> None:
    """Empty ``out`` for ``--force``: only a sweep of this tool (its summary files and results directories), none
    of whose points is in use. Call holding ``out``'s lock, once every point's config has been checked."""
    if not out.is_dir() or not any(out.iterdir()):
        return
    entries = [p for p in out.iterdir() if p.name != LOCK]
    strangers = [p.name for p in entries if p.name not in _SWEEP_FILES and (p.is_symlink() or not is_results_dir(p))]
    if strangers:
        raise ResultsDirError(f"{out} is not a pts-torchrl sweep directory ({strangers[0]} is neither a sweep summary "
                              "nor a results directory); --force replaces only sweeps of this tool: choose another "
                              "--out or empty it yourself")
    points = [p for p in entries if p.is_dir() and not p.is_symlink()]
    for point in points:
        locks.take(point)  # every point free before anything is deleted
    for entry in entries:
        if entry in points:
            shutil.rmtree(entry)
            locks.drop(entry)
        else:
            entry.unlink()


def plan_points(config: Path, grid: list[tuple[str, list]], profile: str | None, overrides: list[str],
                out: Path) -> list[Point]:
    """The grid's points (the product of its lists, the first key slowest) with their resolved configs."""
    keys = [key for key, _ in grid]
    points = []
    for index, combo in enumerate(itertools.product(*(values for _, values in grid))):
        values = dict(zip(keys, combo))
        sets = [f"{key}={json.dumps(value)}" for key, value in values.items()]
        cfg = load_config(config, profile, [*overrides, *sets])
        points.append(Point(values, out / _label(index, values), cfg))
    return points


def check_points(points: list[Point]) -> None:
    """Make each point's experiment (its memory estimate and device checked); writes nothing."""
    for point in points:
        point.experiment = Experiment(point.cfg, point.out)


def prepare(points: list[Point], locks: PointLocks) -> list[Experiment]:
    """Each point's experiment, its directory locked: a new directory gets its header; an existing one must hold
    the same config (and its files are read, :meth:`Experiment.check_files`)."""
    experiments = []
    for point in points:
        experiment = point.experiment or Experiment(point.cfg, point.out)
        locks.take(point.out)
        saved = point.out / "config.yaml"
        if saved.exists():
            if load_config(saved) != point.cfg:
                raise ConfigError(f"{point.out} holds another config than this sweep point; pass --force to "
                                  "replace the sweep, or --out for another directory")
            experiment.check_files()
        else:
            experiment.write_header()
        point.experiment = experiment
        experiments.append(experiment)
    return experiments


def summarise(points: list[Point], grid: list[tuple[str, list]], out: Path) -> Path:
    """``sweep.csv``, ``sweep.png`` and ``SWEEP.md`` from the points' ``stats.csv``; returns SWEEP.md's path."""
    keys = [key for key, _ in grid]
    rows = []
    for point in points:
        means, p_base = {}, {}
        with (point.out / "stats.csv").open() as handle:
            for stat in csv.DictReader(handle):
                at = (int(stat["source_episodes"]), stat["window"])
                means[(*at, stat["method_a"])] = float(stat["mean_a"])
                means[(*at, stat["method_b"])] = float(stat["mean_b"])
                if stat["method_a"] == "base":
                    p_base[(*at, stat["method_b"])] = float(stat["p"])
        for (k, window, method), mean in means.items():
            rows.append({"point": point.out.name, **{key: json.dumps(point.values[key]) for key in keys},
                         "source_episodes": k, "window": window, "method": method, "mean": f"{mean:.10g}",
                         "p_vs_base": "" if method == "base" else f"{p_base.get((k, window, method), float('nan')):.4g}"})
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, ["point", *keys, "source_episodes", "window", "method", "mean", "p_vs_base"])
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(out / "sweep.csv", text.getvalue())
    _figure(rows, points, out / "sweep.png")
    return _markdown(rows, points, keys, out / "SWEEP.md")


def _columns(rows: list[dict]) -> list[tuple[int, str]]:
    return list(dict.fromkeys((r["source_episodes"], r["method"]) for r in rows))


def _figure(rows: list[dict], points: list[Point], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    area = {(r["point"], r["source_episodes"], r["method"]): float(r["mean"]) for r in rows if r["window"] == "area"}
    columns = _columns(rows)
    figure, axis = plt.subplots(figsize=(max(6.0, 0.9 * len(points) * len(columns) / 2), 4))
    width = 0.8 / max(len(columns), 1)
    for j, (k, method) in enumerate(columns):
        heights = [area.get((p.out.name, k, method), float("nan")) for p in points]
        axis.bar([i + j * width for i in range(len(points))], heights, width, label=f"{method}, after {k}")
    axis.set_xticks([i + 0.4 - width / 2 for i in range(len(points))], [p.out.name for p in points], rotation=20,
                    ha="right", fontsize=7)
    axis.set_ylabel("mean over the target episodes (area)")
    axis.legend(fontsize=7)
    figure.tight_layout()
    save_figure(figure, path, dpi=120)
    plt.close(figure)


def _markdown(rows: list[dict], points: list[Point], keys: list[str], path: Path) -> Path:
    columns = _columns(rows)
    cell = {(r["point"], r["source_episodes"], r["window"], r["method"]): r for r in rows}
    lines = ["# Sweep", "", f"{len(points)} points over {', '.join(keys)}; each point's directory holds its "
             "REPORT.md. Cells: the mean of the per-trial window values on the target task; `*` marks "
             "p < 0.05 against `base` (Student's t-test, the point's stats.csv). All rows: sweep.csv.", "",
             "![sweep](sweep.png)", ""]
    for window in dict.fromkeys(r["window"] for r in rows):
        lines += [f"## Window `{window}`", "",
                  "| point | " + " | ".join(f"{m} (after {k})" for k, m in columns) + " |",
                  "|---|" + "---|" * len(columns)]
        for point in points:
            cells = []
            for k, method in columns:
                row = cell.get((point.out.name, k, window, method))
                star = "*" if row and row["p_vs_base"] not in ("", "nan") and float(row["p_vs_base"]) < 0.05 else ""
                cells.append("-" if row is None else f"{float(row['mean']):.4g}{star}")
            lines.append(f"| {point.out.name} | " + " | ".join(cells) + " |")
        lines.append("")
    return write_atomic(path, "\n".join(lines))


def run_sweep(points: list[Point], grid: list[tuple[str, list]], out: Path, executor) -> Path:
    """Run every point's unfinished runs with ``executor``, write each point's report, then the summary."""
    from pts_torchrl.analysis.report import write_report

    for point in points:
        if point.experiment is None:
            raise ValueError("prepare(points) first")
    executor.run([point.experiment for point in points])
    for point in points:
        write_report(point.out)
    write_atomic(out / "grid.json", json.dumps(dict(grid), indent=2) + "\n")
    return summarise(points, grid, out)
