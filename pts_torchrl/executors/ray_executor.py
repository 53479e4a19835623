"""The ``ray`` executor: blocks of runs as Ray tasks, on a local Ray or a cluster (``--address``).

A task is one block of a run's trials (:mod:`pts_torchrl.experiments.blocks`); target tasks start once
their source run is assembled and its policy written, and receive the source weights through Ray's
object store, so workers need no shared file system. The driver writes every finished block to
``runs/blocks/`` (a killed driver loses no finished task: ``resume`` re-uses them) and assembles each
run in trial order. A task whose worker dies is retried by Ray (``max_retries``); a block is a
deterministic function of its config, so a retry computes the same numbers.
"""
from __future__ import annotations

import logging
import os
import socket
import threading

from pts_torchrl.experiments.blocks import Block, BlockResult, run_block
from pts_torchrl.executors.schedule import Schedule
from pts_torchrl.experiments.experiment import Experiment

MAX_RETRIES = 3
CONNECT_TIMEOUT_S = 60.0
"""How long joining a Ray cluster may take before it is given up with a :class:`RayConnectError`."""


class RayConnectError(ConnectionError):
    """The Ray cluster at an address cannot be reached (or ``ray.init`` does not return in time)."""


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``[ray://]host:port`` address; ``None`` for ``auto``, ``local`` and the like."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    return (host.strip("[]"), int(port)) if sep and host and port.isdigit() else None


def _check_reachable(address: str, timeout: float) -> None:
    where = _host_port(address)
    if where is None:
        return
    try:
        socket.create_connection(where, timeout=timeout).close()
    except OSError as error:
        raise RayConnectError(f"cannot reach the Ray cluster at {address} ({error.strerror or error}); start it "
                              "with `ray start --head` or pass the address it prints as --address") from None


class _NotMainThreadNote(logging.Filter):
    """Drops Ray's note that it set no SIGTERM handler outside the main thread (this process keeps its own)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "SIGTERM handler is not set" not in record.getMessage()


def init_ray(ray, address: str | None, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """``ray.init``; joining ``address`` takes at most ``timeout`` seconds: an unreachable address is a
    :class:`RayConnectError`, not a hang (a TCP probe first, then ``ray.init`` in a daemon thread, so Ctrl-C and
    SIGTERM stop the wait at once and Ray does not replace this process's SIGTERM handler)."""
    if not address:
        ray.init(address=None, log_to_driver=False)  # a new local Ray
        return
    _check_reachable(address, timeout)
    outcome: list[BaseException | None] = []

    def connect() -> None:
        try:
            ray.init(address=address, log_to_driver=False)
            outcome.append(None)
        except BaseException as error:  # handed to the waiting thread
            outcome.append(error)

    thread = threading.Thread(target=connect, name="ray-init", daemon=True)
    worker_log = logging.getLogger("ray._private.worker")
    quiet = _NotMainThreadNote()
    worker_log.addFilter(quiet)
    try:
        thread.start()
        thread.join(timeout)
    finally:
        worker_log.removeFilter(quiet)
    if not outcome:
        raise RayConnectError(f"could not join Ray at {address or 'a new local Ray'} within {timeout:g} s; check "
                              "that the cluster is running and reachable (`ray status`), or use --executor local")
    if outcome[0] is not None:
        error = outcome[0]
        if isinstance(error, ConnectionError):
            raise RayConnectError(f"could not join Ray at {address}: {' '.join(str(error).split())[:300]}") from None
        raise error


def ray_module():
    """``ray``, or an ImportError that says how to install it."""
    try:
        import ray
    except ImportError as error:
        raise ImportError("--executor ray needs Ray: pip install 'pts-torchrl[ray]' (or pip install 'ray>=2.40')") from error
    return ray


def run_block_task(cfg, block: Block, source_weights) -> BlockResult:
    """A Ray task: one block, with as many threads as Ray gave it CPUs."""
    import numba
    import torch

    cpus = ray_module().get_runtime_context().get_assigned_resources().get("CPU", 1.0)
    threads = max(1, int(cpus))
    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    return run_block(cfg, block, source_weights)


class RayExecutor:
    """Runs experiments' blocks as Ray tasks; joins ``address`` (or ``RAY_ADDRESS``), else starts a local Ray.

    Args:
        address: a Ray cluster's address (``ray start --head`` prints it); ``None``: ``RAY_ADDRESS`` or a new local Ray.
        trials_per_task: trials per task (``None``: a whole run per task). cpus_per_task: Ray CPUs a task asks for.
    """

    def __init__(self, address: str | None = None, trials_per_task: int | None = None, cpus_per_task: float = 1.0) -> None:
        ray = ray_module()
        self.started = not ray.is_initialized()
        if self.started:
            init_ray(ray, address or os.environ.get("RAY_ADDRESS") or None)
        self.trials_per_task = trials_per_task
        self.remote = ray.remote(num_cpus=cpus_per_task, max_retries=MAX_RETRIES)(run_block_task)

    def run(self, experiments: list[Experiment]) -> None:
        """Finish every run of ``experiments`` (all of them at once) and write each one's ``episodes.csv``."""
        ray = ray_module()
        schedule, pending, weights = Schedule(experiments, self.trials_per_task), {}, {}

        def submit() -> None:
            for task in schedule.ready():
                key = (id(task.experiment), task.block.spec.name)
                if key not in weights:
                    weights[key] = None if task.source_weights is None else ray.put(task.source_weights)
                pending[self.remote.remote(task.experiment.cfg, task.block, weights[key])] = task

        try:
            submit()
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                task = pending.pop(ready[0])
                result = ray.get(ready[0])
                schedule.done(task, result)
                if task.experiment.progress is not None:
                    task.experiment.progress(task.block.spec.name, task.block.n * task.block.spec.episodes,
                                             result.agent_steps)
                submit()
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
        if not schedule.finished:
            raise RuntimeError("no run can start: a target run's source run is missing from the plan")
        for experiment in experiments:
            experiment.write_episodes()

    def close(self) -> None:
        """Shut down the local Ray this executor started (a joined cluster keeps running)."""
        if self.started:
            ray_module().shutdown()
