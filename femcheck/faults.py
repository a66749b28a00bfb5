"""What ends a run early, and how: an unusable report or baseline folder (found before
anything is solved: a usage error) and interrupts (SIGTERM raised as an exception, as
Ctrl-C already is).

An exception unwinds the harness: the isolated child being waited for is killed with its
process group (adapters.isolation) and temporary folders are removed on the way out,
where the default action of SIGTERM would end the harness and orphan them.
"""

from __future__ import annotations

import contextlib
import signal
import threading


class UnusableFolder(ValueError):
    """A report or baseline folder that cannot be used (the message names it and why)."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind  # "report" or "baseline"


class Interrupted(BaseException):
    """The harness got SIGTERM.

    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` that keeps
    the run going past one adapter's failure swallows it.
    """

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


@contextlib.contextmanager
def interrupts_raised():
    """SIGTERM raises Interrupted inside the block (the previous handler is restored)."""
    def raise_interrupted(signum, frame):
        raise Interrupted(signum)

    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return
    previous = signal.signal(signal.SIGTERM, raise_interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


__all__ = ["Interrupted", "UnusableFolder", "interrupts_raised"]
