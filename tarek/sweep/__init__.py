"""Parameter sweeps and Monte Carlo studies on Dask (``tarek sweep``): :mod:`.spec` (the YAML and
its runs), :mod:`.runner` (the client), :mod:`.tasks` (its tasks, run by run, and faults),
:mod:`.worker` (the tasks' side on the workers), :mod:`.table`
(``runs.parquet``) and :mod:`.report` (``sweep.json`` and plots)."""

from pathlib import Path

from tarek.sweep.spec import Sweep, load_sweep

__all__ = ["Sweep", "load_sweep", "sweep"]


def sweep(
    path,
    out=None,
    scheduler: str | None = None,
    workers: int | None = None,
    plots: bool = True,
    progress: bool = True,
    run_timeout: float | None = None,
) -> tuple[dict, Path]:
    """Load, run (or resume) and report a sweep; returns ``sweep.json``'s content and the folder.
    ``run_timeout``: every run's time limit in seconds (None: :func:`tarek.sweep.tasks.default_timeout`).

    The local cluster's workers are new processes that import the caller's main module: call this
    from a script under ``if __name__ == "__main__":``."""
    from tarek.sweep.report import write_report
    from tarek.sweep.runner import run_sweep

    loaded = load_sweep(path)
    folder = Path(out) if out else Path("results") / loaded.name
    outcome = run_sweep(loaded, folder, scheduler, workers, progress, run_timeout)
    return write_report(loaded, outcome, folder, plots), folder
