"""What a run leaves behind, written into its run folder: ``summary.json``, the time series, ``config.yaml``,
the robot's URDF with its meshes (``robot/``) and PNG plots.

The folder stands alone: a robot given as a URDF file (the user's or a shipped one) is copied
into ``robot/`` with the meshes it names (:func:`~tarek.dynamics.urdf.copy_urdf`), and
``config.yaml``'s ``robot`` is ``robot/<file name>``, relative to the folder: ``tarek animate
RUN`` and ``tarek run RUN/config.yaml`` work from any working folder, after the config or the
URDF moved or changed, on another machine. An example-robot-data name stays a name (tarek
depends on that package; its meshes are not copied). A MuJoCo plant's ``plant.model`` file is copied
into ``robot/`` too (a URDF with its meshes; an MJCF as it is, unless it names other files —
meshes, includes —: then ``config.yaml`` keeps its absolute path, where those files are).

The plots (and, in ``tarek run``, the animation) are :class:`OptionalSteps`: when one fails, or
Ctrl-C stops it, what it wrote is removed and the run is still written without it.

Errors are actual minus desired (``q - q_ref``), reported in degrees; the time series
(``timeseries.csv``, or ``timeseries.parquet`` with ``output.format: parquet``) is SI (s, rad,
rad/s, N m) with one column per joint named ``signal[i]`` (1-based), one row per control sample
or per ``output.record_rate_hz``. The summary and the plots use every control sample.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from tarek.dynamics.urdf import copy_urdf, resolve_urdf
from tarek.errors import StorageError, TarekError
from tarek.outputs.summary import Summary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment
from tarek.outputs.metrics import parameter_error, summarize
from tarek.outputs.plots import write_plots
from tarek.outputs.run_folder import ROBOT_FOLDER
from tarek.outputs.timeseries import TIMESERIES, record_every, write_timeseries

__all__ = ["write_outputs", "OptionalSteps"]


@dataclass
class OptionalSteps:
    """Steps after the simulation that the run does not depend on (the plots, the animation): one
    that fails leaves a line in :attr:`failures` and nothing of its own; Ctrl-C during one stops
    it and the steps after it (:attr:`interrupted`), so that the run is written without them."""

    failures: list[str] = field(default_factory=list)
    interrupted: str = ""  #: the step Ctrl-C stopped
    skipped: list[str] = field(default_factory=list)  #: the steps that failed, were stopped or not run

    def attempt(self, step: str, action: Callable[[], object], leftovers: Callable[[], None]) -> None:
        """Run ``action`` (step ``step``); if it fails or is interrupted, ``leftovers()`` removes what it wrote."""
        if self.interrupted:
            self.skipped.append(step)
            return
        try:
            action()
        except KeyboardInterrupt:
            self.interrupted = step
        except Exception as exc:  # noqa: BLE001 (a step the run does not need: whatever it raises, the run is kept)
            detail = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            kind = "" if isinstance(exc, TarekError) else f"{type(exc).__name__}: "
            self.failures.append(f"{step} failed: {kind}{detail}"[:400])
        else:
            return
        self.skipped.append(step)
        leftovers()


def write_outputs(
    result: SimulationResult,
    experiment: Experiment,
    folder: Path,
    plots: bool = True,
    named: Path | None = None,
    summary: Summary | None = None,
    optional: OptionalSteps | None = None,
) -> Summary:
    """Write summary.json, the time series, config.yaml (the resolved config), the robot's URDF and
    plots into ``folder`` (a StorageError if the folder cannot be written, e.g. on a full disk; it
    names ``named``, the run's folder, when ``folder`` is the temporary one it is written into);
    ``summary``: the run's, when the caller has it (else it is computed). With ``optional``, the
    plots are one of its steps (a failure is recorded there, not raised)."""
    try:
        return _write_outputs(result, experiment, folder, plots, summary, optional)
    except OSError as exc:
        raise StorageError.of(f"writing the outputs into {named or folder}", exc) from None


def _write_outputs(
    result: SimulationResult,
    experiment: Experiment,
    folder: Path,
    plots: bool,
    summary: Summary | None,
    optional: OptionalSteps | None,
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
        data = c.model_dump(mode="json")
        urdf = resolve_urdf(c.robot, None if experiment.file is None else experiment.file.parent)
        if urdf is not None:  # the file the run loaded (the same search), copied with its meshes
            data["robot"] = _standalone(urdf, folder)
        if c.plant.engine == "mujoco" and c.plant.model is not None:
            data["plant"]["model"] = _standalone_plant_model(str(c.plant.model), experiment.file, folder)
        (folder / "config.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    if plots and result.steps > 1:
        plot = lambda: _plots(result, experiment, folder, summary)  # noqa: E731
        if optional is None:
            plot()
        else:
            optional.attempt("the plots", plot, lambda: _remove_plots(folder))
    return summary


def _standalone(urdf: Path, folder: Path) -> str:
    """``config.yaml``'s ``robot``: the URDF copied into ``folder/robot/`` with its meshes, as a
    path relative to ``folder`` (a URDF already inside ``folder``, as when a run is written again
    into the folder of its own copy, is not copied onto itself)."""
    where = folder.resolve()
    if where in urdf.parents:
        return urdf.relative_to(where).as_posix()
    return f"{ROBOT_FOLDER}/{copy_urdf(urdf, folder / ROBOT_FOLDER).name}"


def _standalone_plant_model(model: str, file: Path | None, folder: Path) -> str:
    """``config.yaml``'s ``plant.model`` (module docstring): an example-robot-data name as it is, a
    file copied into ``folder/robot/`` (relative to ``folder``), or the absolute path of an MJCF
    that names other files."""
    import re
    import shutil

    path = resolve_urdf(model, None if file is None else file.parent)
    if path is None:  # an example-robot-data name
        return model
    where = folder.resolve()
    if where in path.parents:
        return path.relative_to(where).as_posix()
    if path.suffix.lower() == ".urdf":
        return _standalone(path, folder)
    if re.search(r"\b(file|meshdir|texturedir|assetdir)\s*=", path.read_text(encoding="utf-8", errors="replace")):
        return str(path.resolve())
    (folder / ROBOT_FOLDER).mkdir(exist_ok=True)
    shutil.copyfile(path, folder / ROBOT_FOLDER / path.name)
    return f"{ROBOT_FOLDER}/{path.name}"


def _remove_plots(folder: Path) -> None:
    for png in folder.glob("*.png"):
        png.unlink()


def _plots(result: SimulationResult, experiment: Experiment, folder: Path, summary: Summary) -> None:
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
