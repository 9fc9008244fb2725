"""A real Dask cluster on 127.0.0.1 for the sweep tests: a ``dask scheduler`` on a free port and
``dask worker`` processes (each with its nanny, in its own process group), started and stopped by
their process ids. Readiness is waited for (the scheduler file, ``Client.wait_for_workers``),
never slept for."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def wait_until(condition, timeout: float, what: str, interval: float = 0.05):
    """Poll ``condition()`` until it is truthy (returned); AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


class DaskCluster:
    """``dask scheduler`` + ``dask worker`` processes in ``folder``; the scheduler gets
    ``scheduler_env`` on top of this process's environment (e.g. Dask settings)."""

    def __init__(self, folder: Path, scheduler_env: dict[str, str] | None = None):
        self.folder = folder
        self.file = folder / "scheduler.json"
        self.scheduler = subprocess.Popen(
            [BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
            + ["--scheduler-file", str(self.file)],
            env={**os.environ, **(scheduler_env or {})},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.workers: dict[str, subprocess.Popen] = {}
        self.address = wait_until(self._address, 60, "the scheduler file")

    def _address(self) -> str | None:
        assert self.scheduler.poll() is None, "the scheduler exited"
        try:
            return json.loads(self.file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            return None

    def add_worker(self, name: str, *args: str) -> None:
        """Start a worker (one thread) and wait until the scheduler has it."""
        self.workers[name] = subprocess.Popen(
            [BIN / "dask", "worker", self.address, "--nthreads", "1", "--no-dashboard", "--name", name, *args],
            cwd=self.folder,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        wait_until(lambda: name in self.names(), 120, f"worker {name} to join", 0.3)

    def names(self) -> set[str]:
        from distributed import Client

        with Client(self.address, timeout="20s") as client:
            return {w["name"] for w in client.scheduler_info(n_workers=-1)["workers"].values()}

    def kill_worker(self, name: str) -> None:
        """SIGKILL a worker and its nanny (its process group): gone for good."""
        process = self.workers.pop(name)
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)

    def close(self) -> None:
        for process in (*self.workers.values(), self.scheduler):
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            process.wait(timeout=30)
