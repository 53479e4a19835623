"""Every target method of one results directory against ``base`` of another (markdown on stdout): Welch's t.

    python scripts/against_base.py docs/experiments/cart-pole-30-trials-diagnostic-light-target-standard \
        docs/experiments/cart-pole-100-trials-standard

For a run whose methods were changed against a reference run's base learner, e.g. issue 14's diagnostic of
the authors' Cart Pole code (its static pole mass gives every transfer method the light pole, base the heavy
one). Per source-episodes setting and method: the mean over trials of the first 10 target episodes, of all
of them (the area) and of the last 10%, against the reference's base, with Welch's t (the two runs may have
different numbers of trials). ``episodes.csv`` may be gzipped.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import stats

from pts_torchrl.analysis.figures import FAMILIES, family_of
from pts_torchrl.analysis.results import read_results_episodes
from pts_torchrl.analysis.stats import WINDOWS, window_values
from pts_torchrl.config import load_config

LABELS = {"first10": "first 10", "area": "area", "last10pct": "last 10%"}


def target_curves(directory: Path) -> dict[tuple[int, str], np.ndarray]:
    """``(source_episodes, method) -> [trials, episodes]`` of the directory's target runs, in its metric."""
    metric = FAMILIES[family_of(load_config(directory / "config.yaml"))].metric
    table = read_results_episodes(directory)
    return {(k, m): np.asarray(table.curves(p, m, k, metric, experiment=e))
            for e, p, k, m in sorted(table.groups()) if p == "target"}


def rows(runs: Path, reference: Path) -> list[tuple]:
    """``(source_episodes, method, window, mean, base mean, t, p)`` per target run of ``runs``."""
    ours, theirs = target_curves(runs), target_curves(reference)
    out = []
    for (k, method), curves in ours.items():
        if (k, "base") not in theirs:
            raise SystemExit(f"{reference} has no base run after {k} source episodes to compare with")
        base = theirs[(k, "base")]
        for window in WINDOWS:
            a, b = window_values(curves, window), window_values(base, window)
            t, p = stats.ttest_ind(a, b, equal_var=False)
            out.append((k, method, LABELS[window], float(a.mean()), float(b.mean()), float(t), float(p)))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="the results directory whose target methods are compared")
    parser.add_argument("reference", type=Path, help="the results directory whose base learner they face")
    args = parser.parse_args(argv)
    print(f"| after | method | window | {args.runs.name} | base of {args.reference.name} | Welch t | p |")
    print("|---:|---|---|---:|---:|---:|---:|")
    for k, method, window, mean, base, t, p in rows(args.runs, args.reference):
        print(f"| {k} | {method} | {window} | {mean:.1f} | {base:.1f} | {t:.2f} | {p:.2g} |")


if __name__ == "__main__":
    main()
