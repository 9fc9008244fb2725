"""Ctrl-C as a request to stop a loop at its next check, not an exception wherever it lands.

:func:`interrupt_requested` replaces the SIGINT handler for the duration of a ``with`` block (in
the main thread, when ``enabled``) by one that only records the request: a loop checks it
between steps or between chunks of generated code and ends with what it computed, so no row
half-recorded by an exception between two statements is lost or counted twice.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["interrupt_requested"]


@contextmanager
def interrupt_requested(enabled: bool = True) -> Iterator[list[bool]]:
    """A one-item list that becomes ``[True]`` once Ctrl-C is pressed inside the block; without
    ``enabled`` (or outside the main thread, where Python cannot set handlers) Ctrl-C raises
    KeyboardInterrupt as usual and the list stays ``[False]``."""
    requested = [False]
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield requested
        return

    def record(signum, frame):
        requested[0] = True

    previous = signal.signal(signal.SIGINT, record)
    try:
        yield requested
    finally:
        signal.signal(signal.SIGINT, previous)
