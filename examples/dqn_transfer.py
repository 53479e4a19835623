"""DQN with policy transfer in a plain TorchRL pipeline: Cart Pole -> Heavy Cart Pole, base / ppr / pts / pts+ppr.

A CleanRL-style single file. ``train`` is a standard TorchRL DQN (``Collector``, ``ReplayBuffer`` over a
``LazyTensorStorage``, ``QValueActor``, ``DQNLoss(delay_value=True)``, ``SoftUpdate``); the lines that add
transfer are marked ``# PTS`` and ``# PPR``. The source is the same DQN trained on Cart Pole (pole mass 0.1);
the target is Heavy Cart Pole (pole mass 1.0), on the project's batched ``CartPoleEnv`` or, with ``--gym``, on
gymnasium's ``CartPole-v1`` through torchrl's ``GymEnv`` (the heavy pole set on the unwrapped env).

    python examples/dqn_transfer.py --quick                       # tiny sizes: a table in about a minute
    python examples/dqn_transfer.py --seeds 10 --out runs/dqn     # more seeds; writes results.json there
    python examples/dqn_transfer.py --gym --seeds 10 --out runs/dqn-gym

Per method the table gives, as mean +- sd over seeds: the mean length of the target's training episodes,
of those that ended in the last quarter of the frames, and of one greedy evaluation episode per env copy
(capped at ``max_episode_steps``), with Student's t-test against ``base`` over the seeds. Longer is better.
The per-seed log and results.json add the mean unshaped return of the training episodes (PTS writes r + F to
``("next", "reward")``: returns are read from ``("next", "unshaped_reward")``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time
from pathlib import Path

import numpy as np
import scipy.stats
import torch

torch.set_num_threads(1)  # tiny networks: one thread is fastest (set before torchrl and gymnasium load)
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import GymEnv, SerialEnv, StepCounter, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate

from pts_torchrl.envs import CartPoleEnv
from pts_torchrl.modules import ActorSourcePolicy, NeuralTransferShaping, PolicyReuse, identity_mapping
from pts_torchrl.transforms import PTSTransform

METHODS = ("base", "ppr", "pts", "pts+ppr")


@dataclasses.dataclass
class Settings:
    source_frames: int = 12_800
    target_frames: int = 12_800
    n_envs: int = 4
    frames_per_batch: int = 64
    updates_per_batch: int = 8
    learning_starts: int = 512
    batch_size: int = 64
    buffer_size: int = 20_000
    lr: float = 1e-3
    gamma: float = 0.99
    tau: float = 0.01
    eps_init: float = 1.0
    eps_end: float = 0.05
    eps_fraction: float = 0.3
    hidden: int = 64
    psi: float = 1.0
    psi_decay: float = 0.95
    phi_lr: float = 1e-3
    max_episode_steps: int = 500


QUICK = Settings(source_frames=1_024, target_frames=1_024, frames_per_batch=64, updates_per_batch=2,
                 learning_starts=128, max_episode_steps=100)


def make_env(heavy: bool, gym: bool, seed: int, s: Settings):
    """Cart Pole (or Heavy Cart Pole), ``n_envs`` copies with a ``"step_count"`` key, uniform starts."""
    if not gym:
        return CartPoleEnv(batch_size=s.n_envs, seed=seed, start="uniform", max_episode_steps=s.max_episode_steps,
                           pole_mass=1.0 if heavy else 0.1)

    def one_env():
        env = GymEnv("CartPole-v1", max_episode_steps=s.max_episode_steps)
        if heavy:
            pole = env._env.unwrapped
            pole.masspole = 1.0
            pole.total_mass, pole.polemass_length = pole.masspole + pole.masscart, pole.masspole * pole.length
        return TransformedEnv(env, StepCounter())

    env = SerialEnv(s.n_envs, one_env)
    env.set_seed(seed)
    return env


def train(env, s: Settings, seed: int, method: str = "base", source: ActorSourcePolicy | None = None):
    """One DQN run; returns the actor and its training episodes: (the frame each ended at, length, unshaped return)."""
    torch.manual_seed(seed)
    spec = env.action_spec_unbatched
    actor = QValueActor(MLP(in_features=4, out_features=2, num_cells=[s.hidden, s.hidden]), in_keys=["observation"],
                        spec=spec)
    annealing = max(1, int(s.eps_fraction * s.target_frames))
    explore = EGreedyModule(spec, s.eps_init, s.eps_end, annealing)
    if "ppr" in method:  # PPR
        explore = PolicyReuse(source, identity_mapping(2), epsilon=s.eps_init, eps_end=s.eps_end,  # PPR
                              annealing_num_steps=annealing, psi=s.psi, decay=s.psi_decay, spec=spec)  # PPR
    policy = TensorDictSequential(actor, explore)
    postproc = None
    if "pts" in method:  # PTS
        phi = MLP(in_features=4, out_features=2, num_cells=[s.hidden])  # PTS
        postproc = PTSTransform(NeuralTransferShaping(source, identity_mapping(2), phi, s.gamma,  # PTS
                                                      optimizer=lambda p: torch.optim.Adam(p, lr=s.phi_lr)), policy=policy)  # PTS
    collector = Collector(env, policy, frames_per_batch=s.frames_per_batch, total_frames=s.target_frames,
                          postproc=postproc, auto_register_policy_transforms=False)
    buffer = ReplayBuffer(storage=LazyTensorStorage(s.buffer_size), batch_size=s.batch_size)
    loss = DQNLoss(actor, action_space=spec, delay_value=True)
    loss.make_value_estimator(gamma=s.gamma)
    optimizer = torch.optim.Adam(loss.parameters(), lr=s.lr)
    target = SoftUpdate(loss, tau=s.tau)
    reward_key = ("next", "reward") if postproc is None else ("next", "unshaped_reward")  # PTS: log r, not r + F
    episodes, frames, running = [], 0, torch.zeros(s.n_envs)
    for batch in collector:
        if batch.shape[-1] == 0:  # PTS: at frames_per_batch = n_envs (T = 1) the first batch is empty
            continue  # PTS
        if "ppr" in method:  # PPR
            explore.anneal(batch)  # PPR: psi decays once per finished episode
        frames += batch.numel()
        done, steps = batch["next", "done"].squeeze(-1), batch["next", "step_count"].squeeze(-1)
        for t, reward in enumerate(batch[reward_key].squeeze(-1).unbind(-1)):  # per step: the unshaped return
            running += reward
            episodes += [(frames, int(n), float(g)) for n, g in zip(steps[:, t][done[:, t]], running[done[:, t]])]
            running[done[:, t]] = 0.0
        buffer.extend(batch.reshape(-1))
        if len(buffer) >= s.learning_starts:
            for _ in range(s.updates_per_batch):
                optimizer.zero_grad()
                loss(buffer.sample())["loss"].backward()
                optimizer.step()
                target.step()
        explore.step(batch.numel())
    collector.shutdown()
    return actor, episodes


def evaluate(env, actor, max_steps: int) -> float:
    """Mean length of the first greedy episode of every copy (every copy is done by ``max_steps``)."""
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        rollout = env.rollout(max_steps, actor, break_when_any_done=False)
    return float(rollout["next", "done"].squeeze(-1).int().argmax(-1).double().mean() + 1)


def run_seed(seed: int, s: Settings, gym: bool, methods=METHODS) -> tuple[float, dict]:
    """The source DQN on Cart Pole (its greedy eval), then every method on Heavy Cart Pole (metrics per method)."""
    source_actor, _ = train(make_env(False, gym, seed, s), dataclasses.replace(s, target_frames=s.source_frames), seed)
    source_eval = evaluate(make_env(False, gym, seed + 2000, s), source_actor, s.max_episode_steps)
    source = ActorSourcePolicy(source_actor, n_actions=2)
    results = {}
    for method in methods:
        env = make_env(True, gym, seed + 1000, s)
        actor, episodes = train(env, s, seed, method, source)
        late = [n for f, n, _ in episodes if f > 0.75 * s.target_frames]
        results[method] = {"train": float(np.mean([n for _, n, _ in episodes])) if episodes else 0.0,
                           "return": float(np.mean([g for _, _, g in episodes])) if episodes else 0.0,
                           "last_quarter": float(np.mean(late)) if late else 0.0,
                           "eval": evaluate(make_env(True, gym, seed + 2000, s), actor, s.max_episode_steps), "episodes": len(episodes)}
    return source_eval, results


def table(per_seed: dict[int, dict]) -> str:
    """Mean +- sd over seeds per method and metric, with Student's t-test against base."""
    lines = [f"{'method':<8} {'train':>18} {'last quarter':>18} {'greedy eval':>18}   p vs base (train, last, eval)"]
    methods = next(iter(per_seed.values())).keys()
    metric = lambda m, k: np.array([r[m][k] for r in per_seed.values()])  # noqa: E731
    for method in methods:
        cells = [f"{metric(method, k).mean():8.1f} +- {metric(method, k).std(ddof=1) if len(per_seed) > 1 else 0:6.1f}"
                 for k in ("train", "last_quarter", "eval")]
        line = f"{method:<8} " + " ".join(f"{c:>18}" for c in cells)
        if method != "base" and len(per_seed) > 1:
            p = [scipy.stats.ttest_ind(metric(method, k), metric("base", k)).pvalue for k in ("train", "last_quarter", "eval")]
            line += "   " + ", ".join(f"{x:.2g}" for x in p)
        lines.append(line)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes (the CI run)")
    parser.add_argument("--gym", action="store_true", help="gymnasium CartPole-v1 through torchrl's GymEnv")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--out", type=Path, help="a folder for results.json (settings, seeds, numbers)")
    args = parser.parse_args()
    logging.getLogger("torchrl").setLevel(logging.WARNING)
    s = QUICK if args.quick else Settings()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    start, per_seed, source_eval = time.perf_counter(), {}, {}
    for seed in seeds:
        source_eval[seed], per_seed[seed] = run_seed(seed, s, args.gym, args.methods)
        print(f"seed {seed}: source {source_eval[seed]:.0f} on Cart Pole; on Heavy: "
              + ", ".join(f"{m} {r['eval']:.0f}" for m, r in per_seed[seed].items())
              + " (greedy eval); training return, unshaped: "
              + ", ".join(f"{m} {r['return']:.2f}" for m, r in per_seed[seed].items())
              + f" ({time.perf_counter() - start:.0f} s)", flush=True)
    env_name = "gymnasium CartPole-v1 (GymEnv)" if args.gym else "pts_torchrl CartPoleEnv"
    print(f"\nCart Pole -> Heavy Cart Pole, {env_name}, {len(seeds)} seeds, episode lengths (longer is better):")
    print(f"source greedy eval on Cart Pole: {np.mean(list(source_eval.values())):.1f}")
    print(table(per_seed))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        record = {"env": env_name, "seeds": seeds, "settings": dataclasses.asdict(s), "results": per_seed,
                  "source_eval": source_eval,
                  "table": table(per_seed), "seconds": round(time.perf_counter() - start, 1),
                  "torch": torch.__version__}
        (args.out / "results.json").write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
