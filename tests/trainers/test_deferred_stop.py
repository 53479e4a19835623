"""Ctrl-C and SIGTERM during a run: held to a step boundary, the state saved, then the stop acts as before."""
from __future__ import annotations

import signal

import pytest

from pts_torchrl.experiments.blocks import drive
from pts_torchrl.trainers.deferred_stop import DeferredStop


class Terminated(Exception):
    pass


@pytest.fixture
def sigterm_raises():
    def handler(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    yield handler
    signal.signal(signal.SIGTERM, previous)


def test_a_signal_is_held_until_stop_which_calls_the_handler_installed_before(sigterm_raises):
    with DeferredStop() as stop:
        signal.raise_signal(signal.SIGTERM)  # outside the block this would raise at once
        assert stop.requested
        with pytest.raises(Terminated):
            stop.stop()
        assert not stop.requested and signal.getsignal(signal.SIGTERM) is sigterm_raises
    assert signal.getsignal(signal.SIGTERM) is sigterm_raises


def test_ctrl_c_becomes_keyboard_interrupt_and_a_held_request_acts_when_the_block_ends():
    handler = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with DeferredStop() as stop:
            signal.raise_signal(signal.SIGINT)
            assert stop.requested
    assert signal.getsignal(signal.SIGINT) is handler


def test_a_second_signal_acts_at_once(sigterm_raises):
    with DeferredStop() as stop:
        signal.raise_signal(signal.SIGTERM)
        with pytest.raises(Terminated):
            signal.raise_signal(signal.SIGTERM)
        assert not stop.requested


def test_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with DeferredStop() as stop:
            signal.raise_signal(signal.SIGTERM)
            assert not stop.requested
    finally:
        signal.signal(signal.SIGTERM, previous)


class CountingRun:
    """A run of ``n`` advances whose state is the number of advances made; SIGTERM arrives inside advance 3."""

    def __init__(self, n: int, signal_at: int) -> None:
        self.n, self.signal_at, self.done, self.told_to_stop = n, signal_at, 0, []

    @property
    def finished(self) -> bool:
        return self.done == self.n

    @property
    def episodes_done(self) -> int:
        return self.done

    def advance(self, seconds: float, interrupted) -> int:
        if self.done + 1 == self.signal_at:
            signal.raise_signal(signal.SIGTERM)
        self.told_to_stop.append(interrupted is not None and interrupted())  # what a run asks between chunks
        self.done += 1  # the advance completes: the signal waits for the boundary
        return 10

    def state_dict(self) -> dict:
        return {"done": self.done}


def test_drive_saves_the_state_at_the_boundary_after_the_signal_then_stops(sigterm_raises):
    run, saved = CountingRun(10, signal_at=3), []
    with pytest.raises(Terminated):
        with DeferredStop() as stop:
            drive(run, "r", save=saved.append, every=3600.0, stop=stop)
    assert saved == [{"done": 3}] and run.done == 3
    assert run.told_to_stop == [False, False, True]  # the advance in which the signal came ends at its next chunk


def test_drive_names_the_run_to_the_progress_before_its_first_step():
    run, heard = CountingRun(2, signal_at=0), []
    drive(run, "r", lambda *call: heard.append((*call, run.done)))
    assert heard == [("r", 0, 0, 0), ("r", 1, 10, 1), ("r", 1, 10, 2)]


def test_a_signal_in_the_last_advance_lets_the_finished_run_be_written_first(sigterm_raises):
    run, saved, written = CountingRun(3, signal_at=3), [], []
    with pytest.raises(Terminated):
        with DeferredStop() as stop:
            drive(run, "r", save=saved.append, every=3600.0, stop=stop)
            written.append(run.done)  # what Experiment.run_one does next: write the run's results
    assert saved == [] and written == [3]
