"""What a sweep's worker runs: batches of runs on code its client built.

The client registers :class:`WorkerSetup` (a Dask WorkerPlugin) on the cluster: on every
worker it makes a :class:`~tarek.store.build_context.BuildContext` that forbids building and
holds the worker's state (:class:`WorkerState`: the code handed to it, the robots and the
pipelines it built). The client collects its code in :class:`Bundle` pieces (the compiled loop
libraries, the generated dynamics and the URDF models of its experiments) and registers each
piece as a :class:`CodePlugin`: the scheduler keeps the plugins and hands them to every worker,
including one that joins (or is restarted) later, so no worker's loss loses the code.
:func:`run_batch` installs the pieces that arrived and runs a batch. A run whose structure no
piece holds comes back with status ``needs-code``, and the client builds it and sends the run
again. Every other failure is a row with its status and message. While it runs a batch, the
worker tells the client (a Dask event on the session's topic) when each run starts and each
row as it is finished (rows travel with the next run's start), so that the client saves rows
before the batch ends, knows which run was running when a worker was lost and which run exceeded
its time limit.

Runs of one structure (the same generated code, differing only in their numbers: a Monte Carlo
over the plant, the gains, the noise) are simulated :data:`~tarek.simulation.lanes.LANES` at a
time in one C call (:mod:`tarek.simulation.lanes`): each gets the row it gets alone, and the
client builds their lane library beside the loop library. A batch sent again after a lost worker
or a time limit runs one by one.

Within a worker, a pipeline (controller design, filter, generated code) is built once for
every run with the same :func:`tarek.simulation.experiment.pipeline_key`: runs that vary only the plant,
the events or the noise cost only their simulation (each run starts from a fresh context).
Runs that vary only the controller's model (a Monte Carlo over ``controller_model``) build a
pipeline each (a new gain design), but the same generated code: its key is kept per
:func:`code_structure`, so that the control function is not built again only to be hashed.
"""

from __future__ import annotations

import ctypes
import os
import pickle
import platform
import shutil
import tempfile
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from distributed import WorkerPlugin, get_worker

from tarek.config import ExperimentConfig
from tarek.dynamics.model import RobotModel
from tarek.errors import CodeNotProvided, TarekError
from tarek.outputs.summary import Summary
from tarek.simulation.lanes import LANES
from tarek.store.build_context import BuildContext, install

__all__ = [
    "Bundle",
    "CodePlugin",
    "WorkerSetup",
    "WorkerState",
    "run_batch",
    "row_of",
    "robot_key",
    "code_structure",
    "NEEDS_CODE",
    "keep_freed_memory",
]

NEEDS_CODE = "needs-code"


@dataclass
class Bundle:
    """Code and models built by the client for its workers (plain data: it travels by pickle)."""

    libraries: dict[str, bytes] = field(default_factory=dict)  # sources key -> shared library
    dynamics: dict[str, dict] = field(default_factory=dict)  # structure key -> Dynamics.export()
    robots: dict[tuple, tuple[bytes, str]] = field(default_factory=dict)  # robot_key -> (pickled pin.Model, name)

    def __bool__(self) -> bool:
        return bool(self.libraries or self.dynamics or self.robots)

    def update(self, other: Bundle) -> None:
        self.libraries.update(other.libraries)
        self.dynamics.update(other.dynamics)
        self.robots.update(other.robots)

    def key(self) -> str:
        """A name of this piece's content (the keys it holds)."""
        from tarek.store.cache import content_hash

        return content_hash([*sorted(self.libraries), *sorted(self.dynamics), *sorted(map(repr, self.robots))])


class CodePlugin(WorkerPlugin):
    """A piece of the client's code for every worker of the cluster (see the module docstring)."""

    def __init__(self, piece: Bundle, session: str):
        self.piece = piece
        self.name = f"tarek-sweep-code-{session}-{piece.key()}"

    def setup(self, worker) -> None:
        _ARRIVED.append(self.piece)


#: the pieces of code this worker process was handed, in order of arrival (installed by run_batch)
_ARRIVED: list[Bundle] = []


