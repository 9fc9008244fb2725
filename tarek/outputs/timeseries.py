"""A run's time series on disk: ``timeseries.csv`` (shortest round-trip numbers) or
``timeseries.parquet``, SI units (s, rad, rad/s, N m), one column per joint named ``signal[i]``
(1-based), one row per control sample or per ``output.record_rate_hz``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tarek.simulation.result import SimulationResult

__all__ = ["TIMESERIES", "write_timeseries", "read_timeseries", "record_every"]


TIMESERIES = {"csv": "timeseries.csv", "parquet": "timeseries.parquet"}


#: rows of the CSV written per call into pyarrow
_SLICE = 65536


def write_timeseries(result: SimulationResult, folder: Path, format: str = "csv", every: int = 1) -> Path:
    """Every ``every``-th row of the run's time series as CSV (shortest round-trip numbers) or
    Parquet, by pyarrow's writers; returns the file."""
    table = result.table(every)
    path = folder / TIMESERIES[format]
    if format == "csv":
        import pyarrow.csv as pcsv

        # in slices of 65 536 rows (0.25 s each): Ctrl-C acts between two, not after the whole
        # file (1.8 s for 600 000 rows); the bytes are those of one write_csv call
        options = pcsv.WriteOptions(quoting_style="none", quoting_header="none", batch_size=_SLICE)
        with pcsv.CSVWriter(path, table.schema, write_options=options) as writer:
            for start in range(0, table.num_rows, _SLICE):
                writer.write_table(table.slice(start, _SLICE))
    else:
        import pyarrow.parquet as pq

        pq.write_table(table, path)
    return path


def read_timeseries(path: Path) -> dict[str, np.ndarray]:
    """Columns of a time series file (CSV or Parquet, by its suffix) by header name."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        return {name: column.to_numpy() for name, column in zip(table.column_names, table.columns, strict=True)}
    with open(path) as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(header)}


def record_every(config) -> int:
    """Control samples per row of the time series (``output.record_rate_hz``)."""
    rate = config.output.record_rate_hz
    return 1 if rate is None else max(1, int(round(config.control_rate_hz / rate)))
