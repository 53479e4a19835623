"""Why PTS+PPR hurts the DQN of examples/dqn_transfer.py: the scale of F against DQN's targets, Phi's step size, PPR.

Per seed (the example's seeds 0-9 and settings): the source DQN, then pts and pts+ppr at Phi's default step size
(Adam 1e-3) and at 1e-4, with every shaped batch recorded: F at terminal transitions (F = -Phi(s_T, a_T)), |F|
elsewhere, the DQN's Q(s, a) at collection and the unshaped reward. Base is read from the committed 10-seed run
(its code path did not change). python diagnose.py [--gym] --out DIR; with a results.json in DIR it goes on
with the seeds not there yet.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.stats
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "examples"))
import dqn_transfer as ex  # noqa: E402
from pts_torchrl.transforms import PTSTransform  # noqa: E402

RECORD: list = []
forward = PTSTransform.forward


def recording_forward(self, tensordict):
    out = forward(self, tensordict)
    if out.shape[-1]:
        f = out["next", "shaping"].reshape(-1).double()
        term = out["next", "terminated"].reshape(-1)
        RECORD.append((f[term].sum().item(), int(term.sum()), f[~term].abs().sum().item(), int((~term).sum()),
                       out["chosen_action_value"].reshape(-1).double().abs().mean().item(),
                       out["next", "unshaped_reward"].reshape(-1).double().abs().mean().item()))
    return out


PTSTransform.forward = recording_forward


def summary(record):
    r = np.array(record)
    half = len(r) // 2
    stats = {}
    for name, part in (("all", r), ("first_half", r[:half]), ("second_half", r[half:])):
        stats[name] = {"f_terminal": float(part[:, 0].sum() / max(part[:, 1].sum(), 1)),
                       "abs_f_other": float(part[:, 2].sum() / max(part[:, 3].sum(), 1)),
                       "abs_q": float(part[:, 4].mean()), "abs_r": float(part[:, 5].mean())}
    return stats


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--gym", action="store_true")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--quick", action="store_true", help="the example's tiny sizes (a smoke test)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    s = ex.QUICK if args.quick else ex.Settings()
    folder = "gymnasium" if args.gym else "pts-torchrl-envs"
    base_file = Path(__file__).resolve().parents[1] / "dqn-transfer-10-seeds" / folder / "results.json"
    base = json.loads(base_file.read_text())["results"]
    out, start, earlier = {}, time.perf_counter(), 0.0
    done = args.out / "results.json"
    if done.is_file():  # a partial run keeps its seeds: go on with the next ones
        record = json.loads(done.read_text())
        out, earlier = {int(seed): value for seed, value in record["per_seed"].items()}, record["seconds"]
    for seed in range(args.seeds):
        if seed in out:
            continue
        source_env = ex.make_env(False, args.gym, seed, s)
        source_actor, _ = ex.train(source_env, dataclasses.replace(s, target_frames=s.source_frames), seed)
        source = ex.ActorSourcePolicy(source_actor, n_actions=2)
        out[seed] = {}
        for lr in (1e-3, 1e-4):
            for method in ("pts", "pts+ppr"):
                RECORD.clear()
                settings = dataclasses.replace(s, phi_lr=lr)
                actor, episodes = ex.train(ex.make_env(True, args.gym, seed + 1000, s), settings, seed, method, source)
                out[seed][f"{method} lr={lr:g}"] = {
                    "eval": ex.evaluate(ex.make_env(True, args.gym, seed + 2000, s), actor, s.max_episode_steps),
                    "train": float(np.mean([n for _, n, _ in episodes])), **summary(RECORD)}
        print(seed, {k: round(v["eval"]) for k, v in out[seed].items()}, round(time.perf_counter() - start), flush=True)
        write(args, base, out, earlier + time.perf_counter() - start)  # after every seed: kept if interrupted


def write(args, base, out: dict, seconds: float) -> None:
    """results.json: per setting the greedy eval (mean, sd, Student's t-test against base) and the F statistics."""
    rows = []
    base_eval = np.array([base[str(seed)]["base"]["eval"] for seed in out])
    for key in out[0]:
        ev = np.array([out[seed][key]["eval"] for seed in out])
        p = scipy.stats.ttest_ind(ev, base_eval).pvalue if len(out) > 1 else float("nan")
        mean = lambda stat, part="all": float(np.mean([out[seed][key][part][stat] for seed in out]))  # noqa: E731
        sd = float(ev.std(ddof=1)) if len(out) > 1 else 0.0
        rows.append({"setting": key, "eval": float(ev.mean()), "eval_sd": sd,
                     "p_vs_base": float(p), "f_terminal_first_half": mean("f_terminal", "first_half"),
                     "f_terminal_second_half": mean("f_terminal", "second_half"), "abs_f_other": mean("abs_f_other"),
                     "abs_q": mean("abs_q"), "abs_r": mean("abs_r")})
    record = {"env": "gym" if args.gym else "pts_torchrl", "seeds": list(out), "base_eval": float(base_eval.mean()),
              "base_eval_sd": float(base_eval.std(ddof=1)) if len(out) > 1 else 0.0, "rows": rows, "per_seed": out,
              "seconds": round(seconds, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
