"""Policy transfer to a neural Q: PTS and PPR beside an MLP, on Cart Pole -> Heavy Cart Pole.

The source is the paper's: Cart Pole learned by tile-coded Q(lambda) with the angle shaping
(``configs/cart_pole.yaml``, fused engine). The target learner is not: one MLP per trial (64 tanh
units), one-step semi-gradient Q-learning with Adam, gamma 0.99, epsilon 0.05. The transfer modules
are the library's, unchanged: PTS learns its Phi over the target's tile coding (its own encoder),
PPR reuses the source's greedy action with probability psi (1, decaying by 0.99 per episode).

    python examples/neural_q_transfer.py                      # 8 trials, 100 target episodes, 4 methods
    python examples/neural_q_transfer.py --methods base pts --trials 4 --out neural.csv

Prints each method's mean episode length per tenth of the run, then per method the mean over all
episodes and over the last 30% with Student's t-test against ``base`` over the trials' means (the
paper's test), and writes a tidy CSV (method, trial, episode, steps). Longer episodes are better
(the pole stays up). ``--summarise CSV`` prints the summary of an earlier run's CSV.
"""
from __future__ import annotations

import argparse
import csv
import gzip
import time

import numpy as np
import scipy.stats
import torch

from pts_torchrl.config import load_config
from pts_torchrl.learners import SemiGradientTD
from pts_torchrl.modules import BatchedMLPQ, EpsilonGreedy, PolicyReuse, PolicyTransferShaping
from pts_torchrl.trainers import ClassicControlTask, OnlineTrainer
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.factories import make_encoder, make_env, make_mapping, make_source_policy
from pts_torchrl.trainers.online import EpisodeLog
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec

CONFIG = "configs/cart_pole.yaml"
GAMMA, EPSILON, LEARNING_RATE, HIDDEN = 0.99, 0.05, 1e-3, (64,)
PTS_BETA, PTS_LAMBDA, PPR_DECAY = 0.1 / 32, 0.95, 0.99
METHODS = ("base", "ppr", "pts", "pts+ppr")


def experiment_config(trials: int, device: str = "cpu"):
    return load_config(CONFIG, "quick", [f"trials={trials}", "checkpoint_every_s=0", f"engine.device={device}",
                                         "engine.backend=fused" if device == "cpu" else "engine.backend=torch"])


def learn_source(trials: int, episodes: int, seed: int = 0) -> torch.Tensor:
    """The paper's Cart Pole source, ``episodes`` of tile-coded Q(lambda): weights ``[trials, 2, F]``."""
    cfg = experiment_config(trials)
    run = make_run(RunSetup(cfg.source, cfg.source.learner, RunSpec("source", 0, "base", seed, episodes), cfg, None))
    while not run.finished:
        run.advance(10.0)
    return run.results()[2]


def run_method(method: str, source_weights: torch.Tensor, episodes: int, seed: int = 0,
               device: str = "cpu") -> EpisodeLog:
    """``episodes`` of a neural Q on Heavy Cart Pole per trial, with ``method``'s transfer modules."""
    trials = source_weights.shape[0]
    cfg = experiment_config(trials, device)
    env = make_env(cfg.target.env, trials, seed + 1, torch.float32, device)
    q = BatchedMLPQ(trials, 4, env.n_actions, HIDDEN, cfg.target.features.ranges, device=device,
                    generator=torch.Generator().manual_seed(seed))
    learner = SemiGradientTD(q, "q_learning", GAMMA, optimizer=lambda p: torch.optim.Adam(p, lr=LEARNING_RATE))
    source = make_source_policy(cfg.source.features, source_weights.to(device))
    mapping = make_mapping(cfg.transfer.mapping, env.n_actions, device)
    behaviour, shaping = EpsilonGreedy(EPSILON, device=device), None
    if "ppr" in method:
        behaviour = PolicyReuse(source, mapping, trials, EPSILON, 1.0, PPR_DECAY, device=device)
    if "pts" in method:
        coder = make_encoder(cfg.target.features, device)
        shaping = PolicyTransferShaping(source, mapping, trials, coder.n_features, coder.n_tilings, PTS_BETA, GAMMA,
                                        PTS_LAMBDA, encoder=coder, device=device)
    trainer = OnlineTrainer(ClassicControlTask(env), q, learner, behaviour, shaping, episodes=episodes, seed=seed)
    return trainer.run()


def summarise(steps: dict[str, np.ndarray]) -> None:
    """Mean episode length over all episodes and the last 30% per method (``steps[m]`` ``[trials, episodes]``)."""
    tail = max(1, round(0.3 * next(iter(steps.values())).shape[1]))
    print(f"per trial, then across trials (mean +- sd); p: Student's t-test against base ({tail} last episodes):")
    for method, s in steps.items():
        overall, last = s.mean(1), s[:, -tail:].mean(1)
        line = f"  {method:<8} all {overall.mean():7.1f} +- {overall.std(ddof=1):6.1f}   last {last.mean():7.1f} +- {last.std(ddof=1):6.1f}"
        if method != "base" and "base" in steps:
            base = steps["base"]
            p_all = scipy.stats.ttest_ind(overall, base.mean(1)).pvalue
            p_last = scipy.stats.ttest_ind(last, base[:, -tail:].mean(1)).pvalue
            line += f"   p(all) {p_all:.2g}   p(last) {p_last:.2g}"
        print(line)


def read_csv(path: str) -> dict[str, np.ndarray]:
    """``{method: steps [trials, episodes]}`` from this script's CSV (gzipped if it ends in ``.gz``)."""
    table: dict[str, dict[int, dict[int, int]]] = {}
    with (gzip.open if path.endswith(".gz") else open)(path, "rt", newline="") as f:
        for row in csv.DictReader(f):
            table.setdefault(row["method"], {}).setdefault(int(row["trial"]), {})[int(row["episode"])] = int(row["steps"])
    return {m: np.array([[e[k] for k in sorted(e)] for _, e in sorted(trials.items())]) for m, trials in table.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=100, help="target episodes per trial")
    parser.add_argument("--source-episodes", type=int, default=50)
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", default="neural_q_transfer.csv")
    parser.add_argument("--summarise", metavar="CSV", help="only print the summary of an earlier run's CSV")
    args = parser.parse_args()
    if args.summarise:
        summarise(read_csv(args.summarise))
        return
    torch.set_num_threads(1)  # per-step tensors are tiny: one thread is fastest
    source = learn_source(args.trials, args.source_episodes, args.seed)
    windows = max(1, args.episodes // 10)
    rows, by_method = [], {}
    print(f"mean episode length per {windows} episodes ({args.trials} trials, seed {args.seed}):")
    for method in args.methods:
        start = time.perf_counter()
        steps = run_method(method, source, args.episodes, args.seed, args.device).steps.cpu()
        means = [f"{steps[:, i:i + windows].double().mean():6.1f}" for i in range(0, args.episodes, windows)]
        print(f"  {method:<8} {' '.join(means)}   ({time.perf_counter() - start:.0f} s)")
        rows += [(method, b, e + 1, int(steps[b, e])) for b in range(args.trials) for e in range(args.episodes)]
        by_method[method] = steps.double().numpy()
    with open(args.out, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "trial", "episode", "steps"])
        writer.writerows(rows)
    summarise(by_method)
    print(f"episodes in {args.out}")


if __name__ == "__main__":
    main()
