"""Ctrl-C and SIGTERM held until a step boundary, so an interrupted run saves where it stopped."""
from __future__ import annotations

import os
import signal
import threading

HELD = (signal.SIGINT, signal.SIGTERM)


class DeferredStop:
    """Within the ``with`` block, SIGINT and SIGTERM are recorded instead of acted on.

    The loop inside looks at :attr:`requested` at its step boundaries, saves its state, and calls
    :meth:`stop`, which acts as the signal would have outside the block: the handler installed before
    (the command line's raises ``KeyboardInterrupt``), Python's ``KeyboardInterrupt`` for SIGINT, the
    default action (the process ends) for SIGTERM. A request the loop has not acted on when the block
    ends is acted on then. A second signal acts at once, for a user who will not wait for the save. A
    signal that was ignored stays ignored. Outside the main thread (where Python cannot set handlers)
    the block holds nothing.

    Example:
        >>> with DeferredStop() as stop:
        ...     stop.requested
        False
    """

    def __enter__(self) -> "DeferredStop":
        self.signum: int | None = None
        self._previous: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for signum in HELD:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._hold)
        return self

    def __exit__(self, *exc_info) -> None:
        self._restore()
        if self.signum is not None and exc_info[0] is None:
            self.stop()

    @property
    def requested(self) -> bool:
        """A stop was asked for and not yet acted on."""
        return self.signum is not None

    def stop(self) -> None:
        """Act on the held signal now (normally: raise ``KeyboardInterrupt``)."""
        signum, self.signum = self.signum, None
        previous = dict(self._previous)
        self._restore()
        if signum is not None:
            self._act(signum, previous.get(signum))

    def _hold(self, signum: int, frame: object) -> None:
        if self.signum is not None:  # the second one
            self.stop()
            return
        self.signum = signum

    def _restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        self._previous = {}

    @staticmethod
    def _act(signum: int, handler: object) -> None:
        if callable(handler):
            handler(signum, None)
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt
        else:
            os.kill(os.getpid(), signum)  # the default action, its handler restored
