"""The source -> target protocol of one experiment family, resumable at any moment (SPEC section 4).

A plan of runs: the source task relearned for each transfer length (runs of the same seed, so the
25-episode source of a trial is the first 25 episodes of its 100-episode source), then every
(source length, method) on the target task with the source policy of that length. Each finished run
is written to ``runs/`` (and a source run's policy, an artifact, to ``policies/``); a run in progress is checkpointed to ``checkpoint/`` every
``checkpoint_every_s`` seconds, at a step boundary, atomically. ``episodes.csv`` is assembled from
``runs/`` in plan order, so an interrupted and resumed experiment writes the same file as an
uninterrupted one.
"""
from __future__ import annotations

import hashlib
import json
import math
import platform
import re
import zlib
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from pts_torchrl._atomic import make_dirs, write_atomic
from pts_torchrl.analysis.results import curve_rows, write_episodes
from pts_torchrl.config import ConfigError, ExperimentConfig, check_memory, config_to_dict, dump_config
from pts_torchrl.modules.artifact import load_source_policy, save_source_policy
from pts_torchrl.experiments.blocks import Block, BlockResult, block_setup, drive
from pts_torchrl.trainers.checkpoint import load_checkpoint, save_atomic
from pts_torchrl.trainers.deferred_stop import DeferredStop
from pts_torchrl.experiments.factories import make_source_policy
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.trainers.results_dir import MANIFEST, ResultsDirError, record_episodes, write_manifest
from pts_torchrl.experiments.run_setup import RunSetup, RunSpec, SourceInputs
from pts_torchrl.experiments.several_sources import source_inputs, task_lengths


def derived_seed(seed: int, label: str) -> int:
    """A stable per-run seed from the experiment seed and the run's label."""
    return (seed * 1_000_003 + zlib.crc32(label.encode())) % 2**31


_BLOCK_NAME = re.compile(r"^(.+)\.trials-(\d+)-(\d+)$")


def config_digest(cfg: ExperimentConfig) -> str:
    """SHA-256 of the resolved config's values: what every run file of its results directory is tied to."""
    return hashlib.sha256(json.dumps(config_to_dict(cfg), sort_keys=True).encode()).hexdigest()


def all_finite(t: torch.Tensor) -> bool:
    """Whether every entry of ``t`` is finite, from one float64 sum (no mask the size of a 750 MB table): a NaN or an
    infinity makes the sum non-finite; a finite table whose sum overflows (entries near 1e308) counts as not finite."""
    return math.isfinite(float(t.sum(dtype=torch.float64)))


def plan_runs(cfg: ExperimentConfig) -> list[RunSpec]:
    """Every run of the experiment, in order: source runs (shortest first), then target runs."""
    source_seed = derived_seed(cfg.seed, "source")
    lengths = sorted(policy_lengths(cfg) | {cfg.source.episodes})
    plan = [RunSpec("source", 0, "base", source_seed, k) for k in lengths]
    for k in cfg.transfer.source_episodes:
        for method in cfg.transfer.methods:
            plan.append(RunSpec("target", k, method, derived_seed(cfg.seed, f"target-{k}-{method}"), cfg.target.episodes))
    return plan


def policy_lengths(cfg: ExperimentConfig) -> set[int]:
    """The source-run lengths whose policies target runs read: ``transfer.source_episodes`` (and the lengths of
    ``task`` entries of ``transfer.sources``)."""
    fixed = {entry.episodes for entry in cfg.transfer.sources if entry.kind == "task" and entry.episodes}
    return set(cfg.transfer.source_episodes) | fixed


def versions() -> dict[str, str]:
    """Versions of Python and the libraries that produced a result."""
    import numba
    import tensordict
    import torch
    import torchrl

    import pts_torchrl

    return {"python": platform.python_version(), "platform": platform.platform(), "torch": torch.__version__,
            "torchrl": torchrl.__version__, "tensordict": tensordict.__version__, "numpy": np.__version__,
            "numba": numba.__version__, "pts_torchrl": pts_torchrl.__version__}


