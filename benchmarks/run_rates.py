"""Each run of an experiment's plan timed inside the whole run, beside the rate of its ``throughput.py`` case.

The experiment runs as ``pts-torchrl run`` runs it (``Experiment``: the config's checkpoints, every run of the
plan in order, into ``--out`` or a temporary directory). Its progress callback, which the loop calls when a run
starts and after every advance, clocks each run: wall and CPU seconds (this process, all threads) from its first
step to its last, and its agent-steps. What lies between the runs (building a run, loading its source policy,
saving it) is the ``between_runs`` row. Given the rows of a ``throughput.py --json`` run (``--cases``), each run
gets its case's rate and the ratio of the two, and the last row compares the family's part of the paper estimate
with the measured wall time.

    python benchmarks/throughput.py --json > rows.jsonl
    python benchmarks/run_rates.py mountain_car.yaml --cases rows.jsonl > runs.jsonl
    python benchmarks/run_rates.py cart_pole.yaml --set trials=10    # a smaller run (no estimate then)
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from pts_torchrl.config import load_config
from pts_torchrl.experiments.experiment import Experiment

from _common import CONFIGS, machine
from throughput import FAMILIES, paper_estimate, rate_case


class RunClock:
    """The experiment's progress callback: per run, the span from its first call to its last."""

    def __init__(self) -> None:
        self.runs: dict[str, dict] = {}

    def __call__(self, run_name: str, episodes: int, agent_steps: int) -> None:
        now, cpu = time.monotonic(), time.process_time()
        run = self.runs.setdefault(run_name, {"start": now, "cpu_start": cpu, "agent_steps": 0})
        run["agent_steps"] += agent_steps
        run["end"], run["cpu_end"] = now, cpu


def run_rows(family: str, clock: RunClock, plan, rates: dict[str, int]) -> list[dict]:
    """One row per run of ``plan``: its measured span and rate, and its case's rate where ``rates`` has it."""
    rows = []
    for spec in plan:
        run = clock.runs[spec.name]
        wall, cpu = run["end"] - run["start"], run["cpu_end"] - run["cpu_start"]
        row = {"run": spec.name, "case": rate_case(family, spec.phase, spec.method), "agent_steps": run["agent_steps"],
               "wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "agent_steps_per_s": round(run["agent_steps"] / wall),
               "agent_steps_per_cpu_s": round(run["agent_steps"] / cpu)}
        if row["case"] in rates:
            row["case_agent_steps_per_s"] = rates[row["case"]]
            row["run_over_case"] = round(row["agent_steps_per_s"] / rates[row["case"]], 3)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", choices=sorted(FAMILIES.values()), help="the experiment, in configs/")
    parser.add_argument("--profile", default="paper")
    parser.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", dest="overrides")
    parser.add_argument("--cases", help="rows of a `throughput.py --json` run: each run's case rate, and the estimate")
    parser.add_argument("--out", help="the results directory (default: a temporary one, removed after)")
    args = parser.parse_args()
    family = next(f for f, name in FAMILIES.items() if name == args.config)
    cfg = load_config(CONFIGS / args.config, args.profile, args.overrides)
    case_rows = []
    if args.cases:
        with open(args.cases) as f:
            case_rows = [row for row in map(json.loads, f) if row.get("case") and row.get("batch") == 100]
    rates = {row["case"]: row["agent_steps_per_s"] for row in case_rows if row["agent_steps_per_s"]}
    print(json.dumps({"config": args.config, "profile": args.profile, "overrides": args.overrides, **machine()}),
          flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        clock = RunClock()
        experiment = Experiment(cfg, Path(args.out or scratch), progress=clock)
        experiment.write_header()
        start, cpu = time.monotonic(), time.process_time()
        experiment.run()
        wall, cpu = time.monotonic() - start, time.process_time() - cpu
    rows = run_rows(family, clock, experiment.plan, rates)
    for row in rows:
        print(json.dumps(row), flush=True)
    stepping = sum(row["wall_s"] for row in rows)
    total = {"run": "whole", "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "between_runs_s": round(wall - stepping, 1),
             "agent_steps": sum(row["agent_steps"] for row in rows), "load_1min_after": machine()["load_1min"]}
    total["agent_steps_per_s"] = round(total["agent_steps"] / wall)
    if case_rows and args.profile == "paper" and not args.overrides:
        estimate = paper_estimate(case_rows)
        if family in estimate["families"] and not any(m.startswith(family) for m in estimate["not_included"]):
            total["estimate_min"] = estimate["families"][family]
            total["measured_min"] = round(wall / 60, 1)
            total["estimate_over_measured"] = round(estimate["families"][family] * 60 / wall, 3)
    print(json.dumps(total), flush=True)


if __name__ == "__main__":
    main()
