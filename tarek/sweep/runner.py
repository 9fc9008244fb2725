"""Running a sweep on Dask: a local cluster of processes, or an existing cluster.

The client validates every run, builds the code of each experiment once and shares it with every
worker (the workers need no compiler; :mod:`tarek.sweep.worker`), sends batches of runs as tasks
and collects one row per run into ``runs.parquet`` (:mod:`tarek.sweep.tasks`: rows as they are
finished, time limits, lost workers). The table is written every few seconds while rows are
unsaved, at the end and on Ctrl-C, and a second ``tarek sweep`` with the same output folder skips
the runs it holds (resume).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from tarek.errors import ConfigError, TarekError
from tarek.progress import progress_bar
from tarek.sweep.spec import Sweep
from tarek.sweep.table import read_runs, write_runs
from tarek.sweep.tasks import TaskLoop
from tarek.sweep.worker import Bundle, CodePlugin, WorkerSetup, robot_key

__all__ = ["run_sweep", "SweepOutcome"]

_MAX_BATCH = 64
#: how long a sweep waits for a first worker to join the scheduler
WORKER_WAIT_S = 60.0


@dataclass
class SweepOutcome:
    """What a call of :func:`run_sweep` did."""

    rows: dict[int, dict]  # every finished run (kept from before and new), by run number
    new_runs: int
    kept_runs: int
    wall_time_s: float
    workers: int
    scheduler: str
    interrupted: bool
    build_time_s: float
    libraries: int  # libraries the client built for the workers (per structure: its loop, and its lanes if any)

    @property
    def complete(self) -> bool:
        return not self.interrupted


def run_sweep(
    sweep: Sweep,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    run_timeout: float | None = None,
) -> SweepOutcome:
    """Run every run of ``sweep`` not yet in ``out/runs.parquet``; see the module docstring.
    ``run_timeout`` is every run's time limit in seconds (None: :func:`tarek.sweep.tasks.default_timeout`)."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    identity = sweep.identity()
    rows = read_runs(out / "runs.parquet", identity)
    pending = [run for run in sweep.runs if run.index not in rows]
    kept = len(rows)
    if kept:
        print(f"tarek: resuming: {kept} of {len(sweep.runs)} runs are in {out}/runs.parquet", file=sys.stderr)
    start = time.perf_counter()
    if not pending:
        return SweepOutcome(rows, 0, kept, 0.0, 0, scheduler or "local", False, 0.0, 0)
    client, cluster = _connect(scheduler, workers)
    try:
        if not client.scheduler_info()["workers"]:
            _wait_for_workers(client, scheduler)
        n_workers = len(client.scheduler_info()["workers"])
        client.register_plugin(WorkerSetup())
        builder = _Builder(sweep, portable=_mixed_processors(client))
        interrupted = False
        try:
            _execute(sweep, pending, rows, builder, client, n_workers, out, identity, progress, run_timeout)
        except KeyboardInterrupt:
            interrupted = True
            print(
                f"\ntarek: interrupted: keeping the {len(rows)} finished runs; run the same command to resume",
                file=sys.stderr,
            )
        write_runs(out / "runs.parquet", rows, sweep, identity)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return SweepOutcome(
        rows,
        len(rows) - kept,
        kept,
        time.perf_counter() - start,
        n_workers,
        scheduler or "local",
        interrupted,
        builder.build_time_s,
        len(builder.bundle.libraries),
    )


def _connect(scheduler: str | None, workers: int | None):
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise TarekError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.worker.daemon": False, "logging.distributed": "error"}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster), cluster


def _wait_for_workers(client, scheduler) -> None:
    print(f"tarek: waiting for workers at {scheduler} (up to {WORKER_WAIT_S:g} s) ...", file=sys.stderr)
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        raise TarekError(
            f"--scheduler {scheduler}: no worker joined within {WORKER_WAIT_S:g} s; "
            f"start some (dask worker {scheduler} --nthreads 1) and run the same command again"
        ) from None


def _mixed_processors(client) -> bool:
    """Whether some worker has another processor than this one (then libraries are built portable)."""
    from tarek.codegen.compiler import processor

    mine = processor()
    return any(theirs != mine for theirs in client.run(processor).values())