class Experiment:
    """Runs (or resumes) one experiment into a results directory.

    Args:
        cfg: the resolved config. out_dir: the results directory (created; ``config.yaml`` inside).
        progress: ``progress(run_name, episodes_done_delta, agent_steps_delta)``, called often.
        after_save: called after every checkpoint or run file is written (``--force`` swaps its
            directory in then and may set ``out_dir``).

    Raises:
        ConfigError: no CUDA device for a ``cuda`` config, or the run would not fit in memory.
    """

    def __init__(self, cfg: ExperimentConfig, out_dir: str | Path,
                 progress: Callable[[str, int, int], None] | None = None,
                 after_save: Callable[[], None] | None = None) -> None:
        device = cfg.engine.device
        if device.startswith("cuda") and not torch.cuda.is_available():
            raise ConfigError(f"engine.device is {device!r}, but torch finds no CUDA device on this machine; "
                              "run with --set engine.device=cpu")
        check_memory(cfg)
        self.cfg, self.out_dir, self.progress, self.after_save = cfg, Path(out_dir), progress, after_save
        self.plan = plan_runs(cfg)
        self.digest = config_digest(cfg)
        self._last_policy = None

    @property
    def total_episodes(self) -> int:
        return sum(spec.episodes for spec in self.plan) * self.cfg.trials

    def write_header(self) -> None:
        """``config.yaml``, ``manifest.json`` (its hash), ``versions.json`` and ``runs.json`` (every run's seed)."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        dump_config(self.cfg, self.out_dir / "config.yaml")
        write_manifest(self.out_dir, config_to_dict(self.cfg))
        write_atomic(self.out_dir / "versions.json", json.dumps(versions(), indent=2) + "\n")
        runs = [{"name": s.name, "phase": s.phase, "source_episodes": s.source_episodes, "method": s.method,
                 "seed": s.seed, "episodes": s.episodes} for s in self.plan]
        write_atomic(self.out_dir / "runs.json", json.dumps(runs, indent=2) + "\n")

    def result_path(self, spec: RunSpec) -> Path:
        return self.out_dir / "runs" / f"{spec.name}.pt"

    def checkpoint_path(self, spec: RunSpec) -> Path:
        return self.out_dir / "checkpoint" / f"{spec.name}.pt"

    def policy_path(self, source_episodes: int) -> Path:
        """The transferred policy after ``source_episodes`` source episodes, one greedy Q per trial."""
        return self.out_dir / "policies" / f"source-{source_episodes}.pt"

    def block_path(self, block: Block) -> Path:
        """A finished block of a run's trials (an executor's task), until the whole run is assembled."""
        return self.out_dir / "runs" / "blocks" / f"{block.name}.pt"

    def tag(self, path: Path) -> str:
        """What a run, block or checkpoint file is tied to: this config and the file's place in the directory."""
        return f"{self.digest}:{path.parent.name}/{path.name}"

    def _block_files(self) -> list[tuple[Path, str, int]]:
        """``runs/blocks/``'s files as (path, run name, trials); a stray file is a :class:`ResultsDirError`."""
        blocks, found = self.out_dir / "runs" / "blocks", []
        names = {spec.name for spec in self.plan}
        for path in sorted(blocks.iterdir()) if blocks.is_dir() else ():
            match = _BLOCK_NAME.match(path.stem) if path.suffix == ".pt" else None
            if match is None or match.group(1) not in names or int(match.group(2)) > int(match.group(3)):
                if path.name.startswith(".") and ".tmp-" in path.name:
                    continue  # a temporary of a killed write
                raise ResultsDirError(f"{path} is not a block file of this run (NAME.trials-FIRST-LAST.pt of a "
                                      "planned run); move it out of runs/blocks/")
            found.append((path, match.group(1), int(match.group(3)) - int(match.group(2)) + 1))
        return found

    def finished_episodes(self) -> int:
        """Episodes of the runs, and blocks of runs, already finished (for a resumed progress bar)."""
        done = sum(spec.episodes * self.cfg.trials for spec in self.plan if self.result_path(spec).exists())
        episodes = {spec.name: spec.episodes for spec in self.plan}
        return done + sum(episodes[name] * trials for _, name, trials in self._block_files())

    def check_files(self) -> None:
        """Read every run, block and checkpoint file already there (checksum, and tied to this config), and check
        each finished transferring source run's policy is there: a damaged or foreign file is refused before any
        run is computed, not after."""
        for spec in self.plan:
            for path in (self.result_path(spec), self.checkpoint_path(spec)):
                if path.exists():
                    load_checkpoint(path, self.tag(path))
            if (spec.phase == "source" and spec.episodes in policy_lengths(self.cfg)
                    and self.result_path(spec).exists()):
                self._policy(spec.episodes)
        for path, _, _ in self._block_files():
            load_checkpoint(path, self.tag(path))

    def _policy(self, source_episodes: int):
        """The checked policy artifact of a source length; the last one read is kept while its file is unchanged
        (the plan's four target runs of a length read the same file, up to 750 MB for Cart Pole at 100 trials)."""
        path = self.policy_path(source_episodes)
        if not path.exists():
            run = self.out_dir / "runs" / f"source-{source_episodes}.pt"
            raise ResultsDirError(f"{path} is missing: delete {run} and run `pts-torchrl resume {self.out_dir}` to "
                                  "compute that source run and its policy again")
        stat = path.stat()
        key = (path, stat.st_mtime_ns, stat.st_size)
        if self._last_policy is not None and self._last_policy[0] == key:
            return self._last_policy[1]
        self._last_policy = None  # not two tables in memory at once
        policy, metadata = load_source_policy(path, expected_env=self.cfg.source.env.name)
        if metadata.get("extra", {}).get("config", self.digest) != self.digest:
            raise ResultsDirError(f"{path} is the policy of another run (another config or seed: copied in?); delete "
                                  f"it and runs/source-{source_episodes}.pt to compute it again")
        self._last_policy = (key, policy)
        return policy

    def run(self) -> Path:
        """Run every unfinished run, then write ``episodes.csv``; returns its path."""
        for spec in self.plan:
            if not self.result_path(spec).exists():
                self.run_one(spec)
        return self.write_episodes()

    def source_weights(self, spec: RunSpec) -> torch.Tensor | SourceInputs | None:
        """A target run's per-trial source Q weights, from its policy artifact (the source run must be done), or its
        several sources (``transfer.sources``)."""
        if spec.phase == "source":
            return None
        if self.cfg.transfer.sources:
            return source_inputs(self.cfg, spec.source_episodes, lambda k: self._policy(k).q.weight)
        return self._policy(spec.source_episodes).q.weight

    def sources_ready(self, spec: RunSpec) -> bool:
        """Whether every source policy a run reads has been written (a source run: always)."""
        if spec.phase == "source":
            return True
        sources = self.cfg.transfer.sources
        lengths = task_lengths(sources, spec.source_episodes) if sources else {spec.source_episodes}
        return all(self.policy_path(k).exists() for k in lengths)

    def setup(self, spec: RunSpec) -> RunSetup:
        """What a run of all the trials needs; a target run loads its source policy artifact."""
        return block_setup(self.cfg, Block(spec, 0, self.cfg.trials), self.source_weights(spec))

    def run_one(self, spec: RunSpec) -> None:
        """Run (or resume from its checkpoint) one run of the plan and write its results."""
        run = make_run(self.setup(spec))
        if self.checkpoint_path(spec).exists():
            run.load_state_dict(load_checkpoint(self.checkpoint_path(spec), self.tag(self.checkpoint_path(spec))))
        with DeferredStop() as stop:  # Ctrl-C or SIGTERM: a checkpoint at the next step boundary, then the stop
            drive(run, spec.name, self.progress, lambda state: self._save(state, self.checkpoint_path(spec)),
                  self.cfg.checkpoint_every_s, stop)
            steps, returns, weights = run.results()
            self.save_run(spec, BlockResult(torch.from_numpy(steps), torch.from_numpy(returns), weights))
            self.checkpoint_path(spec).unlink(missing_ok=True)

    def save_run(self, spec: RunSpec, result: BlockResult) -> None:
        """Write a finished run to ``runs/`` (and a source run's policy to ``policies/``); a run whose weights or
        returns are not finite (diverged) is refused, not saved."""
        if not all(all_finite(t) for t in (result.returns, result.weights) if t is not None):
            steps = f"{spec.phase}.learner.alpha"
            steps = f"transfer.pts.beta or {steps}" if "pts" in spec.method else steps
            raise ConfigError(f"run {spec.name} diverged (NaN or infinite Q weights or returns): lower {steps}")
        if spec.phase == "source" and spec.episodes in policy_lengths(self.cfg):
            make_dirs(self.policy_path(spec.episodes).parent, self.out_dir)
            policy = make_source_policy(self.cfg.source.features, result.weights)
            save_source_policy(self.policy_path(spec.episodes), policy, source_env=self.cfg.source.env.name,
                               episodes=spec.episodes, seed=spec.seed,
                               extra={"experiment": self.cfg.experiment, "config": self.digest})
        self._save({"steps": result.steps, "returns": result.returns}, self.result_path(spec))

    def save_block(self, block: Block, result: BlockResult) -> None:
        """Write a finished block of a run's trials to ``runs/blocks/``."""
        self._save(result.state(), self.block_path(block))

    def _save(self, obj: dict, path: Path) -> None:
        save_atomic(obj, path, self.out_dir, self.tag(path))
        if self.after_save is not None:
            self.after_save()

    def write_episodes(self) -> Path:
        """Assemble ``episodes.csv`` from the finished runs, in plan order."""
        rows = []
        for spec in self.plan:
            if spec.phase == "source" and spec.episodes != self.cfg.source.episodes:
                continue
            result = load_checkpoint(self.result_path(spec), self.tag(self.result_path(spec)))
            rows.extend(curve_rows(self.cfg.experiment, spec.phase, spec.source_episodes, spec.method,
                                   result["steps"].numpy(), result["returns"].numpy()))
        path = self.out_dir / "episodes.csv"
        write_episodes(path, rows)
        if (self.out_dir / MANIFEST).exists():
            record_episodes(self.out_dir)
        return path