def robot_key(config, file: Path) -> tuple:
    """What ``tarek.simulation.experiment.load_robot`` loads depends on."""
    return (
        config.robot,
        tuple(config.locked_joints),
        None if config.gravity is None else tuple(config.gravity),
        str(file.parent),
    )


@dataclass
class WorkerState:
    """What one worker keeps between batches: its build context, the folder of the libraries
    handed to it, how many of the pieces that arrived it installed, and the robots and
    pipelines it built."""

    build: BuildContext
    library_dir: Path
    installed: int = 0
    robots: dict[tuple, RobotModel] = field(default_factory=dict)
    pipelines: OrderedDict = field(default_factory=OrderedDict)
    code_keys: OrderedDict = field(default_factory=OrderedDict)  # (robot_key, code_structure) -> Pipeline.code_key

    #: pipelines kept per worker (the least recently used go first)
    PIPELINES_KEPT = 8
    #: code keys kept per worker (likewise)
    CODE_KEYS_KEPT = 64

    def install(self) -> None:
        """Hand the pieces of code that arrived since the last call to this worker."""
        arrived = _ARRIVED[self.installed :]
        for bundle in arrived:
            self._install(bundle)
        self.installed += len(arrived)

    def _install(self, bundle: Bundle) -> None:
        from tarek.codegen.dynamics import Dynamics

        for sources, data in bundle.libraries.items():
            path = self.library_dir / f"{sources}.so"
            if not path.exists():
                path.write_bytes(data)
                self.build.provide_library(sources, path)
        for exported in bundle.dynamics.values():
            Dynamics.install(exported)
        for key, (model, name) in bundle.robots.items():
            if key not in self.robots:
                self.robots[key] = RobotModel(pickle.loads(model), name)


#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD, _M_ARENA_MAX = -1, -3, -8
#: allocations up to this size come from the heap, not from mmap (glibc's largest allowed: 32 MiB)
MMAP_THRESHOLD_BYTES = 32 << 20
#: free memory at the heap's top kept for the next runs rather than given back (a group of 8 ch7 runs
#: at 10 kHz holds 80 MB of records and noise while it is summarized)
TRIM_THRESHOLD_BYTES = 256 << 20


def keep_freed_memory() -> bool:
    """Make this process's glibc malloc serve large arrays from one heap and keep what is freed
    (up to :data:`TRIM_THRESHOLD_BYTES`) instead of mapping fresh pages for every array, as it does
    under Dask's ``MALLOC_TRIM_THRESHOLD_`` setting: one arena (the tasks' thread would otherwise
    allocate from heaps of at most 64 MB, unmapped once free), allocations up to 32 MiB from the
    heap, and a trim threshold of its own. Returns whether it applied (False without glibc)."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    mallopt = ctypes.CDLL(None).mallopt
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    settings = ((_M_ARENA_MAX, 1), (_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES), (_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    return all([mallopt(option, value) for option, value in settings])


class WorkerSetup(WorkerPlugin):
    """Sets a Dask worker up for tarek's sweeps (see the module docstring)."""

    name = "tarek-sweep"

    def setup(self, worker) -> None:
        keep_freed_memory()
        build = BuildContext(builds_forbidden="a sweep's worker runs only what its client built")
        install(build)
        self.state = WorkerState(build, Path(tempfile.mkdtemp(prefix=f"tarek-worker-{os.getpid()}-")))

    def teardown(self, worker) -> None:
        shutil.rmtree(self.state.library_dir, ignore_errors=True)


def _state() -> WorkerState:
    plugin = get_worker().plugins.get(WorkerSetup.name)
    if not isinstance(plugin, WorkerSetup):
        raise TarekError("run_batch runs on a Dask worker set up by WorkerSetup (client.register_plugin)")
    return plugin.state


