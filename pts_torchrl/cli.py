"""The ``pts-torchrl`` command: run, reproduce, resume and report experiments.

    pts-torchrl run CONFIG [--profile quick|paper] [--set key=value ...] [--out DIR] [--force] [--quiet]
    pts-torchrl reproduce {mountain-car,cart-pole,mario,all} [--profile ...] [--out DIR] [--force] [--quiet]
    pts-torchrl resume DIR [--quiet]
    pts-torchrl sweep CONFIG --grid key=[v1,v2,...] ... [--profile ...] [--set ...] [--out DIR] [--force]
    pts-torchrl report DIR
    pts-torchrl record CONFIG (--policy FILE [--trial N] | --scripted) --episodes N --out FILE.npz
    pts-torchrl play CONFIG --episodes N --out FILE.npz

Every error a user can cause (config, files, results, memory) is one line and exit status 2
(``--debug`` adds the traceback); SIGINT and SIGTERM stop with the ``resume`` command to continue.
A results directory is locked while a verb uses it; ``--force`` replaces only a results directory
of this tool, once the new run has saved its first checkpoint (see docs/results.md).
``run``, ``reproduce``, ``resume`` and ``sweep`` take ``--executor local|ray [--address ADDR]
[--trials-per-task N]`` (docs/cluster.md).
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
import traceback
from pathlib import Path

from pts_torchrl.executors import EXECUTORS

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
FAMILY_CONFIGS = {"mountain-car": "mountain_car.yaml", "cart-pole": "cart_pole.yaml", "mario": "mario.yaml"}


class UserError(Exception):
    """A mistake the user can fix; printed as one line, exit status 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pts-torchrl", description="Policy Transfer using Reward Shaping "
                                     "(Brys et al. 2015): run and reproduce the paper's experiments.")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show the traceback of an error")
    verbs = parser.add_subparsers(dest="verb", required=True)
    run = verbs.add_parser("run", parents=[common], help="run one experiment config")
    run.add_argument("config", help="a YAML file (see configs/ and docs/configs.md)")
    reproduce = verbs.add_parser("reproduce", parents=[common], help="run a paper experiment family and write its report")
    reproduce.add_argument("family", choices=[*FAMILY_CONFIGS, "all"])
    sweep = verbs.add_parser("sweep", parents=[common], help="run a config over a grid of values; one results directory per point")
    sweep.add_argument("config", help="a YAML file (see configs/ and docs/configs.md)")
    sweep.add_argument("--grid", action="append", required=True, metavar="KEY=[V1,V2,...]",
                       help="config values to sweep (repeat for a product), e.g. --grid transfer.pts.beta=[0.1,0.5]")
    for sub in (run, reproduce, sweep):
        sub.add_argument("--profile", default=None, help="a profile of the config (quick, the default, or paper)")
        sub.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                         help="override a config value, e.g. --set trials=5 --set target.episodes=50")
        sub.add_argument("--out", default=None, help="results directory (default results/<experiment>-<profile>; "
                         "a sweep's results/sweep-<experiment>-<profile>)")
        sub.add_argument("--force", action="store_true", help="replace an existing results directory of this tool "
                         "(once the new run has saved its first checkpoint)")
        sub.add_argument("--quiet", action="store_true", help="no progress bar")
    resume = verbs.add_parser("resume", parents=[common], help="finish an interrupted run from its checkpoints")
    resume.add_argument("dir")
    resume.add_argument("--quiet", action="store_true")
    for sub in (run, reproduce, resume, sweep):
        sub.add_argument("--executor", choices=EXECUTORS, default="local",
                         help="local (in-process, the default) or ray (Ray tasks; needs the ray extra)")
        sub.add_argument("--address", default=None, help="join this Ray cluster (default RAY_ADDRESS, else a local Ray)")
        sub.add_argument("--trials-per-task", type=int, default=None, metavar="N",
                         help="split each run's trials into tasks of N trials (default: one task per run)")
    report = verbs.add_parser("report", parents=[common],
                              help="(re)write stats.csv, the figures and REPORT.md of a results directory")
    report.add_argument("dir")
    record = verbs.add_parser("record", parents=[common], help="write a policy's demonstrations of the source task")
    play = verbs.add_parser("play", parents=[common], help="play the source task in the terminal, recording it")
    for sub in (record, play):
        sub.add_argument("config", help="a YAML file: its source task is the one demonstrated")
        sub.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
        sub.add_argument("--episodes", type=int, default=1)
        sub.add_argument("--seed", type=int, default=0)
        sub.add_argument("--out", required=True, help="the demonstrations file (.npz; docs/several_sources.md)")
    what = record.add_mutually_exclusive_group(required=True)
    what.add_argument("--policy", help="a saved source policy (policies/source-K.pt of a results directory)")
    what.add_argument("--scripted", action="store_true", help="the env's scripted policy (pts_torchrl.play.SCRIPTED)")
    record.add_argument("--trial", type=int, default=0, help="which trial's policy of --policy")
    return parser


