"""What a run leaves behind, written into its run folder: ``summary.json``, the time series, ``config.yaml`` and
PNG plots.

Errors are actual minus desired (``q - q_ref``), reported in degrees; the time series
(``timeseries.csv``, or ``timeseries.parquet`` with ``output.format: parquet``) is SI (s, rad,
rad/s, N m) with one column per joint named ``signal[i]`` (1-based), one row per control sample
or per ``output.record_rate_hz``. The summary and the plots use every control sample.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from tarek.errors import StorageError
from tarek.outputs.summary import Summary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment
from tarek.outputs.metrics import parameter_error, summarize
from tarek.outputs.plots import write_plots
from tarek.outputs.timeseries import TIMESERIES, record_every, write_timeseries

__all__ = ["write_outputs"]


def write_outputs(
    result: SimulationResult,
    experiment: Experiment,
    folder: Path,
    plots: bool = True,
    named: Path | None = None,
    summary: Summary | None = None,
) -> Summary:
    """Write summary.json, the time series, config.yaml (the resolved config) and plots into ``folder``
    (a StorageError if the folder cannot be written, e.g. on a full disk; it names ``named``, the
    run's folder, when ``folder`` is the temporary one it is written into); ``summary``: the run's,
    when the caller has it (else it is computed)."""
    try:
        return _write_outputs(result, experiment, folder, plots, summary)
    except OSError as exc:
        raise StorageError.of(f"writing the outputs into {named or folder}", exc) from None


def _write_outputs(
    result: SimulationResult, experiment: Experiment, folder: Path, plots: bool, summary: Summary | None
) -> Summary:
    folder.mkdir(parents=True, exist_ok=True)
    summary = summarize(result, experiment) if summary is None else summary
    (folder / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    for stale in TIMESERIES.values():  # a rerun in another format leaves one time series
        (folder / stale).unlink(missing_ok=True)
    c = experiment.config
    if c is None:  # made from objects: every sample as CSV, and no config to write back
        write_timeseries(result, folder)
    else:
        write_timeseries(result, folder, c.output.format, record_every(c))
        (folder / "config.yaml").write_text(yaml.safe_dump(c.model_dump(mode="json"), sort_keys=False))
    if plots and result.steps > 1:
        error = parameter_error(result, experiment) if experiment.pipeline.estimator is not None else None
        filtered = summary.estimator
        write_plots(
            result,
            folder,
            experiment.name,
            None if filtered is None else filtered.theta_true,
            None if filtered is None else filtered.theta_names,
            error,
            None if filtered is None else filtered.theta_units,
        )
    return summary
