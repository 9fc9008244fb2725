"""A sweep's tasks on the cluster, followed run by run, and what the client does on a fault.

The client sends batches of runs (:func:`tarek.sweep.worker.run_batch`) and follows them by
the events their workers send: each run's start and each row as it is finished (a group of runs
simulated together: as the group is). Rows are kept
as they arrive and the table is written every :data:`FLUSH_S` seconds while some are unsaved,
so a long run does not hold back the rows of the others, not even those of its own batch.

* **A run that exceeds its time limit** (``--run-timeout``, else :func:`default_timeout`, from
  the start its worker reported) is a ``failed`` row saying so: its batch is cancelled, its worker
  restarted (by its nanny; a worker without one is removed from the cluster) and the batch's other
  unfinished runs are sent again.
* **A worker lost while it ran a batch** (killed, e.g. out of memory): the scheduler sends the
  batch to another worker, until the batch was on ``allowed-failures`` + 1 lost workers (the
  scheduler's setting, 3 by default); then the batch fails with ``KilledWorker``. If several of
  its runs were running together each time (runs of one structure simulated at once,
  :func:`~tarek.sweep.worker.run_batch`), its unfinished runs are sent again to run one by one.
  Otherwise its first run without a row was the one running: if it started that many times it is a ``failed`` row
  "its worker was lost N times while running this run"; otherwise (the batch only waited on a lost
  worker) it is sent again. The batch's other unfinished runs are sent again. A resumed sweep
  skips the failed row, so it does not lose its workers the same way.
* **A run whose code no worker has** (``needs-code``): the client builds it, shares it with every
  worker and sends the run again.
"""

from __future__ import annotations

import queue
import time
import uuid
from collections import Counter
from collections.abc import Callable
from typing import Any

from tarek.errors import TarekError
from tarek.sweep.worker import NEEDS_CODE, run_batch

__all__ = ["TaskLoop", "default_timeout", "FLUSH_S", "TIMEOUT_BASE_S", "TIMEOUT_PER_STEP_S"]

#: the table is written at most this often (seconds) while rows are unsaved, and at the end
FLUSH_S = 2.0
#: default time limit of a run: TIMEOUT_BASE_S + TIMEOUT_PER_STEP_S x its plant steps
TIMEOUT_BASE_S = 600.0
TIMEOUT_PER_STEP_S = 1e-4
#: how long the loop waits for a task before it looks at events, time limits and the table
_POLL_S = 0.5


def default_timeout(config) -> float:
    """A run's default time limit: 600 s (for its build: gain design, filter) plus 100 µs for
    each plant step (``duration / plant_step_s``), 50 to 100 times what a step of the shipped
    two-link experiments takes on a sweep's worker (1 to 2 µs, PID to TAREK's EKF)."""
    return TIMEOUT_BASE_S + TIMEOUT_PER_STEP_S * config.duration / config.plant_step_s


