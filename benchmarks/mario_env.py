"""Env-only throughput of MarioEnv: env-steps/s through EnvBase.step and through the pure step.

    python benchmarks/mario_env.py [--batches 1 100 1000] [--steps 300]

Actions are a fixed mostly-run-right pattern drawn once up front (no policy cost). "EnvBase"
calls ``env.step`` per tick (no auto-reset) with the torch or the numba backend; "pure" calls the
step function on the state tuple (``mario_step``, or the numba ``mario_step_inplace``) plus
``mario_observe`` as the env would, and resets finished copies via ``mario_reset``; "kernel" is
the numba step alone. Numbers are env-steps per second = batch * ticks / seconds.
"""

from __future__ import annotations

import argparse
import time

import torch

from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mario.physics import MarioState, mario_observe, mario_reset, mario_step
from pts_torchrl.envs.mario.physics_numba import mario_step_inplace


def actions(steps: int, batch: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(0)
    right = torch.tensor([2, 5, 8, 11, 11, 8])
    pick = right[torch.randint(0, 6, (steps, batch), generator=gen)]
    return torch.where(torch.rand(steps, batch, generator=gen) < 0.2, torch.randint(0, 12, (steps, batch), generator=gen), pick)


def bench_envbase(batch: int, steps: int, backend: str) -> float:
    env = MarioEnv(batch_size=batch, backend=backend)
    acts = actions(steps, batch)
    td = env.reset()
    start = time.perf_counter()
    for a in acts:
        td["action"] = a
        td = env.step(td)["next"]
    return batch * steps / (time.perf_counter() - start)


def bench_pure(batch: int, steps: int, backend: str, observe: bool = True) -> float:
    env = MarioEnv(batch_size=batch)
    level, params, initial = env.level_tensors, env.params, env.state
    state = MarioState(*(t.clone() for t in initial))
    acts = actions(steps, batch)
    start = time.perf_counter()
    for a in acts:
        if backend == "numba":
            reward, terminated = mario_step_inplace(level, state, a, params)
        else:
            state, reward, terminated = mario_step(level, state, a, params)
        if observe:
            mario_observe(state, params)
            state = mario_reset(state, initial, terminated)
    return batch * steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 100, 1000])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} threads, {args.steps} ticks")
    cols = ["EnvBase torch", "EnvBase numba", "pure torch", "pure numba", "kernel numba"]
    print(f"{'B':>6} " + " ".join(f"{c:>14}" for c in cols) + "   (env-steps/s)")
    for b in args.batches:
        bench_pure(b, 5, "numba")  # warm-up (numba compiles or loads its cache)
        row = [
            bench_envbase(b, args.steps, "torch"),
            bench_envbase(b, args.steps, "numba"),
            bench_pure(b, args.steps, "torch"),
            bench_pure(b, args.steps, "numba"),
            bench_pure(b, args.steps, "numba", observe=False),
        ]
        print(f"{b:>6} " + " ".join(f"{v:>14,.0f}" for v in row))


if __name__ == "__main__":
    main()
