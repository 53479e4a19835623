"""Gather curves of several results directories into one folder and write its comparison report.

    python scripts/compare_runs.py docs/experiments/several-sources-mountain-car-30-trials/comparison.yaml --gather
    python scripts/compare_runs.py docs/experiments/several-sources-mountain-car-30-trials/comparison.yaml

The spec (pts_torchrl.analysis.comparison) names each curve's results directory and run, and the questions asked
of them; the folder is the spec's. ``--gather`` copies the curves into the folder's episodes.csv.gz first (the
results directories are needed only then); without it the report is rewritten from the folder alone.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pts_torchrl.analysis.comparison import gather, write_comparison


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path, help="the folder's comparison.yaml")
    parser.add_argument("--gather", action="store_true", help="copy the curves from their results directories first")
    args = parser.parse_args(argv)
    try:
        if args.gather:
            gather(args.spec, args.spec.parent)
        print(write_comparison(args.spec.parent, args.spec))
    except (OSError, ValueError) as error:
        print(f"compare_runs: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