class _Builder:
    """The client's side of the code: builds an experiment's structures into the bundle."""

    def __init__(self, sweep: Sweep, portable: bool):
        self.sweep, self.portable = sweep, portable
        self.bundle = Bundle()
        self.build_time_s = 0.0

    def add(self, run) -> Bundle:
        """Build what ``run`` needs; returns what the bundle did not have (empty if nothing)."""
        import pickle

        from tarek.codegen.compiler import shared_library, sources_key
        from tarek.codegen.dynamics import Dynamics
        from tarek.codegen.lanes import LanesUnsupported, lane_sources
        from tarek.codegen.sources import loop_sources
        from tarek.config.build import build, load_robot
        from tarek.simulation.mujoco_plant import MujocoPlant

        start = time.perf_counter()
        config, file = self.sweep.config(run)
        robot = load_robot(config, file)
        experiment = build(config, file, robot)
        plant = experiment.plant
        engine = plant.loop_engine() if isinstance(plant, MujocoPlant) else None  # a MuJoCo plant's C
        piece = Bundle()
        libraries = [("loop", loop_sources(experiment.pipeline, plant, engine))]
        if engine is None:
            try:  # the runs of this structure simulated together (tarek.simulation.lanes)
                libraries.append(("lanes", lane_sources(experiment.pipeline, plant)))
            except LanesUnsupported:
                pass
        for name, sources in libraries:
            key = sources_key(sources)
            if key not in self.bundle.libraries:
                flags = () if engine is None else tuple(engine.flags())
                path, _ = shared_library(sources, name, portable=self.portable, flags=flags)
                piece.libraries[key] = path.read_bytes()
        for model in (experiment.controller_model, experiment.plant_model):
            dyn = Dynamics.of(model)
            if dyn.key not in self.bundle.dynamics:
                piece.dynamics[dyn.key] = dyn.export()
        rkey = robot_key(config, file)
        if rkey not in self.bundle.robots:
            piece.robots[rkey] = (pickle.dumps(robot.model), robot.name)
        self.bundle.update(piece)
        self.build_time_s += time.perf_counter() - start
        return piece


def _batch_size(sweep: Sweep, pending: int, workers: int) -> int:
    """Runs per task: at least four tasks per worker, at most 64 runs (a task's overhead is ms)."""
    if sweep.spec.batch_size is not None:
        return sweep.spec.batch_size
    return max(1, min(_MAX_BATCH, math.ceil(pending / (4 * workers))))


def _execute(sweep, pending, rows, builder, client, n_workers, out, identity, progress, run_timeout) -> None:
    runs = {run.index: run for run in pending}
    bar = progress_bar(len(pending), progress, unit="run", desc="sweeping", smoothing=0.1)
    session = uuid.uuid4().hex[:12]
    shared: list[str] = []

    def share(piece: Bundle) -> None:
        if piece:
            plugin = CodePlugin(piece, session)
            client.register_plugin(plugin)
            shared.append(plugin.name)

    def finish(row: dict) -> None:
        rows[row["run"]] = _with_values(row, runs[row["run"]])
        if bar is not None:
            bar.update(1)

    try:
        for name in sweep.experiments:  # the code of each experiment's first pending run, before any task
            first = next((run for run in pending if run.experiment == name), None)
            if first is not None:
                try:
                    share(builder.add(first))
                except TarekError:
                    pass  # this run fails on the worker too, as a row with its message
        size = _batch_size(sweep, len(pending), n_workers)
        loop = TaskLoop(
            client,
            sweep,
            rows,
            finish,
            lambda: write_runs(out / "runs.parquet", rows, sweep, identity),
            lambda run: share(builder.add(run)),
            run_timeout,
        )
        loop.run([pending[i : i + size] for i in range(0, len(pending), size)])
    finally:
        if bar is not None:
            bar.close()
        for name in shared:  # the scheduler keeps plugins: forget this session's code
            with contextlib.suppress(Exception):
                client.unregister_worker_plugin(name)


def _with_values(row: dict, run) -> dict:
    """The row with the run's varied values (its columns) after ``run``."""
    return {"run": row["run"], **run.values, **{k: v for k, v in row.items() if k != "run"}}