class _Progress:
    """A tqdm bar over episodes with agent-steps/s; silent when quiet."""

    def __init__(self, total: int, done: int, quiet: bool, label: str) -> None:
        self.bar = None
        if not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="ep", desc=label, dynamic_ncols=True)
        self.steps, self.start, self.run_name = 0, time.monotonic(), None

    def __call__(self, run_name: str, episodes: int, agent_steps: int) -> None:
        self.steps += agent_steps
        if self.bar is not None:
            rate = self.steps / max(time.monotonic() - self.start, 1e-9)
            self.bar.set_postfix_str(f"{run_name}, {rate:,.0f} agent-steps/s", refresh=run_name != self.run_name)
            self.bar.update(episodes)
        self.run_name = run_name

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _execute(experiment, args, fresh: bool) -> Path:
    from pts_torchrl.analysis.report import write_report

    if fresh:
        experiment.write_header()
    else:
        experiment.check_files()  # a damaged or foreign file is refused before any run is computed
    progress = _Progress(experiment.total_episodes, experiment.finished_episodes(), args.quiet, experiment.cfg.experiment)
    experiment.progress = progress
    try:
        _executor(args).run([experiment])
    finally:
        progress.close()
    return write_report(experiment.out_dir)


class _Where:
    """The results directory being written, for the interruption message."""

    out: Path | None = None
    fresh = None  # the FreshResults of a new run, until it has swapped its directory in
    again: str | None = None  # how to continue, where it is not `resume`


def _run_config(path: Path, args, where: _Where) -> Path:
    from pts_torchrl.config import load_config
    from pts_torchrl.experiments.experiment import Experiment
    from pts_torchrl.trainers.results_dir import FreshResults

    cfg = load_config(path, args.profile, args.overrides)
    out = Path(args.out) if args.out else Path("results") / f"{cfg.experiment}-{cfg.profile or 'base'}"
    experiment = Experiment(cfg, out)  # checks the memory estimate before anything is written
    _executor(args)  # joins Ray (or says why not) before anything is written
    where.out = out
    with FreshResults(out, args.force) as fresh:
        where.fresh = fresh
        experiment.out_dir = fresh.path
        experiment.after_save = lambda: setattr(experiment, "out_dir", fresh.saved())
        report = _execute(experiment, args, fresh=True)
    where.fresh = None
    print(f"{cfg.experiment}: results in {out}, report {report}")
    return out


def _resume(out: Path, args, where: _Where) -> None:
    from pts_torchrl.config import config_to_dict, load_config
    from pts_torchrl.experiments.experiment import Experiment
    from pts_torchrl.trainers.results_dir import DirectoryLock, read_manifest, verify_config

    read_manifest(out)
    where.out = out
    with DirectoryLock(out):
        cfg = load_config(out / "config.yaml")
        verify_config(out, config_to_dict(cfg))
        experiment = Experiment(cfg, out)
        _executor(args)
        report = _execute(experiment, args, fresh=False)
    print(f"resumed {out}, report {report}")


def _report(out: Path, where: _Where) -> None:
    from pts_torchrl.analysis.report import write_report
    from pts_torchrl.config import config_to_dict, load_config
    from pts_torchrl.trainers.results_dir import DirectoryLock, verify_config, verify_episodes

    if not (out / "episodes.csv").exists():
        raise UserError(f"{out} has no episodes.csv; finish the run first (`pts-torchrl resume {out}`)")
    with DirectoryLock(out):
        verify_config(out, config_to_dict(load_config(out / "config.yaml")))  # the files the run wrote, no others
        verify_episodes(out)
        where.out, where.again = out, f"`pts-torchrl report {out}` writes stats.csv, the figures and REPORT.md again"
        print(f"report {write_report(out)}")


def _demonstrate(args) -> None:
    from pts_torchrl import play
    from pts_torchrl.config import load_config
    from pts_torchrl.modules.demonstrations import save_demonstrations

    if args.episodes < 1:
        raise UserError(f"--episodes must be at least 1, got {args.episodes}")
    task = load_config(Path(args.config), None, args.overrides).source
    if args.verb == "play":
        demos = play.play(task, args.episodes, args.seed)
    else:
        if args.scripted and task.env.name not in play.SCRIPTED:
            raise UserError(f"no scripted policy for {task.env.name!r} (scripted: {', '.join(play.SCRIPTED)})")
        policy = play.SCRIPTED[task.env.name] if args.scripted else play.source_policy(args.policy, args.trial, args.seed)
        demos = play.record(task, policy, args.episodes, args.seed)
    save_demonstrations(args.out, demos)
    print(f"{len(demos.actions)} (state, action) pairs of {len(demos.returns)} episodes (returns "
          f"{', '.join(f'{r:g}' for r in demos.returns)}) in {args.out}")


