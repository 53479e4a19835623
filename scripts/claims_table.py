"""Every claim of SPEC section 4, side by side over several finished results directories (markdown on stdout).

    python scripts/claims_table.py standard=docs/experiments/mountain-car-100-trials-standard \
        authors_code=docs/experiments/mountain-car-100-trials-authors_code

Each argument is ``LABEL=DIR`` (or a bare ``DIR``, labelled by its name). Per claim the table gives each run's
verdict; below it, every check of every claim with its statistic, p (the TOST p for a sameness check) and the
plain Student's t p. Directories of different families may be mixed: a claim shows the runs that hold its data.
``episodes.csv`` may be gzipped (``episodes.csv.gz``, as docs/experiments keeps it).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from pts_torchrl.analysis.claims import CLAIMS, ClaimResult
from pts_torchrl.analysis.report import evaluate_claim, format_number
from pts_torchrl.analysis.results import read_results_episodes
from pts_torchrl.config import load_config

VERDICT = {True: "holds", False: "does not hold", None: "not evaluable"}


def outcomes(directory: Path) -> dict[int, ClaimResult]:
    """The claims this run holds the data of, evaluated as its REPORT.md does."""
    cfg = load_config(directory / "config.yaml")
    table = read_results_episodes(directory)
    results = {n: evaluate_claim(claim, table, cfg) for n, claim in CLAIMS.items()}
    return {n: r for n, r in results.items() if isinstance(r, ClaimResult)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=DIR")
    args = parser.parse_args(argv)
    runs = {}
    for item in args.runs:
        label, _, path = item.rpartition("=") if "=" in item else (Path(item).name, "", item)
        runs[label] = outcomes(Path(path))
    labels = list(runs)
    print("| claim | " + " | ".join(labels) + " |")
    print("|---|" + "---|" * len(labels))
    for n in CLAIMS:
        if any(n in runs[label] for label in labels):
            print(f"| {n} | " + " | ".join(VERDICT[runs[label][n].holds] if n in runs[label] else "-"
                                            for label in labels) + " |")
    print()
    print("| claim | run | check | test | statistic | p | plain p | passed |")
    print("|---|---|---|---|---|---|---|---|")
    for n in CLAIMS:
        for label in labels:
            for check in runs[label][n].checks if n in runs[label] else ():
                passed = {True: "yes", False: "no", None: "-"}[check.passed]
                numbers = " | ".join(format_number(x) for x in (check.statistic, check.p, check.plain_p))
                print(f"| {n} | {label} | {check.statement} | {check.test} | {numbers} | {passed} |")


if __name__ == "__main__":
    main()
