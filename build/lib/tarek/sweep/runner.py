"""Running a sweep on Dask: a local cluster of processes, or an existing cluster.

The client validates every run, builds the code of each experiment once (the workers need no
compiler; :mod:`tarek.sweep.worker`), sends batches of runs as tasks and collects one row per run
into ``runs.parquet``. The table is written every few seconds and on Ctrl-C, and a second
``tarek sweep`` with the same output folder skips the runs it holds (resume).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, TarekError
from .spec import Sweep
from .table import read_runs, write_runs
from .worker import NEEDS_CODE, Bundle, WorkerSetup, robot_key, run_batch

__all__ = ["run_sweep", "SweepOutcome"]

_FLUSH_S = 5.0
_MAX_BATCH = 64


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
    libraries: int  # loop libraries the client built for the workers (one per structure)

    @property
    def complete(self) -> bool:
        return not self.interrupted


def run_sweep(
    sweep: Sweep, out: Path, scheduler: str | None = None, workers: int | None = None, progress: bool = True
) -> SweepOutcome:
    """Run every run of ``sweep`` not yet in ``out/runs.parquet``; see the module docstring."""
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
            print(f"tarek: waiting for workers to join {scheduler} ...", file=sys.stderr)
            client.wait_for_workers(1, timeout=60)
        n_workers = len(client.scheduler_info()["workers"])
        client.register_plugin(WorkerSetup())
        builder = _Builder(sweep, portable=_mixed_processors(client))
        interrupted = False
        try:
            _execute(sweep, pending, rows, builder, client, n_workers, out, identity, progress)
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


def _mixed_processors(client) -> bool:
    """Whether some worker has another processor than this one (then libraries are built portable)."""
    from ..codegen.compiler import processor

    mine = processor()
    return any(theirs != mine for theirs in client.run(processor).values())


class _Builder:
    """The client's side of the code: builds an experiment's structures into the bundle."""

    def __init__(self, sweep: Sweep, portable: bool):
        self.sweep, self.portable = sweep, portable
        self.bundle = Bundle()
        self.build_time_s = 0.0

    def add(self, run) -> bool:
        """Build what ``run`` needs; False if the bundle had it all already."""
        import pickle

        from ..codegen.compiler import shared_library, sources_key
        from ..codegen.dynamics import Dynamics
        from ..codegen.loop import loop_sources
        from ..experiment import build, load_robot

        start = time.perf_counter()
        config, file = self.sweep.config(run)
        robot = load_robot(config, file)
        experiment = build(config, file, robot)
        sources = loop_sources(experiment.pipeline, experiment.plant)
        key = sources_key(sources)
        added = False
        if key not in self.bundle.libraries:
            path, _ = shared_library(sources, "loop", portable=self.portable)
            self.bundle.libraries[key] = path.read_bytes()
            added = True
        for model in (experiment.controller_model, experiment.plant_model):
            dyn = Dynamics.of(model)
            if dyn.key not in self.bundle.dynamics:
                self.bundle.dynamics[dyn.key] = dyn.export()
                added = True
        rkey = robot_key(config, file)
        if rkey not in self.bundle.robots:
            self.bundle.robots[rkey] = (pickle.dumps(robot.model), robot.name)
            added = True
        if added:
            self.bundle.version += 1
        self.build_time_s += time.perf_counter() - start
        return added


def _batch_size(sweep: Sweep, pending: int, workers: int) -> int:
    """Runs per task: at least four tasks per worker, at most 64 runs (a task's overhead is ms)."""
    if sweep.spec.batch_size is not None:
        return sweep.spec.batch_size
    return max(1, min(_MAX_BATCH, math.ceil(pending / (4 * workers))))


def _execute(sweep, pending, rows, builder, client, n_workers, out, identity, progress) -> None:
    from distributed import as_completed

    for name in sweep.experiments:  # the code of each experiment's first pending run, before any task
        first = next((run for run in pending if run.experiment == name), None)
        if first is not None:
            try:
                builder.add(first)
            except TarekError:
                pass  # this run fails on the worker too, as a row with its message
    size = _batch_size(sweep, len(pending), n_workers)
    runs = {run.index: run for run in pending}
    bundle = client.scatter(builder.bundle, broadcast=True, hash=False)

    def submit(batch):
        items = [(run.index, *sweep.config(run)) for run in batch]
        return client.submit(run_batch, bundle, items, pure=False)

    futures = as_completed([submit(pending[i : i + size]) for i in range(0, len(pending), size)])
    bar = _progress(len(pending), progress)
    last_flush = time.perf_counter()
    resent: set[int] = set()

    def finish(row: dict) -> None:
        rows[row["run"]] = _with_values(row, runs[row["run"]])
        if bar is not None:
            bar.update(1)

    def failed(run, message: str) -> None:
        finish({"run": run.index, "status": "failed", "message": message})

    try:
        for future in futures:
            waiting = []
            for row in future.result():
                if row["status"] == NEEDS_CODE:
                    waiting.append(runs[row["run"]])
                else:
                    finish(row)
            if waiting:
                version = builder.bundle.version
                resend = []
                for run in waiting:
                    if run.index in resent:  # it asked again for code the client built for it
                        failed(
                            run,
                            "the worker generated other code than the client for this run: are tarek, "
                            "casadi and pinocchio the same versions on every machine?",
                        )
                        continue
                    try:
                        builder.add(run)
                    except TarekError as exc:
                        failed(run, str(exc))
                        continue
                    resent.add(run.index)
                    resend.append(run)
                if builder.bundle.version != version:
                    bundle = client.scatter(builder.bundle, broadcast=True, hash=False)
                if resend:
                    futures.add(submit(resend))
            if time.perf_counter() - last_flush > _FLUSH_S:
                write_runs(out / "runs.parquet", rows, sweep, identity)
                last_flush = time.perf_counter()
    finally:
        if bar is not None:
            bar.close()


def _with_values(row: dict, run) -> dict:
    """The row with the run's varied values (its columns) after ``run``."""
    return {"run": row["run"], **run.values, **{k: v for k, v in row.items() if k != "run"}}


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="sweeping", mininterval=0.5, smoothing=0.1)
