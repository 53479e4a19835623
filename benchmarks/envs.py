"""Environment-only throughput of the batched classic-control envs (no learner, random actions).

Three paths per env and batch size B, each counted in env-steps (B per batched call):

- ``envbase``: the TorchRL way, ``_, td = env.step_and_maybe_reset(td.set("action", a))``: ``EnvBase.step``
  (the env's ``_step`` plus TorchRL's done/reward post-processing), ``step_mdp`` and the partial reset
  of the copies that are done.
- ``pure_loop``: what a fast trainer does without TensorDict: the pure ``*_step`` function, the step
  counter, the cap, and ``torch.where`` resets of the done copies to their start states.
- ``pure_step``: the pure ``*_step`` function alone.

Actions are drawn in advance (64 batches, cycled). ``resets/step`` is the fraction of env-steps that
end an episode (Mountain Car under random actions almost never ends within the 5000-step cap; Cart
Pole ends every ~20 steps), which is what separates ``envbase`` between the envs. Each number is
the best of ``--repeats`` spans of ``--seconds`` (wall clock); on a shared machine compare ratios
within one run.

    python benchmarks/envs.py                 # a table
    python benchmarks/envs.py --json          # one JSON object per line
    python benchmarks/envs.py --batch-sizes 1000 --seconds 2
"""
from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import torch

from pts_torchrl.envs import (
    CartPoleEnv,
    MountainCar3DEnv,
    MountainCarEnv,
    cart_pole_step,
    mountain_car_3d_step,
    mountain_car_step,
)

ENVS: dict[str, tuple[Callable[..., object], dict, Callable]] = {
    "mountain_car": (MountainCarEnv, {}, mountain_car_step),
    "mountain_car_3d": (MountainCar3DEnv, {}, mountain_car_3d_step),
    "cart_pole": (CartPoleEnv, {}, cart_pole_step),
    "heavy_cart_pole": (CartPoleEnv, {"pole_mass": 1.0}, cart_pole_step),
}


def timed(call: Callable[[int], int], seconds: float, repeats: int) -> tuple[float, float]:
    """Runs ``call(i)`` for ``repeats`` spans of at least ``seconds`` after a warm-up.

    Returns the best span's calls/s (the least disturbed by other processes) and the episode ends per
    call over all spans.
    """
    for i in range(50):
        call(i)
    best, n, ends = 0.0, 0, 0
    for _ in range(repeats):
        n0, start = n, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            for _ in range(100):
                ends += call(n)
                n += 1
        best = max(best, (n - n0) / elapsed)
    return best, ends / n


def bench_envbase(env, actions: list[torch.Tensor], seconds: float, repeats: int) -> tuple[float, float]:
    state = {"td": env.reset()}

    def call(i: int) -> int:
        td, state["td"] = env.step_and_maybe_reset(state["td"].set("action", actions[i % len(actions)]))
        return 0 if i < 50 else int(td.get(("next", "done")).sum())

    return timed(call, seconds, repeats)


def bench_pure_loop(env, step_fn, actions: list[torch.Tensor], seconds: float, repeats: int) -> tuple[float, float]:
    params, cap = env.params, env.max_episode_steps
    start = env.reset()["observation"]
    state = {"s": start.clone(), "t": torch.zeros(env.batch_size, dtype=torch.int64)}

    def call(i: int) -> int:
        s, _, terminated = step_fn(state["s"], actions[i % len(actions)], params)
        t = state["t"] + 1
        done = terminated | (t >= cap)
        state["s"] = torch.where(done.unsqueeze(-1), start, s)
        state["t"] = torch.where(done, 0, t)
        return 0 if i < 50 else int(done.sum())

    return timed(call, seconds, repeats)


def bench_pure_step(env, step_fn, actions: list[torch.Tensor], seconds: float, repeats: int) -> tuple[float, float]:
    params, s = env.params, env.reset()["observation"]

    def call(i: int) -> int:
        step_fn(s, actions[i % len(actions)], params)
        return 0

    return timed(call, seconds, repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 100, 1000])
    parser.add_argument("--envs", nargs="+", choices=list(ENVS), default=list(ENVS))
    parser.add_argument("--seconds", type=float, default=0.5, help="time per measurement span")
    parser.add_argument("--repeats", type=int, default=3, help="spans per measurement; the best is reported")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    args = parser.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if not args.json:
        print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, float32, CPU")
        print(f"{'env':<16} {'B':>5} {'path':<10} {'calls/s':>10} {'env-steps/s':>12} {'resets/step':>11}")
    for name in args.envs:
        cls, kwargs, step_fn = ENVS[name]
        for batch_size in args.batch_sizes:
            env = cls(batch_size=batch_size, seed=0, **kwargs)
            g = torch.Generator().manual_seed(0)
            actions = [torch.randint(0, env.n_actions, (batch_size,), generator=g) for _ in range(64)]
            runs = {
                "envbase": bench_envbase(env, actions, args.seconds, args.repeats),
                "pure_loop": bench_pure_loop(env, step_fn, actions, args.seconds, args.repeats),
                "pure_step": bench_pure_step(env, step_fn, actions, args.seconds, args.repeats),
            }
            for path, (calls, ends) in runs.items():
                row = {
                    "env": name,
                    "batch_size": batch_size,
                    "path": path,
                    "calls_per_s": round(calls, 1),
                    "env_steps_per_s": round(calls * batch_size, 1),
                    "resets_per_step": round(ends / batch_size, 5),
                    "threads": torch.get_num_threads(),
                    "torch": torch.__version__,
                }
                if args.json:
                    print(json.dumps(row), flush=True)
                else:
                    print(
                        f"{name:<16} {batch_size:>5} {path:<10} {calls:>10.0f} {calls * batch_size:>12.3e}"
                        f" {ends / batch_size:>11.4f}",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