def run_batch(topic: str, runs: list[tuple[int, ExperimentConfig, Path]], together: bool = True) -> list[dict]:
    """Run ``(index, validated config, experiment file)`` items (``Sweep.config``) on this worker;
    one row each (see :func:`row_of`). ``together``: runs of one structure
    (:func:`~tarek.simulation.lanes.lane_key`) are simulated :data:`~tarek.simulation.lanes.LANES`
    at a time in one C call (:func:`~tarek.simulation.lanes.simulate_lanes`: the same rows); else
    one by one. Each run's start (``{"start": index, "worker": address}``; with ``together``, sent
    when its experiment is built and the runs before it have their rows) and the rows but
    ``needs-code`` ones are events on ``topic``: rows finished before a start travel in its event
    (``"rows"``), a group's in one event as it ends."""
    state = _state()
    state.install()
    worker = get_worker()
    rows: list[dict] = []
    unsent: list[dict] = []  # rows not sent yet: they travel with the next start

    def finished(done: list[dict]) -> None:
        rows.extend(done)
        unsent.extend(row for row in done if row["status"] != NEEDS_CODE)

    def simulate_group() -> None:  # its rows are sent at once: the next run may have started already
        finished(_run_group(group))
        if unsent:
            worker.log_event(topic, {"rows": unsent[:]})
            unsent.clear()
        group.clear()

    group: list = []  # consecutive runs of one lane key, simulated together when it ends or is full
    group_key = None

    def started(index: int) -> None:
        event: dict[str, Any] = {"start": index, "worker": worker.address}
        if unsent:
            event["rows"] = unsent[:]
            unsent.clear()
        worker.log_event(topic, event)

    for index, config, file in runs:
        if not together:
            started(index)
            finished([_run_one(state, index, config, file)])
            continue
        begun = time.perf_counter()
        prepared = _prepare(state, index, config, file)
        key = None if isinstance(prepared, dict) else _lane_key(prepared)
        if group and key != group_key:
            simulate_group()
        started(index)  # after the group before it: only the runs that run now are running
        if isinstance(prepared, dict):  # a row already: the run failed before its simulation
            finished([prepared])
        elif key is None:
            finished([_simulated(index, prepared, begun)])
        else:
            group.append((index, prepared, time.perf_counter() - begun))
            group_key = key
            if len(group) == LANES:
                simulate_group()
    if group:
        simulate_group()
    if unsent:
        worker.log_event(topic, {"rows": unsent})
    return rows


def _run_one(state: WorkerState, index: int, config: ExperimentConfig, file: Path) -> dict:
    """The row of one run simulated alone."""
    begun = time.perf_counter()
    prepared = _prepare(state, index, config, file)
    return prepared if isinstance(prepared, dict) else _simulated(index, prepared, begun)


def _prepare(state: WorkerState, index: int, config: ExperimentConfig, file: Path):
    """The run's experiment (its robot and pipeline kept by the worker), or its row if it failed."""
    from tarek.config.build import build, build_pipeline, load_robot, pipeline_key

    try:
        key = robot_key(config, file)
        robot = state.robots.get(key)
        if robot is None:
            robot = state.robots[key] = load_robot(config, file)
        pkey = (key, pipeline_key(config))
        pipelines = state.pipelines
        pipeline = pipelines.get(pkey)
        if pipeline is None:
            pipeline = build_pipeline(config, file, robot)
            ckey = (key, code_structure(config))
            code = state.code_keys.get(ckey)
            if code is None:
                state.code_keys[ckey] = pipeline[0].code_key
                if len(state.code_keys) > state.CODE_KEYS_KEPT:
                    state.code_keys.popitem(last=False)
            else:  # Pipeline.code_key is a cached_property: its value set, the control function is not built
                vars(pipeline[0])["code_key"] = code
                state.code_keys.move_to_end(ckey)
            pipelines[pkey] = pipeline
            if len(pipelines) > state.PIPELINES_KEPT:
                pipelines.popitem(last=False)
        else:
            pipelines.move_to_end(pkey)
        return build(config, file, robot, pipeline)
    except Exception as exc:
        return _failure(index, exc)


