"""The learner's per-trial uniforms, torch against the numba MT19937 of ``kernels/torch_draws.py``: ns per uniform.

- ``torch``: what ``TrialGenerators.rand`` does for a chunk, ``out[b].uniform_(generator=g_b)`` for each of ``B``
  generators on a float64 ``[B, T, 2, 6]`` (one Python call per trial, serial);
- ``torch-one``: a single ``uniform_`` of the whole ``[B, T, 2, 6]`` from one generator (torch's own floor);
- ``numba``: ``fill_uniform_rows`` of the same ``[B, T * 12]`` from ``B`` numba streams (the same numbers).

An agent-step uses 12 uniforms (``[2, N_DRAWS]``), so ns per agent-step is 12x ns per uniform. Best of
``--repeats``, wall and CPU time; one core.

    python benchmarks/draws.py
    python benchmarks/draws.py --batch 1000 --steps 1024 --json
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import torch

from pts_torchrl.envs.trial_generators import LEARNER_STREAM, trial_seeds
from pts_torchrl.facts.draw_slots import N_DRAWS
from pts_torchrl.kernels import torch_draws


def best_ns(fn, repeats: int, n: int) -> tuple[float, float]:
    """The fastest of ``repeats`` calls of ``fn``, in ns per one of its ``n`` uniforms: wall and this thread's CPU
    time (the steadier one on a shared machine)."""
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter_ns(), time.thread_time_ns()
        fn()
        cpu.append(time.thread_time_ns() - start_cpu)
        wall.append(time.perf_counter_ns() - start)
    return min(wall) / n, min(cpu) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=100)
    parser.add_argument("--steps", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    seeds = trial_seeds(0, 0, args.batch, LEARNER_STREAM)
    generators = [torch.Generator().manual_seed(s) for s in seeds]
    one = torch.Generator().manual_seed(seeds[0])
    states = torch_draws.seed_states(seeds)
    chunk = torch.empty((args.batch, args.steps, 2, N_DRAWS), dtype=torch.float64)
    rows = chunk.numpy().reshape(args.batch, -1)
    n = chunk.numel()

    def per_trial_torch():
        for b, g in enumerate(generators):
            chunk[b].uniform_(generator=g)

    torch_draws.fill_uniform_rows(torch_draws.copy_states(states), rows)  # compile (or load) first
    result = {
        "batch": args.batch, "steps": args.steps, "uniforms": n,
        "torch_ns_per_uniform": best_ns(per_trial_torch, args.repeats, n),
        "torch_one_ns_per_uniform": best_ns(lambda: chunk.uniform_(generator=one), args.repeats, n),
        "numba_ns_per_uniform": best_ns(lambda: torch_draws.fill_uniform_rows(states, rows), args.repeats, n),
        "load_1min": round(os.getloadavg()[0], 2),
    }
    check = torch_draws.seed_states(seeds)  # the numba stream is torch's: one chunk compared
    mine = np.empty_like(rows)
    torch_draws.fill_uniform_rows(check, mine)
    fresh = [torch.Generator().manual_seed(s) for s in seeds]
    theirs = torch.stack([torch.empty(rows.shape[1], dtype=torch.float64).uniform_(generator=g) for g in fresh])
    result["bit_equal"] = bool(np.array_equal(mine.view(np.uint64), theirs.numpy().view(np.uint64)))
    if args.json:
        print(json.dumps(result))
        return
    for name in ("torch", "torch_one", "numba"):
        wall, cpu = result[f"{name}_ns_per_uniform"]
        print(f"{name:10s} {wall:6.2f} ns/uniform wall, {cpu:6.2f} CPU;  {12 * wall:7.1f} / {12 * cpu:7.1f} "
              "ns/agent-step")
    print(f"B={args.batch} T={args.steps} ({n} uniforms), load {result['load_1min']}, "
          f"bit-equal: {result['bit_equal']}")


if __name__ == "__main__":
    main()
