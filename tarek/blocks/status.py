"""How a closed-loop run ends: one :class:`RunStatus`, written by the compiled loop's driver
(``driver.c``, which gets the codes as ``#define`` s in ``layout.h``) and by the Python loop, read
by the simulator, the summary and the sweeps."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["RunStatus", "DRIVER_STATUSES"]


class RunStatus(IntEnum):
    """How a closed-loop run ended (``driver.c`` writes it, :func:`tarek.simulation.simulate.simulate` reads it)."""

    OK = 0
    Q_NOT_FINITE = 1
    V_NOT_FINITE = 2
    TAU_NOT_FINITE = 3
    ERROR_LIMIT = 4
    #: stopped by Ctrl-C (an interruptible run, ``tarek run``): set in Python between chunks of the
    #: loop, never by ``driver.c``, so not among the codes emitted to C (:data:`DRIVER_STATUSES`)
    INTERRUPTED = 5

    @property
    def signal(self) -> str:
        """The signal that stopped the run: q, v, tau, or ``error`` (the tracking-error limit)."""
        return {1: "q", 2: "v", 3: "tau", 4: "error"}.get(int(self), "")


#: the statuses the compiled loop's driver writes
DRIVER_STATUSES = [status for status in RunStatus if status is not RunStatus.INTERRUPTED]