def _failure(index: int, exc: Exception) -> dict:
    if isinstance(exc, CodeNotProvided):
        return {"run": index, "status": NEEDS_CODE, "message": str(exc)}
    if isinstance(exc, TarekError):
        return {"run": index, "status": "failed", "message": str(exc)}
    # a bug or a value no check foresaw: a row, never the end of the sweep
    return {"run": index, "status": "failed", "message": f"{type(exc).__name__}: {exc}"}


def _simulated(index: int, experiment, begun: float, result=None, spent: float = 0.0) -> dict:
    """The row of ``experiment``: its ``result`` (simulated together with others), or run now;
    ``run_time_s`` counts from ``begun`` plus ``spent`` (a group's share)."""
    from tarek.outputs.metrics import summarize

    try:
        summary = summarize(experiment.run() if result is None else result, experiment)
    except Exception as exc:
        return _failure(index, exc)
    return {"run": index, **row_of(summary), "run_time_s": time.perf_counter() - begun + spent}


def _lane_key(experiment) -> tuple | None:
    from tarek.simulation.lanes import lane_key

    try:
        return lane_key(experiment)
    except Exception:  # its code is not here, or its key cannot be made: it runs alone and says why
        return None


def _run_group(group: list) -> list[dict]:
    """The rows of ``(index, experiment, seconds spent preparing it)`` items of one lane key,
    simulated together; one by one when their code cannot run in lanes, or the call failed (each
    run's failure is then its own row)."""
    from tarek.simulation.lanes import simulate_lanes

    if len(group) > 1:
        begun = time.perf_counter()
        try:
            results = simulate_lanes([experiment for _, experiment, _ in group])
        except Exception:  # LanesUnsupported, a lane library not provided, or a failed generated function
            pass
        else:
            share = (time.perf_counter() - begun) / len(group)
            return [
                _simulated(index, experiment, time.perf_counter(), result, spent + share)
                for (index, experiment, spent), result in zip(group, results, strict=True)
            ]
    return [_simulated(index, experiment, time.perf_counter(), spent=spent) for index, experiment, spent in group]


def code_structure(config: ExperimentConfig) -> str:
    """What a pipeline's generated code (:attr:`~tarek.simulation.pipeline.Pipeline.code_key`)
    depends on besides the robot: :func:`~tarek.config.build.pipeline_key`, without
    ``controller_model`` when there is no estimator, without the estimator's
    ``initial_estimate`` when there is one. The controller model's masses, inertias and friction
    are then runtime parameters of the code (``pi_hat``, ``viscous_hat``, ``coulomb_hat``), and
    so are the gains designed on it; a filter's parametrization is built on the model's numbers,
    which change its code, but its initial estimate is the runtime parameter ``theta_0`` (a sweep
    over initial estimates, ``sweep_ch9_tarek``, builds no control function per run only to hash
    it). ``tests/test_sweep_code_keys.py`` checks all three for every controller kind."""
    import json

    from tarek.config.build import pipeline_key

    values = json.loads(pipeline_key(config))
    if config.estimator is None:
        values.pop("controller_model")
    else:
        values["estimator"].pop("initial_estimate")
    return json.dumps(values, sort_keys=True)


def row_of(summary: Summary) -> dict:
    """A run's summary as a row: ``status`` (ok, diverged), ``message``, ``warnings`` (joined by
    `` | ``) and every metric (:meth:`~tarek.outputs.summary.Summary.metrics`), per joint as ``name[i]``
    (1-based, as the CSV names columns), scalars as their name; None is NaN."""
    row: dict[str, Any] = {
        "status": "ok" if summary.ok else "diverged",
        "message": "" if summary.ok else summary.message,
        "warnings": " | ".join(summary.warnings),
    }
    for name, value in summary.metrics().items():
        if isinstance(value, list):
            row.update({f"{name}[{i + 1}]": _number(v) for i, v in enumerate(value)})
        else:
            row[name] = _number(value)
    return row


def _number(value) -> float | int:
    if value is None:
        return float("nan")
    return int(value) if isinstance(value, (int, np.integer)) and not isinstance(value, bool) else float(value)
