"""Floors under the engines' rates: what one part of a step costs alone, so a target above it cannot be met.

- ``draws``: one chunk of the per-trial uniform draws (``DrawStream.next_chunk``, ``[T, B, 2, 6]`` from B
  torch generators, made serially while the fused engine's trial threads wait): ns per agent-step and the
  rate the draws alone allow one core.
- ``torch-traces``: the torch path's compiled trace calls (``kernels/trace_steps.py``: ``start_step``,
  ``read_values``, ``read_value``, ``finish_step``) inside ``OnlineTrainer.step``, by a cProfile of ``--steps``
  steps (their own time; one thread): us per step, and the agent-steps/s they alone allow. They are the fused
  engine's trace functions, so no torch-path change short of another memory order makes them cheaper.

The fused engine's floor with one-step traces is ``throughput.py --set source.learner.lmbda=0
target.learner.lmbda=0`` (docs/benchmarks.md). One JSON object per line with ``--json``.

    python benchmarks/floors.py
    python benchmarks/floors.py --json --cases mc2d-qlambda:100 mc2d-qlambda:1000 mc3d-sarsa-pts-ppr:100
"""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time

import torch

from pts_torchrl.trainers.draws import DrawStream

from _common import machine

TRACE_CALLS = "trace_steps.py"


def draws_floor(batch: int, chunk_steps: int, repeats: int) -> dict:
    """The best of ``repeats`` timings of one draw chunk for ``batch`` trials."""
    stream = DrawStream(0, batch, chunk_steps)
    stream.next_chunk()
    best = min(_timed(stream.next_chunk) for _ in range(repeats))
    per_step = best / (chunk_steps * batch)
    return {"floor": "draws", "batch": batch, "chunk_steps": chunk_steps, "ns_per_agent_step": round(per_step * 1e9, 1),
            "max_agent_steps_per_s_per_core": round(1 / per_step)}


def torch_traces_floor(case: str, batch: int, steps: int, warmup: int) -> dict:
    """The compiled trace calls' own time per step of the torch path's run of ``case`` at ``batch``."""
    import throughput

    trainer = throughput.build(case, batch, backend="torch").trainer
    for _ in range(warmup):
        trainer.step()
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    for _ in range(steps):
        trainer.step()
    profile.disable()
    step_s = (time.perf_counter() - start) / steps
    calls = {name: own / steps for (path, _, name), (_, _, own, _, _) in pstats.Stats(profile).stats.items()
             if path.endswith(TRACE_CALLS)}
    traces_s = sum(calls.values())
    return {"floor": "torch-traces", "case": case, "batch": batch, "steps": steps,
            "step_us_profiled": round(step_s * 1e6), "trace_calls_us": round(traces_s * 1e6),
            "calls_us": {name: round(s * 1e6) for name, s in sorted(calls.items())},
            "max_agent_steps_per_s": round(batch / traces_s)}


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _case(text: str) -> tuple[str, int]:
    case, _, batch = text.partition(":")
    return case, int(batch or 100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", type=_case, metavar="CASE:B",
                        default=[("mc2d-qlambda", 100), ("mc2d-qlambda", 1000), ("mc3d-sarsa-pts-ppr", 100)],
                        help="throughput.py cases for the torch-traces floor")
    parser.add_argument("--steps", type=int, default=200, help="profiled torch-path steps per case")
    parser.add_argument("--quick", action="store_true", help="B=2, a few steps (the smoke test)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.quick:
        args.cases, args.steps = [(case, 2) for case, _ in args.cases[:1]], 5
    rows = [draws_floor(2 if args.quick else 100, 16 if args.quick else 1024, 2 if args.quick else 5)]
    rows += [torch_traces_floor(case, batch, args.steps, 2 if args.quick else 50) for case, batch in args.cases]
    if not args.json:
        print("machine:", machine())
    for row in rows:
        print(json.dumps(row) if args.json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main()
