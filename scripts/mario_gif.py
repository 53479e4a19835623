"""Learn Mario with enemies (PTS from a 100-episode source), then save the learned greedy episode as a GIF.

    python scripts/mario_gif.py --out docs/mario_target.gif --target-episodes 200   # made docs/mario_target.gif

The learner is the paper's tabular Q(lambda) (configs/mario.yaml), one trial, fused engine. The
episode shown is the learner's own behaviour at the end of learning: epsilon-greedy (epsilon 0.05)
on the final Q with uniform tie-breaking, from draws seeded by ``--seed``.
"""
from __future__ import annotations

import argparse
import tempfile

import torch

from pts_torchrl.config import load_config
from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mario.abstraction import mario_state_index
from pts_torchrl.envs.mario.render import render_frame, save_episode
from pts_torchrl.modules import LinearQ, epsilon_greedy
from pts_torchrl.modules.egreedy import N_DRAWS
from pts_torchrl.experiments.experiment import Experiment
from pts_torchrl.experiments.engines import make_run


def learned_target_q(source_episodes: int, target_episodes: int, seed: int) -> LinearQ:
    """The Q table of one PTS learner after ``target_episodes`` on the level with enemies."""
    cfg = load_config("configs/mario.yaml", "quick", [
        "trials=1", f"seed={seed}", "checkpoint_every_s=0", f"source.episodes={source_episodes}",
        f"transfer.source_episodes=[{source_episodes}]", "transfer.methods=[pts]", f"target.episodes={target_episodes}"])
    experiment = Experiment(cfg, tempfile.mkdtemp(prefix="mario-gif-"))
    experiment.write_header()
    source, target = experiment.plan[0], experiment.plan[-1]
    experiment.run_one(source)
    run = make_run(experiment.setup(target))
    while not run.finished:
        run.advance(10.0)
    steps, returns, weights = run.results()
    print(f"target points, first 10 episodes {returns[0, :10].mean():.0f}, last 10 {returns[0, -10:].mean():.0f}")
    return LinearQ.from_weight(weights, n_active=1)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/mario_target.gif")
    parser.add_argument("--source-episodes", type=int, default=100)
    parser.add_argument("--target-episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=int, default=2, help="keep one frame in this many")
    args = parser.parse_args(argv)
    q = learned_target_q(args.source_episodes, args.target_episodes, args.seed)
    generator = torch.Generator().manual_seed(args.seed)
    env = MarioEnv(batch_size=1, enemies=True)
    td = env.reset()
    frames, points, tick = [render_frame(env)], 0.0, 0
    while True:
        state = mario_state_index(td["can_jump"], td["on_ground"], td["facing_right"], td["can_shoot"], td["enemy_offset"])
        draws = torch.rand((1, N_DRAWS), generator=generator, dtype=torch.float64)
        td["action"], _ = epsilon_greedy(q.values(state[:, None]), draws, 0.05)
        td = env.step(td)
        points += float(td["next", "reward"].sum())
        tick += 1
        done = bool(td["next", "done"].any())
        if tick % args.every == 0 or done:
            frames.append(render_frame(env))
        if done:
            break
        td = td["next"]
    out = save_episode(frames, args.out, fps=30 // args.every)
    print(f"{out}: {len(frames)} frames, {tick} ticks, {points:.0f} points")


if __name__ == "__main__":
    main()