def _dispatch(args, where: _Where) -> None:
    if args.verb in ("record", "play"):
        return _demonstrate(args)
    if args.verb != "report":
        _check_executor(args)
    if args.verb == "run":
        _run_config(Path(args.config), args, where)
    elif args.verb == "reproduce":
        families = list(FAMILY_CONFIGS) if args.family == "all" else [args.family]
        base_out = args.out
        for family in families:
            if base_out and len(families) > 1:
                args.out = str(Path(base_out) / family)
            _run_config(CONFIG_DIR / FAMILY_CONFIGS[family], args, where)
    elif args.verb == "resume":
        _resume(Path(args.dir), args, where)
    elif args.verb == "sweep":
        _sweep(args, where)
    else:
        _report(Path(args.dir), where)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as SIGINT (Ctrl-C) is."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated()


def _interrupted(where: _Where, error: KeyboardInterrupt) -> int:
    name = "terminated (SIGTERM)" if isinstance(error, _Terminated) else "interrupted"
    if where.out is None:
        hint = "nothing was written"
    elif where.again is not None:
        hint = where.again
    elif where.fresh is not None and not where.fresh.swapped:
        hint = f"stopped before the first checkpoint: {where.out} is as it was; run the command again to start over"
    else:
        hint = f"`pts-torchrl resume {where.out}` continues from the last checkpoint"
    print(f"pts-torchrl: {name}; {hint}", file=sys.stderr)
    return 143 if isinstance(error, _Terminated) else 130


def _user_caused(error: BaseException) -> bool:
    """Errors of input, files, memory: one line, exit 2 (a ValueError covers the config, results, artifact,
    checkpoint and UTF-8 errors)."""
    return (isinstance(error, (UserError, ValueError, OSError, MemoryError))
            or (isinstance(error, RuntimeError) and "alloc" in str(error).lower()))


def _sweep(args, where: _Where) -> None:
    from pts_torchrl.config import load_config
    from pts_torchrl.executors import sweep
    from pts_torchrl.trainers.results_dir import DirectoryLock

    config, grid = Path(args.config), sweep.parse_grid(args.grid)
    base = load_config(config, args.profile, args.overrides)
    out = Path(args.out) if args.out else Path("results") / f"sweep-{base.experiment}-{base.profile or 'base'}"
    points = sweep.plan_points(config, grid, args.profile, args.overrides, out)
    sweep.check_points(points)  # memory and devices: before --force deletes anything
    _executor(args)
    where.out, where.again = out, "run the same sweep command again: it finishes only what is missing"
    with DirectoryLock(out), sweep.PointLocks() as locks:
        if args.force:
            sweep.clear_sweep_dir(out, locks)
        experiments = sweep.prepare(points, locks)
        progress = _Progress(sum(e.total_episodes for e in experiments),
                             sum(e.finished_episodes() for e in experiments), args.quiet, f"sweep {base.experiment}")
        for experiment in experiments:
            experiment.progress = progress
        try:
            summary = sweep.run_sweep(points, grid, out, _executor(args))
        finally:
            progress.close()
    print(f"sweep of {len(points)} points: results in {out}, summary {summary}")


def _check_executor(args) -> None:
    from pts_torchrl.experiments.blocks import check_trials_per_task

    check_trials_per_task(args.trials_per_task)
    if args.address is not None and args.executor != "ray":
        raise UserError("--address joins a Ray cluster; pass it with --executor ray")
    if args.executor == "ray":
        from pts_torchrl.executors.ray_executor import ray_module

        try:
            ray_module()
        except ImportError as error:
            raise UserError(str(error)) from error


def _executor(args):
    """The executor of the command line, made on first use (a Ray executor starts or joins Ray)."""
    from pts_torchrl.executors import make_executor

    if getattr(args, "executor_", None) is None:
        args.executor_ = make_executor(args.executor, address=args.address, trials_per_task=args.trials_per_task)
    return args.executor_


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    where = _Where()
    in_main_thread = threading.current_thread() is threading.main_thread()  # signal handlers only there
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        _dispatch(args, where)
    except KeyboardInterrupt as error:
        if args.debug:
            traceback.print_exc()
        return _interrupted(where, error)
    except Exception as error:
        if args.debug:
            traceback.print_exc()
        text = " ".join(f"{error}".split())[:2000] or type(error).__name__
        if _user_caused(error):
            print(f"pts-torchrl: error: {text}", file=sys.stderr)
            return 2
        print(f"pts-torchrl: internal error ({type(error).__name__}: {text}); `--debug` shows the traceback",
              file=sys.stderr)
        return 1
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
        if getattr(args, "executor_", None) is not None:
            args.executor_.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
