"""What a closed-loop run gives: its time series at the control instants (SI units) and how it
ended (:class:`~tarek.blocks.status.RunStatus` and a message)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tarek.blocks.status import RunStatus

__all__ = ["SimulationResult"]


@dataclass
class SimulationResult:
    """Time series at the control instants (SI units) and how the run ended: ``run_status``
    (:class:`~tarek.blocks.layout.RunStatus`) and ``status``, its message (``ok`` or why it stopped)."""

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    v_ref: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    q_meas: np.ndarray
    v_meas: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = "ok"
    wall_time_s: float = 0.0
    backend: str = "compiled"
    build_time_s: float = 0.0
    run_status: RunStatus = RunStatus.OK
    #: what the plant engine reports of the run (a MuJoCo plant: how much it clipped, why it stopped)
    plant_warnings: list[str] = field(default_factory=list)

    @property
    def steps(self) -> int:
        return len(self.t)

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """The time series by column: ``time``, then one column per joint and signal named
        ``signal[i]`` (1-based: ``q_ref[1]``, ``q[1]``, ...; the columns of ``timeseries.csv``)."""
        signals = [
            ("q_ref", self.q_ref),
            ("q", self.q),
            ("v_ref", self.v_ref),
            ("v", self.v),
            ("tau", self.tau),
            ("q_meas", self.q_meas),
            ("v_meas", self.v_meas),
            *self.signals.items(),
        ]
        columns = [("time", self.t)]
        for name, values in signals:
            columns += [(f"{name}[{i + 1}]", values[:, i]) for i in range(values.shape[1])]  # all (steps, width)
        return columns

    def table(self, every: int = 1) -> Any:
        """Every ``every``-th row of the time series as a ``pyarrow.Table`` (:meth:`columns`;
        ``.to_pandas()`` makes a DataFrame)."""
        import pyarrow as pa

        return pa.table({name: np.ascontiguousarray(values[::every]) for name, values in self.columns()})
