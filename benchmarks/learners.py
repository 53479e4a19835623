"""Learner throughput and memory: agent-steps/s and peak RSS of whole runs, fused path vs torch path.

An agent-step is one env transition plus one learning update of one trial; B trials advancing one step
make B agent-steps. Cases (built from ``configs/mountain_car.yaml``, paper profile, with
``trials=B`` and ``engine.backend`` overridden):

- ``mc2d-qlambda``: the source phase, Mountain Car 2D, Watkins Q(lambda), 14 tilings of 10x10,
  at B = 1, 100, 1000.
- ``mc3d-sarsa``: the target phase with method ``base``, Mountain Car 3D, SARSA(lambda), 14 tilings
  of 10^4, at B = 100.

Paths: ``fused`` (:class:`~pts_torchrl.experiments.fused_run.FusedRun`, numba kernels) and ``torch``
(:class:`~pts_torchrl.experiments.runs.TorchRun`: ``OnlineTrainer`` over the TensorDict modules). Both
run the same agent (tests/trainers/test_trainer_paths.py). A run is timed through its ``advance`` (what
``pts-torchrl run`` calls) after a warm-up span; the number is the median of ``--repeats`` spans. Each
(case, path, B) runs in its own process, so ``peak_rss_mb`` is that case's own peak (the process's
imports included). ``agent_steps_per_cpu_s`` divides by the process's CPU time (all threads) instead of
wall time: steadier on a shared machine. ``--quick`` runs tiny spans of mc2d B=1 and mc3d B=2 in this one process (peak RSS
then accumulates): the smoke test's setting.

    python benchmarks/learners.py                 # a table
    python benchmarks/learners.py --json          # one JSON object per line
    python benchmarks/learners.py --paths fused --seconds 5
"""
from __future__ import annotations

import argparse
import json
import statistics

import torch

from _common import build_run, config, machine, measure, peak_rss_mb, run_cases

CASES = {"mc2d-qlambda": ("source", (1, 100, 1000)), "mc3d-sarsa": ("target", (100,))}
PATHS = ("fused", "torch")
QUICK = [("mc2d-qlambda", 1), ("mc3d-sarsa", 2)]


def run_one(case: str, path: str, batch: int, seconds: float, repeats: int, warmup: float) -> dict:
    phase, _ = CASES[case]
    run = build_run(config("mountain_car.yaml", path, batch), phase)
    rates, cpu_rates = measure(run, seconds, repeats, warmup)
    return {"case": case, "path": path, "batch": batch, "agent_steps_per_s": round(statistics.median(rates)),
            "peak_rss_mb": peak_rss_mb(), "agent_steps_per_cpu_s": round(statistics.median(cpu_rates))}


def show(row: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(row), flush=True)
    else:
        print(f"{row['case']:<14} {row['path']:<6} B={row['batch']:<5d} {row['agent_steps_per_s']:>12,d} agent-steps/s"
              f" ({row['agent_steps_per_cpu_s']:>10,d} per CPU-s)  peak RSS {row['peak_rss_mb']:>7,.0f} MB", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    parser.add_argument("--seconds", type=float, default=3.0, help="wall time of one timed span")
    parser.add_argument("--repeats", type=int, default=3, help="timed spans; the median is reported")
    parser.add_argument("--warmup", type=float, default=1.0, help="untimed span first (numba loads its cache)")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--quick", action="store_true", help="tiny spans of mc2d B=1 and mc3d B=2, in this process")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    parser.add_argument("--one", nargs=3, metavar=("CASE", "PATH", "B"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    timing = (args.seconds, args.repeats, args.warmup)
    if args.one:
        show(run_one(args.one[0], args.one[1], int(args.one[2]), *timing), args.json)
        return
    if not args.json:
        print("machine:", machine())
    if args.quick:
        for case, batch in QUICK:
            for path in args.paths:
                show(run_one(case, path, batch, 0.05, 1, 0.05), args.json)
        return
    common = ["--seconds", str(args.seconds), "--repeats", str(args.repeats), "--warmup", str(args.warmup)]
    common += ["--threads", str(args.threads)] if args.threads is not None else []
    for case in args.cases:
        for batch in CASES[case][1]:
            for path in args.paths:
                for row in run_cases(__file__, [[case, path, str(batch), *common]]):
                    show(row, args.json)


if __name__ == "__main__":
    main()
