"""Throughput and memory of the fused numba path (``pts_torchrl.kernels``), B trials at once.

Cases (SPEC section 3 parameters):
- ``mc2d_q_lambda``: Mountain Car 2D, Watkins Q(lambda), 14 tilings of 10x10.
- ``mc3d_sarsa_pts_ppr``: Mountain Car 3D, SARSA(lambda) + dynamic PTS + PPR, 14 tilings of 10^4,
  source = MC2D Q(lambda) after 25 episodes.
- ``heavy_cp_q_lambda_pts``: Heavy Cart Pole, Q(lambda) + dynamic PTS, 32 tilings of 10^4,
  source = Cart Pole Q(lambda) with static shaping after 25 episodes.

Without ``--case`` every case runs in float64, and Heavy Cart Pole also in float32 (weights, Phi and source).
Each case runs in its own process (peak RSS is per process). Timed: ``torch.rand`` draw chunks plus
``FusedAgent.run_chunk``, after one warm-up chunk (numba compilation is cached on disk). Agent-steps/s is the
median of 3 repeats; ``agent_steps_per_cpu_s`` divides by the process's CPU time instead
(all threads), which is steadier on a shared machine: with T free cores the wall-clock rate is at most T times it.

    python benchmarks/fused.py [--batch 100] [--case NAME] [--json]
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import subprocess
import sys
import time

import numpy as np
import torch

from pts_torchrl.envs import CartPoleParams
from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
from pts_torchrl.modules.mappings import kernel_mapping
from pts_torchrl.modules import identity_mapping, mountain_car_3d_to_2d

HEAVY_CART_POLE = CartPoleParams(pole_mass=1.0)

MC3D_TO_2D = kernel_mapping(mountain_car_3d_to_2d(), 2)
CP_IDENTITY = kernel_mapping(identity_mapping(2), 4)

CASES = ("mc2d_q_lambda", "mc3d_sarsa_pts_ppr", "heavy_cp_q_lambda_pts")
MC_LO, MC_HI = [-1.2, -0.07], [0.6, 0.07]
TH = 12 * 2 * math.pi / 360
CP_LO, CP_HI = [-2.4, -6.0, -TH, -6.0], [2.4, 6.0, TH, 6.0]


def _train(agent: FusedAgent, q0: float, episodes: int, gen: torch.Generator, dtype) -> np.ndarray:
    st = agent.allocate(dtype=dtype, initial_value=q0)
    agent.initial_action(st, torch.rand((agent.batch, 6), generator=gen, dtype=torch.float64).numpy())
    steps = np.zeros((agent.batch, episodes), np.int32)
    rets = np.zeros((agent.batch, episodes))
    while not agent.run_chunk(st, _chunk(gen, 2000, agent.batch), episodes, steps, rets):
        st.cursor[:] = 0
    return agent.exact_weights(st)[0]


def _chunk(gen: torch.Generator, rows: int, batch: int) -> np.ndarray:
    return torch.rand((rows, batch, 2, 6), generator=gen, dtype=torch.float64).numpy()


def build(case: str, batch: int, gen: torch.Generator, dtype):
    """The target agent of ``case`` and its q0."""
    if case == "mc2d_q_lambda":
        return FusedAgent.create("mc2d", make_tiles(14, 10, MC_LO, MC_HI),
                                 AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95,
                                              epsilon=0.1),
                                 batch=batch), -250.0
    if case == "mc3d_sarsa_pts_ppr":
        src_tiles = make_tiles(14, 10, MC_LO, MC_HI)
        src = FusedAgent.create("mc2d", src_tiles,
                                AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95,
                                             epsilon=0.1),
                                batch=batch)
        w = _train(src, -250.0, 25, gen, dtype)
        tiles = make_tiles(14, 10, [MC_LO[0], MC_LO[1], MC_LO[0], MC_LO[1]], [MC_HI[0], MC_HI[1], MC_HI[0], MC_HI[1]])
        return FusedAgent.create("mc3d", tiles,
                                 AgentOptions("sarsa_lambda", alpha=0.2 / 14, gamma=1.0, lmbda=0.95,
                                              epsilon=0.05, shaping="dynamic", beta=0.5 / 14, ppr_decay=0.99),
                                 batch=batch, source_weights=w, source_tiles=src_tiles, mapping=MC3D_TO_2D), -250.0
    tiles = make_tiles(32, 10, CP_LO, CP_HI)
    src = FusedAgent.create("cart_pole", tiles,
                            AgentOptions("q_lambda", alpha=0.05 / 32, gamma=1.0, lmbda=0.95, epsilon=0.05,
                                         shaping="state", potential_scale=100.0),
                            batch=batch)
    w = _train(src, 0.0, 25, gen, dtype)
    return FusedAgent.create("cart_pole", tiles,
                             AgentOptions("q_lambda", alpha=0.05 / 32, gamma=1.0, lmbda=0.95, epsilon=0.05,
                                          shaping="dynamic", beta=0.5 / 32),
                             batch=batch, params=HEAVY_CART_POLE,
                             source_weights=w, source_tiles=tiles, mapping=CP_IDENTITY), 0.0


def run_case(case: str, batch: int, rows: int, chunks: int, dtype) -> dict:
    gen = torch.Generator().manual_seed(0)
    agent, q0 = build(case, batch, gen, dtype)
    st = agent.allocate(dtype=dtype, initial_value=q0)
    agent.initial_action(st, torch.rand((batch, 6), generator=gen, dtype=torch.float64).numpy())
    many = 5000
    steps = np.zeros((batch, many), np.int32)
    rets = np.zeros((batch, many))
    agent.run_chunk(st, _chunk(gen, rows, batch), many, steps, rets)
    rates, cpu_rates = [], []
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        n = 0
        for _ in range(chunks):
            st.cursor[:] = 0
            agent.run_chunk(st, _chunk(gen, rows, batch), many, steps, rets)
            n += int(st.cursor.sum())
        rates.append(n / (time.perf_counter() - t0))
        cpu_rates.append(n / (time.process_time() - c0))
    return {"case": case, "batch": batch, "dtype": np.dtype(dtype).name,
            "agent_steps_per_s": round(statistics.median(rates)),
            "agent_steps_per_cpu_s": round(statistics.median(cpu_rates)),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=CASES)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--rows", type=int, default=1000, help="draw rows per chunk")
    ap.add_argument("--chunks", type=int, default=10, help="chunks per repeat")
    ap.add_argument("--dtype", choices=("float64", "float32"), default="float64")
    ap.add_argument("--json", action="store_true", help="one JSON object per line")
    args = ap.parse_args()
    if args.case is None:
        runs = [(case, args.dtype) for case in CASES]
        if args.dtype == "float64":
            runs.append(("heavy_cp_q_lambda_pts", "float32"))
        for case, dtype in runs:
            cmd = [sys.executable, __file__, "--case", case, "--batch", str(args.batch), "--rows", str(args.rows),
                   "--chunks", str(args.chunks), "--dtype", dtype] + (["--json"] if args.json else [])
            subprocess.run(cmd, check=True)
        return
    res = run_case(args.case, args.batch, args.rows, args.chunks, np.dtype(args.dtype).type)
    if args.json:
        print(json.dumps(res), flush=True)
    else:
        print(f"{res['case']:24s} B={res['batch']:4d} {res['dtype']:8s} {res['agent_steps_per_s']:>12,d} agent-steps/s"
              f" ({res['agent_steps_per_cpu_s']:,d} per CPU-s)  peak RSS {res['peak_rss_mb']:,.0f} MB", flush=True)


if __name__ == "__main__":
    main()
