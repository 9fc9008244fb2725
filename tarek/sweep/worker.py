"""What a sweep's worker runs: batches of runs on code its client built.

The client collects a :class:`Bundle` (the compiled loop libraries, the generated dynamics and
the URDF models of its experiments) and sends it to every worker once; :func:`run_batch`
installs it and runs a batch. A worker never builds code (:func:`tarek.codegen.cache.forbid_builds`):
a run whose structure the bundle lacks comes back with status ``needs-code``, and the client
builds it and sends the run again. Every other failure is a row with its status and message.

Within a worker process, a pipeline (controller design, filter, generated code) is built once
for every run with the same :func:`tarek.experiment.pipeline_key`: runs that vary only the
plant, the events or the noise cost only their simulation.
"""

from __future__ import annotations

import atexit
import os
import pickle
import shutil
import tempfile
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import ExperimentConfig
from ..errors import CodeNotProvided, TarekError
from ..model import RobotModel

__all__ = ["Bundle", "run_batch", "row_of", "robot_key", "NEEDS_CODE"]

NEEDS_CODE = "needs-code"
#: summary entries that are not metrics (text, or the experiment's description)
_NOT_METRICS = {
    "config",
    "robot",
    "joints",
    "controller",
    "controller_parameters",
    "backend",
    "status",
    "theta_names",
    "theta_units",
    "warnings",
}


@dataclass
class Bundle:
    """Code and models built by the client for its workers (plain data: it travels by pickle)."""

    version: int = 0
    libraries: dict[str, bytes] = field(default_factory=dict)  # sources key -> shared library
    dynamics: dict[str, dict] = field(default_factory=dict)  # structure key -> Dynamics.export()
    robots: dict[tuple, tuple[bytes, str]] = field(default_factory=dict)  # robot_key -> (pickled pin.Model, name)


def robot_key(config, file: Path) -> tuple:
    """What ``tarek.experiment.load_robot`` loads depends on."""
    return (
        config.robot,
        tuple(config.locked_joints),
        None if config.gravity is None else tuple(config.gravity),
        str(file.parent),
    )


_installed = -1
_library_dir: Path | None = None
_robots: dict[tuple, RobotModel] = {}
_pipelines: OrderedDict = OrderedDict()
_PIPELINES_KEPT = 8


def _install(bundle: Bundle) -> None:
    """Hand the bundle's code to this process (once per bundle version) and forbid building."""
    global _installed, _library_dir
    if bundle.version <= _installed:
        return
    from ..codegen.cache import forbid_builds
    from ..codegen.compiler import provide_library
    from ..codegen.dynamics import Dynamics
    from ..model import RobotModel

    forbid_builds("a sweep's worker runs only what its client built")
    if _library_dir is None:
        _library_dir = Path(tempfile.mkdtemp(prefix=f"tarek-worker-{os.getpid()}-"))
        atexit.register(shutil.rmtree, _library_dir, True)
    for sources, data in bundle.libraries.items():
        path = _library_dir / f"{sources}.so"
        if not path.exists():
            path.write_bytes(data)
            provide_library(sources, path)
    for exported in bundle.dynamics.values():
        Dynamics.install(exported)
    for key, (model, name) in bundle.robots.items():
        if key not in _robots:
            _robots[key] = RobotModel(pickle.loads(model), name)
    _installed = bundle.version


def run_batch(bundle: Bundle, runs: list[tuple[int, ExperimentConfig, Path]]) -> list[dict]:
    """Run ``(index, validated config, experiment file)`` items (``Sweep.config``); one row each
    (see :func:`row_of`)."""
    _install(bundle)
    return [_run_one(index, config, file) for index, config, file in runs]


def _run_one(index: int, config: ExperimentConfig, file: Path) -> dict:
    from ..experiment import build, build_pipeline, load_robot, pipeline_key
    from ..results import summarize

    start = time.perf_counter()
    try:
        key = robot_key(config, file)
        robot = _robots.get(key)
        if robot is None:
            robot = _robots[key] = load_robot(config, file)
        pkey = (key, pipeline_key(config))
        pipeline = _pipelines.get(pkey)
        if pipeline is None:
            pipeline = build_pipeline(config, file, robot)
            _pipelines[pkey] = pipeline
            if len(_pipelines) > _PIPELINES_KEPT:
                _pipelines.popitem(last=False)
        else:
            _pipelines.move_to_end(pkey)
        experiment = build(config, file, robot, pipeline)
        result = experiment.run()
        summary = summarize(result, experiment)
    except CodeNotProvided as exc:
        return {"run": index, "status": NEEDS_CODE, "message": str(exc)}
    except TarekError as exc:
        return {"run": index, "status": "failed", "message": str(exc)}
    except Exception as exc:  # a bug or a value no check foresaw: a row, never the end of the sweep
        return {"run": index, "status": "failed", "message": f"{type(exc).__name__}: {exc}"}
    return {"run": index, **row_of(summary), "run_time_s": time.perf_counter() - start}


def row_of(summary: dict) -> dict:
    """A run's summary as a row: ``status`` (ok, diverged), ``message``, ``warnings`` (joined by
    `` | ``) and every metric, per joint
    as ``name[i]`` (1-based, as the CSV names columns), scalars as their name; None is NaN."""
    text = summary["status"]
    row = {
        "status": "ok" if text == "ok" else "diverged",
        "message": "" if text == "ok" else text,
        "warnings": " | ".join(summary.get("warnings", [])),
    }
    for name, value in summary.items():
        if name in _NOT_METRICS:
            continue
        if isinstance(value, list):
            row.update({f"{name}[{i + 1}]": _number(v) for i, v in enumerate(value)})
        elif value is None or isinstance(value, (int, float)):
            row[name] = _number(value)
    return row


def _number(value) -> float | int:
    if value is None:
        return float("nan")
    return int(value) if isinstance(value, (int, np.integer)) and not isinstance(value, bool) else float(value)
