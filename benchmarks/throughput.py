"""Throughput of the production engine per paper experiment, a peer measured beside it, and the paper's wall time.

Cases (each in its own process, so ``peak_rss_mb`` is the case's own peak; all from ``configs/``, paper
profile, ``trials=B``, the config's engine ``fused``):

- ``mc2d-qlambda`` (B = 1, 100, 1000): the Mountain Car source phase, MC2D Watkins Q(lambda),
  14 tilings of 10x10.
- ``mc3d-sarsa-pts-ppr`` (B = 100): the Mountain Car target with method ``pts+ppr``: MC3D
  SARSA(lambda) with dynamic PTS and PPR, 14 tilings of 10^4. The source table ``[B, 3, 1694]`` is
  *learned*: the config's MC2D source run for 25 episodes (the paper's shorter transfer point), run
  untimed in the same process first.
- ``heavy-cartpole-qlambda-pts`` (B = 100): the Cart Pole target with method ``pts``: Heavy Cart
  Pole Q(lambda) with dynamic PTS, 32 tilings of 10^4; source learned the same way (25 Cart Pole
  episodes with the static angle shaping).
- ``mario-qlambda-pts`` (B = 100): the Mario target with method ``pts`` and a random source table
  ``[B, 12, 7072]`` (uniform in [0, 1)) on the Mario fused kernel, when ``configs/mario.yaml`` can
  be run; otherwise a skip note.
- ``mushroomrl-mc2d`` (one agent): MushroomRL's ``TrueOnlineSARSALambda`` with its ``Tiles``
  features (14 tilings of 10x10 over gymnasium's observation box, uniform offsets), epsilon 0.1,
  alpha 0.1/14, lambda 0.95, gamma 1, horizon 5000, on gymnasium ``MountainCar-v0`` (unwrapped, so
  the horizon is the only cap), stepped by MushroomRL's ``Core.learn(n_steps_per_fit=1)``. Needs the
  ``bench`` extra (``pip install -e '.[bench]'``); without it the case prints a skip note.
- the other runs of the paper plans, for the estimate (B = 100, sources learned the same way):
  ``mc3d-sarsa-{base,ppr,pts}``, ``cartpole-qlambda-angle`` (the Cart Pole source: Q(lambda) with the
  static angle shaping), ``heavy-cartpole-qlambda-{base,ppr,pts-ppr}``, ``mario-source-qlambda`` (the level
  without enemies) and ``mario-qlambda-{base,ppr,pts-ppr}``.

A number is the median of ``--repeats`` timed spans of the run's ``advance`` (``Core.learn`` for
MushroomRL) after a warm-up span; ``agent_steps_per_cpu_s`` divides by the process's CPU time (all threads)
instead, steadier on a shared machine. Then an estimate of ``pts-torchrl reproduce all --profile paper``:
every run of each family's plan (``pts_torchrl.experiments.experiment.plan_runs``) times ``trials``
times its episodes times the run's mean episode length (``MEAN_EPISODE_STEPS``), divided by the measured
rate of the case of its phase and method (:func:`rate_case`), and issue 6's targets, met or not.
Rows carry ``path``: ``fused``, ``torch`` or ``mushroom-rl``. ``--quick`` runs tiny spans at
B = 2 in this one process (peak RSS then accumulates): the smoke test's setting.

``--device cuda`` measures the same cases on the torch path (``engine.backend=torch``,
``engine.device=cuda``; the fused path is CPU-only) and adds ``peak_device_mb``, the peak of
``torch.cuda.max_memory_allocated``. The torch path's source tables (``--backend torch``, implied by a
GPU) are learned untimed on the CPU fused path at B = min(B, 100) and repeated to B. A case whose Q
(and Phi) tables would not fit in 90% of the free device memory is a skip note. ``--batches``
replaces every case's batch sizes (not MushroomRL's). ``--set KEY=VALUE ...`` overrides every case's config
(the rows carry ``overrides``; no estimate or targets then): ``--set source.learner.lmbda=0`` measures the
engine with one-step traces, the floor of what other trace schemes could reach.

    python benchmarks/throughput.py               # a table and the estimate
    python benchmarks/throughput.py --json        # one JSON object per line (the estimate last)
    python benchmarks/throughput.py --cases mc2d-qlambda mushroomrl-mc2d --seconds 5
    python benchmarks/throughput.py --rows rows.jsonl   # the estimate again from saved --json rows
    python benchmarks/throughput.py --device cuda --batches 100 10000 --json   # a GPU (docs/benchmarks.md)
    python benchmarks/throughput.py --cases mc2d-qlambda --batches 100 --set source.learner.lmbda=0
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from pts_torchrl.experiments.factories import DTYPES, make_encoder, make_env
from pts_torchrl.experiments.runs import TorchRun

from _common import CONFIGS, build_run, config, learned_source, machine, measure, peak_rss_mb, run_cases

CASES: dict[str, tuple[int, ...]] = {
    "mc2d-qlambda": (1, 100, 1000),
    "mc3d-sarsa-pts-ppr": (100,),
    "heavy-cartpole-qlambda-pts": (100,),
    "mario-qlambda-pts": (100,),
    "mushroomrl-mc2d": (1,),
}
SOURCE_EPISODES = 25
"""Source episodes learned before the timed transfer runs (the paper's first transfer point)."""
SOURCE_BATCH = 100
"""The torch path's source tables are learned (fused, CPU) at most this many trials at a time, then repeated."""

# Mean agent-steps per episode of each run of the paper plan (``RunSpec.name``): the committed 100-trial runs'
# `steps` (docs/experiments/<family>-100-trials-standard/episodes.csv.gz; source-k is the first k episodes of the
# source run, which a relearned k-episode source repeats), the mean over trials and episodes. They were 2-5-trial
# samples before, up to 25% off for Mario (target-100-pts 1370.4 against 1680.7).
MEAN_EPISODE_STEPS: dict[str, dict[str, float]] = {
    "mountain_car": {"source-25": 703.4, "source-100": 327.3,
                     "target-25-base": 843.8, "target-25-ppr": 943.0, "target-25-pts": 687.9,
                     "target-25-pts+ppr": 785.4, "target-100-base": 848.2, "target-100-ppr": 826.9,
                     "target-100-pts": 692.9, "target-100-pts+ppr": 682.5},
    "cart_pole": {"source-25": 72.1, "source-100": 156.3,
                  "target-25-base": 428.4, "target-25-ppr": 27.3, "target-25-pts": 191.1,
                  "target-25-pts+ppr": 235.4, "target-100-base": 422.7, "target-100-ppr": 34.4,
                  "target-100-pts": 267.4, "target-100-pts+ppr": 379.8},
    "mario": {"source-10": 2564.1, "source-100": 1430.1,
              "target-10-base": 2329.9, "target-10-ppr": 1771.9, "target-10-pts": 2130.3,
              "target-10-pts+ppr": 2002.7, "target-100-base": 2301.8, "target-100-ppr": 1071.5,
              "target-100-pts": 1680.7, "target-100-pts+ppr": 1290.2},
}
FAMILY_CASES = {"mountain_car": ("mc2d-qlambda", "mc3d-sarsa"), "cart_pole": ("cartpole-qlambda-angle",
                "heavy-cartpole-qlambda"), "mario": ("mario-source-qlambda", "mario-qlambda")}


def rate_case(family: str, phase: str, method: str) -> str:
    """The measured case (at B = 100) of a run of a family's paper plan: its source case, or its target case of
    ``method`` (``mc3d-sarsa-pts-ppr`` for ``pts+ppr``)."""
    source, target = FAMILY_CASES[family]
    return source if phase == "source" else f"{target}-{method.replace('+', '-')}"


MARIO_ACTIONS = 12
GB3_MB = 3 * 1024  # peak_rss_mb is in MiB (ru_maxrss / 1024)
FAMILIES = {"mountain_car": "mountain_car.yaml", "cart_pole": "cart_pole.yaml", "mario": "mario.yaml"}


def _skip(case: str, batch: int, why: str) -> dict:
    return {"case": case, "batch": batch, "path": None, "agent_steps_per_s": None, "peak_rss_mb": None,
            "agent_steps_per_cpu_s": None, "skipped": why}


CASE_RUNS = {rate_case(family, phase, method): (FAMILIES[family], phase, method) for family in FAMILIES
             for phase, method in [("source", "base"), *(("target", m) for m in ("base", "ppr", "pts", "pts+ppr"))]}
"""Each case's config, phase and method."""
RUN_CASES: dict[str, tuple[int, ...]] = {case: (100,) for case in CASE_RUNS if case not in CASES}
"""The other runs of the paper plans (each phase and method of each family), measured at B = 100 for the estimate
(every case runs by default; the five of :data:`CASES` are the headline cases)."""


def is_mario(case: str) -> bool:
    """Whether ``case`` runs ``configs/mario.yaml`` (random source tables; a build failure is a skip note)."""
    return CASE_RUNS[case][0] == FAMILIES["mario"]


OVERRIDES: list[str] = []
"""``--set`` config overrides applied to every case (``KEY=VALUE``, as ``pts-torchrl run --set``)."""


def case_config(case: str, batch: int, device: str = "cpu", backend: str = "fused"):
    """The paper-profile config of ``case`` at ``trials=batch`` on ``device`` and ``backend``, with :data:`OVERRIDES`."""
    return config(CASE_RUNS[case][0], backend, batch, f"engine.device={device}", *OVERRIDES)


def table_bytes(case: str, batch: int, device: str) -> int:
    """Bytes of the learner's Q table and, with PTS, of Phi: ``B x A x F`` each."""
    cfg = case_config(case, batch, device, "torch")
    _, phase, method = CASE_RUNS[case]
    task = cfg.source if phase == "source" else cfg.target
    n_actions = make_env(task.env, 1, 0, DTYPES[cfg.engine.dtype]).n_actions
    tables = 2 if "pts" in method else 1
    return tables * batch * n_actions * make_encoder(task.features).n_features * DTYPES[cfg.engine.dtype].itemsize


def source_table(case: str, batch: int, backend: str) -> torch.Tensor:
    """The source weights ``[B, A_src, F_src]`` of a transfer case: learned on the CPU (fused) or random (Mario)."""
    if is_mario(case):
        n_states = case_config(case, 1).source.features.n_states
        return torch.rand((batch, MARIO_ACTIONS, n_states), dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    learn_at = batch if backend == "fused" else min(batch, SOURCE_BATCH)
    learned = learned_source(case_config(case, learn_at), SOURCE_EPISODES)
    return learned.repeat(-(-batch // learn_at), 1, 1)[:batch]


def build(case: str, batch: int, device: str = "cpu", backend: str = "fused"):
    """The timed run of ``case`` (learned source tables are trained here, untimed)."""
    _, phase, method = CASE_RUNS[case]
    cfg = case_config(case, batch, device, backend)
    if phase == "source":
        return build_run(cfg, "source")
    try:
        return build_run(cfg, "target", method, source_table(case, batch, backend))
    except Exception as error:  # Mario not wired (yet): any failure to build is a skip note, never an error
        if not is_mario(case):
            raise
        raise RuntimeError(f"{type(error).__name__}: {error}") from error


def mushroom_rate(seconds: float, repeats: int, warmup: float) -> tuple[list[float], list[float]]:
    """Agent-steps/s of MushroomRL's tile-coded TrueOnlineSARSALambda on gymnasium MountainCar-v0."""
    import gymnasium
    from mushroom_rl.algorithms.value import TrueOnlineSARSALambda
    from mushroom_rl.core import Core, Environment, MDPInfo
    from mushroom_rl.features import Features
    from mushroom_rl.features.tiles import Tiles
    from mushroom_rl.policy import EpsGreedy
    from mushroom_rl.utils.parameters import Parameter
    from mushroom_rl.utils.spaces import Box, Discrete

    class GymnasiumMountainCar(Environment):
        """gymnasium's MountainCar-v0 physics behind MushroomRL's Environment API (MushroomRL 1.10 wraps gym)."""

        def __init__(self, horizon: int) -> None:
            self.env = gymnasium.make("MountainCar-v0").unwrapped
            box = self.env.observation_space
            super().__init__(MDPInfo(Box(box.low, box.high), Discrete(3), 1.0, horizon))
            self.env.reset(seed=0)

        def reset(self, state=None):
            return self.env.reset()[0]

        def step(self, action):
            obs, reward, terminated, _, info = self.env.step(int(action[0]))
            return obs, reward, terminated, info

    mdp = GymnasiumMountainCar(5000)
    space = mdp.info.observation_space
    features = Features(tilings=Tiles.generate(14, [10, 10], space.low, space.high, uniform=True))
    agent = TrueOnlineSARSALambda(mdp.info, EpsGreedy(epsilon=Parameter(0.1)), learning_rate=Parameter(0.1 / 14),
                                  lambda_coeff=0.95, features=features,
                                  approximator_params=dict(input_shape=(features.size,), output_shape=(3,), n_actions=3))
    core = Core(agent, mdp)
    start = time.perf_counter()
    core.learn(n_steps=500, n_steps_per_fit=1, quiet=True)
    steps = max(100, int(500 / (time.perf_counter() - start) * warmup))
    core.learn(n_steps=steps, n_steps_per_fit=1, quiet=True)
    rates, cpu_rates = [], []
    for _ in range(repeats):
        steps = max(100, int(rates[-1] * seconds) if rates else steps)
        start, cpu = time.perf_counter(), time.process_time()
        core.learn(n_steps=steps, n_steps_per_fit=1, quiet=True)
        rates.append(steps / (time.perf_counter() - start))
        cpu_rates.append(steps / max(time.process_time() - cpu, 1e-9))
    return rates, cpu_rates


def device_room(case: str, batch: int, device: str) -> str | None:
    """Why ``case`` cannot be measured at ``batch`` on ``device`` (its tables do not fit), else ``None``."""
    if device == "cpu":
        return None
    need, free = table_bytes(case, batch, device), torch.cuda.mem_get_info(torch.device(device))[0]
    if need > 0.9 * free:
        return f"its tables need {need / 2**30:.1f} GiB, {device} has {free / 2**30:.1f} GiB free"
    return None


def run_one(case: str, batch: int, seconds: float, repeats: int, warmup: float, device: str = "cpu",
            backend: str = "fused") -> dict:
    if case == "mushroomrl-mc2d":
        try:
            import mushroom_rl  # noqa: F401
        except Exception as error:  # not installed, or fails to import against this torch/numpy
            return _skip(case, batch, f"mushroom-rl unavailable ({type(error).__name__}: {error}); "
                                      "pip install -e '.[bench]'")
        (rates, cpu_rates), path = mushroom_rate(seconds, repeats, warmup), "mushroom-rl"
    else:
        too_big = device_room(case, batch, device)
        if too_big:
            return _skip(case, batch, too_big)
        try:
            run = build(case, batch, device, backend)
        except RuntimeError as error:
            if not is_mario(case):
                raise
            return _skip(case, batch, f"configs/mario.yaml cannot run yet ({error})")
        (rates, cpu_rates), path = measure(run, seconds, repeats, warmup), "torch" if isinstance(run, TorchRun) else "fused"
    row = {"case": case, "batch": batch, "path": path, "agent_steps_per_s": round(statistics.median(rates)),
           "peak_rss_mb": peak_rss_mb(), "agent_steps_per_cpu_s": round(statistics.median(cpu_rates))}
    if OVERRIDES:
        row["overrides"] = list(OVERRIDES)
    if device != "cpu" and case != "mushroomrl-mc2d":
        row["device"] = torch.cuda.get_device_name(torch.device(device))
        row["peak_device_mb"] = round(torch.cuda.max_memory_allocated(torch.device(device)) / 2**20, 1)
    return row


def expected_agent_steps(family: str, cfg) -> dict[str, float]:
    """Agent-steps of every run of a family's paper plan, summed per measured case (:func:`rate_case`; ``KeyError``
    for a run with no mean episode length)."""
    from pts_torchrl.experiments.experiment import plan_runs

    total: dict[str, float] = {}
    for spec in plan_runs(cfg):
        mean = MEAN_EPISODE_STEPS.get(family, {}).get(spec.name)
        if mean is None:
            raise KeyError(f"no mean episode length for {family} {spec.name}")
        case = rate_case(family, spec.phase, spec.method)
        total[case] = total.get(case, 0.0) + cfg.trials * spec.episodes * mean
    return total


def paper_estimate(rows: list[dict]) -> dict:
    """Wall time of ``pts-torchrl reproduce all --profile paper``: each run of each family's plan at the measured
    B = 100 rate of its case."""
    from pts_torchrl.config import load_config

    rates = {}
    for r in sorted(rows, key=lambda r: abs(r["batch"] - 100), reverse=True):  # B = 100 wins where measured
        if r["agent_steps_per_s"]:
            rates[r["case"]] = r["agent_steps_per_s"]
    parts, family_minutes, missing = {}, {}, []
    for family, name in FAMILIES.items():
        cfg = load_config(CONFIGS / name, "paper")
        try:
            expected = expected_agent_steps(family, cfg)
        except KeyError as error:
            missing.append(f"{family} ({error.args[0]})")
            continue
        for case, steps in expected.items():
            if case not in rates:
                missing.append(f"{family} (no {case} rate)")
                continue
            parts[f"{family}/{case}"] = {"agent_steps": steps, "rate": rates[case], "minutes": round(steps / rates[case] / 60, 2)}
            family_minutes[family] = family_minutes.get(family, 0.0) + steps / rates[case] / 60
    return {"estimate": "reproduce all --profile paper", "minutes": round(sum(family_minutes.values()), 1),
            "families": {f: round(m, 1) for f, m in family_minutes.items()}, "parts": parts, "not_included": missing}


def targets(rows: list[dict], est: dict) -> dict[str, bool | None]:
    """Issue 6's targets: met (True), missed (False) or not measured (None)."""
    by = {(r["case"], r["batch"]): r for r in rows if r["agent_steps_per_s"]}
    mc2d, peer = by.get(("mc2d-qlambda", 100)), by.get(("mushroomrl-mc2d", 1))
    out = {"mc2d-qlambda B=100 >= 1,000,000/s": mc2d["agent_steps_per_s"] >= 1e6 if mc2d else None,
           "mc2d-qlambda B=100 >= 200x mushroomrl-mc2d":
               mc2d["agent_steps_per_s"] >= 200 * peer["agent_steps_per_s"] if mc2d and peer else None}
    for case in ("mc3d-sarsa-pts-ppr", "heavy-cartpole-qlambda-pts"):
        row = by.get((case, 100))
        out[f"{case} B=100 >= 400,000/s"] = row["agent_steps_per_s"] >= 4e5 if row else None
        out[f"{case} B=100 peak RSS < 3 GB"] = row["peak_rss_mb"] < GB3_MB if row else None
    out["paper estimate < 60 min"] = est["minutes"] < 60 if not est["not_included"] else None
    return out


def show(row: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(row), flush=True)
    elif "skipped" in row:
        print(f"{row['case']:<27} B={row['batch']:<5d} skipped: {row['skipped']}", flush=True)
    else:
        print(f"{row['case']:<27} B={row['batch']:<5d} {row['path']:<11} {row['agent_steps_per_s']:>12,d} agent-steps/s"
              f" ({row['agent_steps_per_cpu_s']:>10,d} per CPU-s)  peak RSS {row['peak_rss_mb']:>7,.0f} MB"
              + (f", {row['device']} {row['peak_device_mb']:,.0f} MB" if "device" in row else ""), flush=True)


def show_estimate(est: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(est), flush=True)
        return
    print(f"\n`pts-torchrl reproduce all --profile paper`, estimated: {est['minutes']:,.1f} min "
          f"({', '.join(f'{f} {m:,.1f}' for f, m in est['families'].items())})")
    for part, p in est["parts"].items():
        print(f"  {part:<44} {p['agent_steps']:>14,.0f} agent-steps at {p['rate']:>10,d}/s = {p['minutes']:7.1f} min")
    for part in est["not_included"]:
        print(f"  not included: {part}")
    print("targets (issue 6):")
    for name, met in est["targets"].items():
        print(f"  {name:<48} {'met' if met else 'not measured' if met is None else 'MISSED'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=[*CASES, *RUN_CASES], default=[*CASES, *RUN_CASES],
                        help="default: every case (the five headline cases, then the estimate's other runs)")
    parser.add_argument("--seconds", type=float, default=3.0, help="wall time of one timed span")
    parser.add_argument("--repeats", type=int, default=3, help="timed spans; the median is reported")
    parser.add_argument("--warmup", type=float, default=1.0, help="untimed span first (numba loads its cache)")
    parser.add_argument("--quick", action="store_true", help="tiny spans at B=2, in this process")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    parser.add_argument("--rows", help="no measuring: the estimate and targets from the rows of an earlier --json run")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (a GPU implies --backend torch)")
    parser.add_argument("--backend", choices=["fused", "torch"], default="fused", help="the engine (default fused)")
    parser.add_argument("--batches", nargs="+", type=int, help="batch sizes for every case (default: each case's own)")
    parser.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="config overrides for every case (e.g. source.learner.lmbda=0): rows only, no estimate")
    parser.add_argument("--one", nargs=2, metavar=("CASE", "B"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    OVERRIDES[:] = args.overrides
    timing = (args.seconds, args.repeats, args.warmup)
    if args.device != "cpu":
        if not torch.cuda.is_available():
            parser.error(f"--device {args.device}: torch finds no CUDA device on this machine")
        args.backend = "torch"
    if args.one:
        show(run_one(args.one[0], int(args.one[1]), *timing, args.device, args.backend), args.json)
        return
    if not args.json:
        print("machine:", machine(), "device:", args.device, "backend:", args.backend)
    rows = []
    if args.rows:
        with open(args.rows) as f:
            rows = [row for row in map(json.loads, f) if "case" in row]
        args.cases = []
    for case in args.cases:
        own = CASES.get(case) or RUN_CASES[case]
        batches = own if args.batches is None or case == "mushroomrl-mc2d" else args.batches
        for batch in batches:
            if args.quick:
                batch = 1 if case == "mushroomrl-mc2d" else 2
                found = [run_one(case, batch, 0.05, 1, 0.05, args.device, args.backend)]
            else:
                common = ["--seconds", str(args.seconds), "--repeats", str(args.repeats), "--warmup", str(args.warmup),
                          "--device", args.device, "--backend", args.backend] + \
                         (["--set", *args.overrides] if args.overrides else [])
                found = run_cases(__file__, [[case, str(batch), *common]])
            for row in found:
                show(row, args.json)
            rows.extend(found)
            if args.quick:
                break
    if args.overrides:  # the estimate and the targets are the paper configs'
        return
    est = paper_estimate(rows)
    est["targets"] = targets(rows, est)
    show_estimate(est, args.json)


if __name__ == "__main__":
    main()
