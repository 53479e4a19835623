"""Cross-checks of ``episodes.csv`` against the run's ``config.yaml``, ``runs.json`` and ``runs/``.

A finished run holds exactly one curve per planned (phase, source_episodes, method): the source
phase (``base``, ``source.episodes`` episodes) and each transfer point and method on the target
(``target.episodes`` episodes), every curve with trials ``0 .. trials - 1`` and every episode.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pts_torchrl.analysis.results import EpisodeTable, ResultsError
from pts_torchrl.config import ExperimentConfig

__all__ = ["check_complete", "expected_curves"]


def expected_curves(cfg: ExperimentConfig) -> dict[tuple[str, int, str], int]:
    """``{(phase, source_episodes, method): episodes}`` of every curve of a finished run."""
    curves = {("source", 0, "base"): cfg.source.episodes}
    curves.update({("target", k, m): cfg.target.episodes for k in cfg.transfer.source_episodes
                   for m in cfg.transfer.methods})
    return curves


def _check_runs(results_dir: Path, cfg: ExperimentConfig) -> None:
    path = results_dir / "runs.json"
    if not path.is_file():
        return
    try:
        runs = {(r["phase"], r["source_episodes"], r["method"]): r for r in json.loads(path.read_text())}
    except (ValueError, TypeError, KeyError) as error:
        raise ResultsError(f"{path}: damaged ({type(error).__name__}: {error})") from None
    expected = expected_curves(cfg)
    for key, episodes in expected.items():
        run = runs.get(key)  # the source key holds the longest source run (plan order)
        if run is None or run["episodes"] != episodes:
            raise ResultsError(f"{path} does not plan the run {key} of config.yaml: the two files are of different runs")
    if (results_dir / "runs").is_dir():
        missing = [r["name"] for r in runs.values() if not (results_dir / "runs" / f"{r['name']}.pt").is_file()]
        if missing:
            raise ResultsError(f"{results_dir}/runs/ lacks {', '.join(missing)}: the run is unfinished; "
                               f"`pts-torchrl resume {results_dir}` finishes it")


def check_complete(table: EpisodeTable, cfg: ExperimentConfig, results_dir: Path) -> None:
    """Refuse an ``episodes.csv`` that is not the finished run of ``config.yaml`` (and ``runs.json``)."""
    _check_runs(results_dir, cfg)
    where = results_dir / "episodes.csv"
    expected = expected_curves(cfg)
    if len(table) == 0:
        raise ResultsError(f"{where} holds no episodes: the run is unfinished; `pts-torchrl resume {results_dir}`")
    for experiment, phase, k, method in table.groups():
        if experiment != cfg.experiment or (phase, k, method) not in expected:
            raise ResultsError(f"{where} holds a curve config.yaml does not plan: experiment {experiment!r}, "
                               f"phase {phase}, source_episodes {k}, method {method}")
    for (phase, k, method), episodes in expected.items():
        mask = (table.phase == phase) & (table.source_episodes == k) & (table.method == method)
        trials, counts = np.unique(table.trial[mask], return_counts=True)
        if (len(trials) != cfg.trials or (trials != np.arange(cfg.trials)).any() or (counts != episodes).any()
                or (mask.any() and table.episode[mask].max() != episodes)):
            raise ResultsError(f"{where}: curve (phase={phase}, source_episodes={k}, method={method}) should have "
                               f"{cfg.trials} trials x {episodes} episodes, has {len(trials)} trials and "
                               f"{int(mask.sum())} rows: the file is incomplete or of another config")
