"""A run of an experiment with its summary: what ``tarek run`` computes, as one object.

``tarek.run(experiment)`` runs it (:meth:`~tarek.simulation.experiment.Experiment.run`) and
summarizes the result (:func:`~tarek.outputs.metrics.summarize`); ``tarek.cosimulate`` gives the
same object for a co-simulation of the FMUs. ``Run.write(folder)`` writes what ``tarek run``
writes (summary.json, the time series, config.yaml and plots).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from tarek.deprecation import deprecated
from tarek.outputs.metrics import summarize
from tarek.outputs.results import write_outputs
from tarek.outputs.summary import Summary
from tarek.simulation.experiment import Experiment
from tarek.simulation.result import SimulationResult

__all__ = ["Run", "run"]


@dataclass(frozen=True)
class Run:
    """An experiment, the result of running it and the result's summary (``summary.to_dict()``
    is what summary.json holds)."""

    experiment: Experiment
    result: SimulationResult
    summary: Summary

    @classmethod
    def of(cls, experiment: Experiment, result: SimulationResult) -> Run:
        """The run of ``experiment`` that gave ``result``, summarized."""
        return cls(experiment, result, summarize(result, experiment))

    def write(self, folder: str | Path, plots: bool = True) -> Path:
        """Write summary.json, the time series, config.yaml and the plots into ``folder``; returns it."""
        path = Path(folder)
        write_outputs(self.result, self.experiment, path, plots, summary=self.summary)
        return path

    def __iter__(self) -> Iterator:
        """``result, experiment = cosimulate(...)``, the old spelling (deprecated)."""
        deprecated("unpacking cosimulate(...) as (result, experiment)", "its Run: .result, .experiment, .summary")
        return iter((self.result, self.experiment))


def run(experiment: Experiment, progress: bool = False) -> Run:
    """Run ``experiment`` (``progress``: a progress bar) and summarize it."""
    return Run.of(experiment, experiment.run(progress))
