"""``tarek sweep`` under faults, on a real ``dask scheduler`` with ``dask worker`` processes
started (and SIGKILLed) by the tests on 127.0.0.1 (:mod:`dask_cluster`): lost workers, a killed
client, a run over its time limit, a run over its worker's memory limit, a damaged table and a
scheduler without workers. Every row comes out exactly once, equal to a clean run's."""

import random
import signal
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from dask_cluster import DaskCluster, wait_until

from tarek.apps.cli import main
from tarek.sweep import runner, sweep

#: columns that measure time, not the run
TIMES = {"wall_time_s", "build_time_s", "run_time_s"}

#: 16 runs of about a second each (300 s at 1 kHz): long enough to kill things while they run
#: (at 30 s, 0.1 s a run on a quiet machine, the sweep could end before the kill)
LONG = """experiment: ch7_pid_test1
set: {duration: 300.0}
random:
  samples: 16
  seed: 3
  keys:
    plant.link_masses_kg.link2: {uniform: [1.24, 2.76]}
batch_size: 3
"""

#: 8 short runs; run 5's plant step makes it take minutes (SLOW_STEP) or not (1e-4)
SHORT = """experiment: ch7_pid_test1
set: {duration: 0.5}
grid:
  plant_step_s: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, STEP, 1.0e-4, 1.0e-4]
  plant.link_masses_kg.link2: [2.0]
batch_size: BATCH
"""
SLOW_STEP = "1.0e-9"  # 5e8 plant steps: minutes


def _short(step: str, batch: int) -> str:
    return SHORT.replace("STEP", step).replace("BATCH", str(batch))


def _write(folder: Path, text: str) -> Path:
    path = folder / "sweep_faults.yaml"
    path.write_text(text)
    return path


def _rows(folder: Path) -> list[dict]:
    try:
        return pq.read_table(folder / "runs.parquet").to_pylist()
    except (OSError, ValueError):  # not written yet
        return []


def _same_run(a: dict, b: dict) -> bool:
    keys = (set(a) | set(b)) - TIMES
    return all(a.get(k) == b.get(k) or (a.get(k) != a.get(k) and b.get(k) != b.get(k)) for k in keys)  # NaN == NaN


def _check(rows: list[dict], clean: dict[int, dict], failed: dict[int, str] | None = None) -> None:
    """Every run exactly once; a clean run's values, or a failed row with the given message part."""
    failed = failed or {}
    assert sorted(r["run"] for r in rows) == sorted(clean)
    for row in rows:
        if row["run"] in failed:
            assert row["status"] == "failed" and failed[row["run"]] in row["message"], row
        else:
            assert _same_run(row, clean[row["run"]]), row["run"]


