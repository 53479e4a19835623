"""Ctrl-C and SIGTERM held until a step boundary, so an interrupted run saves where it stopped."""
from __future__ import annotations

import signal
import threading

HELD = (signal.SIGINT, signal.SIGTERM)


class DeferredStop:
    """Within the ``with`` block, SIGINT and SIGTERM are recorded instead of acted on.

    The loop inside looks at :attr:`requested` at its step boundaries, saves its state, and calls
    :meth:`stop`, which restores the handlers of before the block and raises the signal again, so it
    acts as it would have outside the block (the command line's handler and Python's SIGINT handler
    raise ``KeyboardInterrupt``; an unhandled SIGTERM ends the process). A request the loop has not
    acted on when the block ends is acted on then. A second signal acts at once, for a user who will
    not wait for the save. A signal that was ignored stays ignored. Outside the main thread (where
    Python cannot set handlers) the block holds nothing.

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
        self._restore()
        if signum is not None:
            signal.raise_signal(signum)

    def _hold(self, signum: int, frame: object) -> None:
        if self.signum is not None:  # the second one
            self.stop()
            return
        self.signum = signum

    def _restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        self._previous = {}