class TaskLoop:
    """Runs batches of a sweep's runs on ``client`` until each has a row in ``rows``.

    ``finish(row)`` records a row (a row for a run that has one already is dropped), ``save()``
    writes the table, ``code_for(run)`` builds and shares the code of a run that asked for it
    (raising TarekError if it cannot), ``run_timeout`` is the time limit of every run (None: each
    run's :func:`default_timeout`)."""

    def __init__(
        self,
        client,
        sweep,
        rows: dict[int, dict],
        finish: Callable[[dict], None],
        save: Callable[[], None],
        code_for: Callable[[object], None],
        run_timeout: float | None,
    ):
        self.client, self.sweep, self.rows = client, sweep, rows
        self._finish, self._save, self._code_for = finish, save, code_for
        self.topic = f"tarek-sweep-{uuid.uuid4().hex}"
        self.events: queue.SimpleQueue = queue.SimpleQueue()
        self.futures: dict = {}  # outstanding future -> its runs
        self.together: set = set()  # the futures whose runs may be simulated together
        self.batch_of: dict[int, Any] = {}  # run -> the future of its latest batch
        self.running: dict[int, tuple[str, float]] = {}  # run -> (worker, when its latest start arrived)
        self.starts: Counter = Counter()  # run -> how many times a worker started it
        self.resent_killed: Counter = Counter()  # run -> times sent again after KilledWorker without starts
        self.asked: set[int] = set()  # runs whose code the client built when a worker asked
        self.configs: dict[int, tuple] = {}
        self.limits: dict[int, float] = {}
        self.run_timeout = run_timeout
        self.losses = _allowed_failures(client) + 1
        self.unsaved = False
        self.restarts = 0

    def run(self, batches: list[list]) -> None:
        from distributed import wait

        self.client.subscribe_topic(self.topic, lambda event: self.events.put(event[1]))
        self.client.subscribe_topic("all", lambda event: self.events.put(event[1]))
        try:
            for batch in batches:
                self.submit(batch)
            last_save = time.monotonic()
            while self.futures:
                try:
                    done = wait(list(self.futures), timeout=_POLL_S, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    done = set()
                self._events()
                for future in done:
                    self._ended(future)
                self._time_limits()
                if self.unsaved and time.monotonic() - last_save >= FLUSH_S:
                    self._save()
                    self.unsaved, last_save = False, time.monotonic()
        finally:
            self.client.unsubscribe_topic(self.topic)
            self.client.unsubscribe_topic("all")

    def submit(self, runs: list, together: bool = True) -> None:
        """Send ``runs`` as one batch; ``together``: its worker may simulate runs of one structure
        together (:func:`~tarek.sweep.worker.run_batch`), else one by one (a batch sent again after
        a lost worker or a time limit, so that the run that was running is the one blamed)."""
        items = []
        for run in runs:
            if run.index not in self.configs:
                config, file = self.sweep.config(run)
                self.configs[run.index] = (config, file)
                self.limits[run.index] = self.run_timeout or default_timeout(config)
            items.append((run.index, *self.configs[run.index]))
        future = self.client.submit(run_batch, self.topic, items, together, pure=False)
        self.futures[future] = runs
        if together:
            self.together.add(future)
        for run in runs:
            self.batch_of[run.index] = future

    def finish(self, row: dict) -> None:
        index = row["run"]
        self.running.pop(index, None)
        if index not in self.rows:
            self._finish(row)
            self.unsaved = True

    def fail(self, run, message: str) -> None:
        self.finish({"run": run.index, "status": "failed", "message": message})

    def _events(self) -> None:
        while True:
            try:
                event = self.events.get_nowait()
            except queue.Empty:
                return
            for row in event.get("rows", ()):  # first: rows that come with a run's start ended before it
                self.finish(row)
            if "start" in event:
                index = event["start"]
                self.starts[index] += 1
                if index not in self.rows:
                    self.running[index] = (event["worker"], time.monotonic())
            elif event.get("action") == "remove-worker":  # what ran there runs nowhere now
                for index, (worker, _) in list(self.running.items()):
                    if worker == event.get("worker"):
                        del self.running[index]

    def _ended(self, future) -> None:
        from distributed.scheduler import KilledWorker

        runs = self.futures.pop(future)
        together = future in self.together
        self.together.discard(future)
        if future.status == "finished":
            asked = []
            for row in future.result():
                if row["status"] == NEEDS_CODE:
                    asked.append(next(run for run in runs if run.index == row["run"]))
                else:
                    self.finish(row)
            self._build_for(asked)
            return
        exc = future.exception()
        unfinished = [run for run in runs if run.index not in self.rows]
        if not unfinished:
            return
        if not isinstance(exc, KilledWorker):  # not a run's fault: a bug, or the cluster's
            for run in unfinished:
                self.fail(run, f"{type(exc).__name__}: {exc}")
            return
        if together and sum(self.starts[run.index] >= self.losses for run in unfinished) > 1:
            self.submit(unfinished, together=False)  # several ran at once when it was lost: one by one now
            return
        first = unfinished[0]
        starts = self.starts[first.index]
        if starts >= self.losses or self.resent_killed[first.index] >= 2 * self.losses:
            self.fail(
                first,
                f"its worker was lost {starts} times while running this run (killed by the system, e.g. out of "
                "memory, or by a signal)",
            )
            unfinished = unfinished[1:]
        else:
            self.resent_killed[first.index] += 1
        if unfinished:
            self.submit(unfinished, together=False)

    def _build_for(self, asked: list) -> None:
        resend = []
        for run in asked:
            if run.index in self.asked:  # it asked again for code the client built for it
                self.fail(
                    run,
                    "the worker generated other code than the client for this run: are tarek, "
                    "casadi and pinocchio the same versions on every machine?",
                )
                continue
            try:
                self._code_for(run)
            except TarekError as exc:
                self.fail(run, str(exc))
                continue
            self.asked.add(run.index)
            resend.append(run)
        if resend:
            self.submit(resend)

    def _time_limits(self) -> None:
        now = time.monotonic()
        for index, (worker, since) in list(self.running.items()):
            limit = self.limits[index]
            if now - since <= limit:
                continue
            future = self.batch_of[index]
            runs = self.futures.pop(future, None)
            self.together.discard(future)
            del self.running[index]
            if runs is None:  # its batch ended meanwhile: its row or its failure is on the way
                continue
            future.cancel()
            restarted = self.client.restart_workers([worker], raise_for_error=False).get(worker)
            self.restarts += 1
            how = {"OK": "restarted", None: "gone already", "removed": "removed (it has no nanny to restart it)"}.get(
                restarted, f"not restarted ({restarted})"
            )
            run = next(run for run in runs if run.index == index)
            self.fail(run, f"ran longer than its time limit of {limit:g} s (--run-timeout); its worker was {how}")
            rest = [run for run in runs if run.index not in self.rows]
            if rest:
                self.submit(rest, together=False)


def _allowed_failures(client) -> int:
    """The scheduler's ``allowed-failures``: how many lost workers a task survives."""
    try:
        return int(client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures))
    except Exception:  # a scheduler that refuses to run functions: Dask's default
        return 3