def _client(path: Path, out: Path, address: str, *args: str) -> subprocess.Popen:
    """``tarek sweep`` against the cluster, as its own process."""
    command = [sys.executable, "-m", "tarek.apps.cli", "sweep", str(path), "--out", str(out), "--scheduler", address]
    return subprocess.Popen(
        [*command, "--no-plots", "--quiet", *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


@pytest.fixture(scope="module")
def clean_long(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clean-long")
    _, out = sweep(_write(folder, LONG), folder / "out", workers=2, plots=False, progress=False)
    return {r["run"]: r for r in _rows(out)}


@pytest.fixture(scope="module")
def clean_short(tmp_path_factory):
    """The short sweep with an ordinary run 5: the other runs are the same runs as with a slow one."""
    folder = tmp_path_factory.mktemp("clean-short")
    _, out = sweep(_write(folder, _short("1.0e-4", 8)), folder / "out", workers=2, plots=False, progress=False)
    return {r["run"]: r for r in _rows(out)}


@pytest.fixture
def cluster(tmp_path):
    cluster = DaskCluster(tmp_path)
    yield cluster
    cluster.close()


@pytest.mark.slow
def test_losing_the_only_worker_and_every_worker_that_held_the_code_keeps_every_row(tmp_path, cluster, clean_long):
    """Before: the client scattered the code to one worker; when it died the client died
    (FutureCancelledError) with 0 rows saved."""
    path, out = _write(tmp_path, LONG), tmp_path / "out"
    cluster.add_worker("w0")
    client = _client(path, out, cluster.address)
    wait_until(lambda: len(_rows(out)) >= 2, 120, "two saved rows")
    cluster.kill_worker("w0")  # the only worker, while it runs a batch
    assert client.poll() is None
    cluster.add_worker("w1")  # joins later: gets the code from the scheduler
    cluster.add_worker("w2")
    seen = len(_rows(out))
    assert seen < len(clean_long), "the sweep ended before the kill: make its runs longer"
    wait_until(lambda: len(_rows(out)) > seen, 120, "a row from the new workers")
    cluster.kill_worker("w1")
    cluster.add_worker("w3")
    _, err = client.communicate(timeout=300)
    assert client.returncode == 0, err
    _check(_rows(out), clean_long)


@pytest.mark.slow
def test_sigkill_the_client_at_random_moments_then_resume(tmp_path, cluster, clean_long):
    path, out = _write(tmp_path, LONG), tmp_path / "out"
    cluster.add_worker("w0")
    cluster.add_worker("w1")
    rng = random.Random(7)
    for _ in range(3):
        before = len(_rows(out))
        client = _client(path, out, cluster.address)
        wait_until(lambda b=before, c=client: len(_rows(out)) > b or c.poll() is not None, 120, "a new row")
        deadline = rng.uniform(0.0, 2.5)  # then a random moment: mid-run, mid-write, or after the end
        try:
            client.wait(timeout=deadline)
        except subprocess.TimeoutExpired:
            client.send_signal(signal.SIGKILL)
        client.wait(timeout=60)
        assert len(_rows(out)) >= before  # a kill never loses saved rows, nor leaves a broken table
    client = _client(path, out, cluster.address)
    _, err = client.communicate(timeout=300)
    assert client.returncode == 0, err
    _check(_rows(out), clean_long)


def test_rows_are_saved_while_a_long_run_of_their_batch_is_outstanding(tmp_path, cluster, clean_short):
    """One batch of 8 on one worker: runs 0-4 end, then run 5 takes minutes. Before: the table
    was written only when a task ended: 0 rows saved while run 5 ran."""
    path, out = _write(tmp_path, _short(SLOW_STEP, 8)), tmp_path / "out"
    cluster.add_worker("w0")
    client = _client(path, out, cluster.address)
    wait_until(lambda: len(_rows(out)) == 5 or client.poll() is not None, 120, "the rows of runs 0-4")
    assert client.poll() is None  # run 5 still runs
    client.send_signal(signal.SIGINT)
    _, err = client.communicate(timeout=60)
    assert client.returncode == 130, err
    _check(_rows(out), {k: v for k, v in clean_short.items() if k < 5})


def test_a_run_over_its_time_limit_is_a_failed_row_and_the_sweep_goes_on(tmp_path, cluster, clean_short):
    """Before: no limit; run 5 held the sweep for 86 s. Now: a failed row after --run-timeout, its
    worker restarted, the rest of its batch run again."""
    path, out = _write(tmp_path, _short(SLOW_STEP, 4)), tmp_path / "out"  # run 5 in the middle of batch 4..7
    cluster.add_worker("w0")
    client = _client(path, out, cluster.address, "--run-timeout", "4")
    _, err = client.communicate(timeout=300)
    assert client.returncode == 0, err
    limit = "ran longer than its time limit of 4 s (--run-timeout); its worker was restarted"
    _check(_rows(out), clean_short, {5: limit})


@pytest.mark.slow
def test_a_run_over_its_workers_memory_limit_is_a_failed_row_and_resume_skips_it(tmp_path):
    """Run 2 records 5e6 samples (GBs); its worker's nanny kills the worker at 95 % of
    --memory-limit. Before: the first kill lost the code: FutureCancelledError, 0 rows saved.
    The scheduler here allows 1 failure: run 2 is tried on 2 workers, then failed."""
    text = """experiment: ch7_pid_test1
grid:
  duration: [2.0, 2.0, 5000.0, 2.0, 2.0]
batch_size: 2
"""
    cluster = DaskCluster(tmp_path, scheduler_env={"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"})
    try:
        cluster.add_worker("w0", "--memory-limit", "450MB")
        path, out = _write(tmp_path, text), tmp_path / "out"
        client = _client(path, out, cluster.address)
        _, err = client.communicate(timeout=600)
        assert client.returncode == 0, err
        clean_folder = tmp_path / "clean"
        clean_folder.mkdir()
        clean_path = _write(clean_folder, text.replace("5000.0", "2.0"))
        _, clean = sweep(clean_path, clean_folder / "out", workers=1, plots=False, progress=False)
        expected = {r["run"]: r for r in _rows(clean) if r["run"] != 2}
        expected[2] = {}
        _check(_rows(out), expected, {2: "its worker was lost 2 times while running this run"})
        again = _client(path, out, cluster.address)
        _, err = again.communicate(timeout=120)
        assert again.returncode == 0 and "resuming: 5 of 5 runs" in err, err
    finally:
        cluster.close()


def test_a_damaged_table_is_one_clear_error(tmp_path, capsys):
    """Before: an ArrowInvalid traceback."""
    path, out = _write(tmp_path, LONG), tmp_path / "out"
    out.mkdir()
    (out / "runs.parquet").write_bytes(b"PAR1 not a table")
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("tarek: error: ")
    assert "runs.parquet: not a readable table of runs" in err and "move it aside" in err


def test_a_scheduler_without_workers_is_said_at_once_and_an_error_after_the_wait(
    tmp_path, cluster, capsys, monkeypatch
):
    """Before: silence, then a TimeoutError traceback after 60 s."""
    monkeypatch.setattr(runner, "WORKER_WAIT_S", 1.0)
    path = _write(tmp_path, LONG)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", cluster.address, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == f"tarek: waiting for workers at {cluster.address} (up to 1 s) ..."
    assert err[1].startswith(f"tarek: error: --scheduler {cluster.address}: no worker joined within 1 s")
    assert len(err) == 2


def test_run_timeout_must_be_positive(tmp_path, capsys):
    assert main(["sweep", str(_write(tmp_path, LONG)), "--run-timeout", "0"]) == 2
    assert "--run-timeout must be a number of seconds > 0, got 0.0" in capsys.readouterr().err
