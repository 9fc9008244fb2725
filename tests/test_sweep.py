"""``tarek sweep``: runs equal ``tarek run --set`` bit for bit, on a LocalCluster and on a real
``dask scheduler`` with two ``dask worker`` processes that have no compiler and an empty cache;
resume, failed runs as rows, and one clear error for a bad sweep before any run."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from dask_cluster import wait_until

from tarek.apps.cli import main
from tarek.config import format_override
from tarek.errors import ConfigError
from tarek.outputs.summary import Summary
from tarek.sweep import load_sweep, sweep
from tarek.sweep.report import format_report
from tarek.sweep.worker import row_of

#: columns that measure time, not the run
TIMES = {"wall_time_s", "build_time_s", "run_time_s"}

SMALL = """description: a small sweep for the tests
experiment: [ch7_pid_test1, ch7_smc_payload]
set: {duration: 0.3}
batch_size: 4
grid:
  controller.torque_limit_nm: [null, 60]
random:
  samples: 2
  seed: 4
  keys:
    plant.link_masses_kg.link2: {uniform: [1.24, 2.76]}
    seed: {integers: [0, 1000]}
    measurement.position_noise_deg: {choice: [0.0, 0.001]}
"""


def _write(folder: Path, text: str, name: str = "sweep_test.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _rows(folder: Path) -> list[dict]:
    return pq.read_table(folder / "runs.parquet").to_pylist()


def _same_run(a: dict, b: dict) -> bool:
    keys = (set(a) | set(b)) - TIMES
    return all(a.get(k) == b.get(k) or (a.get(k) != a.get(k) and b.get(k) != b.get(k)) for k in keys)  # NaN == NaN


@pytest.fixture(scope="module")
def local_result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    summary, out = sweep(_write(folder, SMALL), folder / "out", workers=2, plots=True, progress=False)
    return folder, summary, out


def test_a_local_sweep_equals_sequential_tarek_runs_bit_for_bit(local_result, tmp_path):
    folder, summary, out = local_result
    rows = _rows(out)
    assert summary["complete"] and summary["finished"] == len(rows) == 8
    assert {r["status"] for r in rows} == {"ok"}
    definition = load_sweep(folder / "sweep_test.yaml")
    # the torque limit is structure (null: no limit in the generated code): the client built the second
    # structure on demand, after a worker asked for it
    for row in rows:
        run = definition.runs[row["run"]]
        overrides = [format_override(k, v) for k, v in definition.overrides(run)]
        target = tmp_path / f"run{run.index}"
        args = ["run", run.experiment, "--out", str(target), "--no-plots", "--quiet"]
        assert main(args + [a for o in overrides for a in ("--set", o)]) == 0
        alone = row_of(Summary.from_dict(json.loads((target / "summary.json").read_text())))
        assert _same_run({k: v for k, v in row.items() if k in alone}, alone), run
        assert {k: row[k] for k in definition.varied_keys} == run.values


def test_the_terminal_report_gives_each_experiment_its_own_percentiles(local_result):
    """Two experiments (a PID and an SMC with a payload) are reported one below the other, not
    pooled into one set of percentiles."""
    _, summary, out = local_result
    report = format_report(summary, out).splitlines()
    assert "ch7_pid_test1:" in report and "ch7_smc_payload:" in report
    pid = report.index("ch7_pid_test1:")
    p50 = summary["percentiles"]["max_abs_position_error_deg[1]"]["experiment"]["ch7_pid_test1"]["p50"]
    assert f"p50 {p50:.4g}" in report[pid + 1]


def test_sweep_json_and_plots(local_result):
    _, summary, out = local_result
    written = json.loads((out / "sweep.json").read_text())
    assert written["runs"] == 8 and written["runs_per_s"] > 0 and written["workers"] == 2
    torque = written["percentiles"]["max_abs_torque_nm[1]"]
    assert set(torque) == {"all", "experiment", "controller.torque_limit_nm"}
    assert set(torque["experiment"]) == {"ch7_pid_test1", "ch7_smc_payload"}
    limited = torque["controller.torque_limit_nm"]["60"]
    assert limited["n"] == 4 and limited["max"] <= 60.0
    assert torque["all"]["p5"] <= torque["all"]["p50"] <= torque["all"]["p95"] <= torque["all"]["max"]
    plots = {p.name for p in (out / "plots").iterdir()}
    assert {"histograms.png", "vs_plant_link_masses_kg_link2.png", "vs_seed.png"} <= plots


def test_resume_skips_finished_runs_and_a_changed_sweep_is_refused(local_result, tmp_path):
    folder, _, out = local_result
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    table = pq.read_table(copy / "runs.parquet")
    pq.write_table(table.slice(0, 5), copy / "runs.parquet")  # as if interrupted after 5 runs
    summary, _ = sweep(folder / "sweep_test.yaml", copy, workers=1, plots=False, progress=False)
    assert summary["kept_from_before"] == 5 and summary["runs_this_session"] == 3
    again = {r["run"]: r for r in _rows(copy)}
    for row in _rows(out):
        assert _same_run(row, again[row["run"]])
    summary, _ = sweep(folder / "sweep_test.yaml", copy, workers=1, plots=False, progress=False)
    assert summary["runs_this_session"] == 0 and summary["complete"]
    assert [s["runs"] for s in summary["sessions"]] == [8, 3]  # the copied session, then the resumed one
    changed = _write(tmp_path, SMALL.replace("seed: 4", "seed: 5"), "sweep_test.yaml")
    with pytest.raises(Exception, match="holds the runs of another sweep"):
        sweep(changed, copy, workers=1, plots=False, progress=False)


def test_diverging_and_invalid_runs_are_rows_with_their_status(tmp_path):
    text = """experiment: ch7_pid_test1
set: {duration: 0.2}
grid:
  divergence.max_position_error_deg: [45, 1.0e-9]
  controller.kp: [100, [100, 100, 100]]
"""
    summary, out = sweep(_write(tmp_path, text), tmp_path / "out", workers=1, plots=False, progress=False)
    rows = {r["run"]: r for r in _rows(out)}
    assert summary["complete"] and len(rows) == 4
    assert rows[0]["status"] == "ok" and rows[0]["message"] == ""
    assert rows[2]["status"] == "diverged" and "exceeds the limit" in rows[2]["message"]
    for k in (1, 3):  # three gains for two joints: only the robot reveals it
        assert rows[k]["status"] == "failed" and "controller.kp: 3 values given" in rows[k]["message"]
    # the report names why runs did not end ok, most frequent first (they were only counted)
    assert [(f["status"], f["runs"], f["first_run"]) for f in summary["failures"]] == [
        ("failed", 2, 1),
        ("diverged", 1, 2),
    ]
    report = format_report(summary, out).splitlines()
    assert any(
        line.startswith("  failed (2 runs, the first 1): ") and "controller.kp: 3 values given" in line
        for line in report
    )
    assert any(line.startswith("  diverged (1 run, the first 2): ") for line in report)


@pytest.mark.parametrize(
    "text, message",
    [
        (
            SMALL.replace("plant.link_masses_kg.link2", "plant.link_mases_kg.link2"),
            r"sweep_test.yaml: random.keys.plant.link_mases_kg.link2: .*unknown key",
        ),
        (
            SMALL.replace("{uniform: [1.24, 2.76]}", "{uniform: [2.76, 1.24]}"),
            r"random.keys.plant.link_masses_kg.link2: .*low 2.76 is above",
        ),
        (
            SMALL.replace("{uniform: [1.24, 2.76]}", "{gauss: [1, 2]}"),
            r"random.keys.plant.link_masses_kg.link2.gauss: unknown key",
        ),
        (
            SMALL.replace("controller.torque_limit_nm: [null, 60]", "controller.torque_limit_nm: [null, -60]"),
            r"run \d+ .* is not a valid experiment: .*torque_limit_nm must be > 0",
        ),
        (SMALL.replace("ch7_pid_test1", "ch7_pid_test0"), r"experiment: config file not found: 'ch7_pid_test0'"),
        (SMALL.replace("set: {duration: 0.3}", "set: {seed: 1}"), r"random.keys.seed: also given in set"),
        (
            SMALL + "workers: 3\n",
            r"workers: unknown key; allowed keys here: batch_size, description, experiment, grid, random, set",
        ),
    ],
)
def test_a_bad_sweep_is_one_clear_error_before_any_run(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        sweep(_write(tmp_path, text), tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_the_same_sweep_on_a_dask_scheduler_with_two_workers_without_a_compiler(local_result, tmp_path):
    """``dask scheduler`` + 2 ``dask worker`` on 127.0.0.1, started here and stopped by their
    process ids. The workers' PATH has no C compiler and their cache is empty: every library and
    the generated dynamics come from the client."""
    folder, _, out = local_result
    port = _free_port()
    bin_dir = Path(sys.executable).parent
    env = {k: v for k, v in os.environ.items() if k not in ("CC", "CXX")}
    env.update(PATH=str(bin_dir), TAREK_CACHE_DIR=str(tmp_path / "worker-cache"))
    scheduler = subprocess.Popen(
        [bin_dir / "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers = [
        subprocess.Popen(
            [
                bin_dir / "dask",
                "worker",
                f"tcp://127.0.0.1:{port}",
                "--nthreads",
                "1",
                "--no-dashboard",
                "--name",
                f"w{i}",
            ],
            env=env,
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for i in range(2)
    ]
    try:
        from distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                with Client(f"tcp://127.0.0.1:{port}", timeout="5s") as client:
                    client.wait_for_workers(2, timeout=60)
                    assert set(client.run(shutil.which, "cc").values()) == {None}
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.5)
        summary, remote = sweep(
            folder / "sweep_test.yaml",
            tmp_path / "out",
            scheduler=f"tcp://127.0.0.1:{port}",
            plots=False,
            progress=False,
        )
        assert summary["complete"] and summary["workers"] == 2 and summary["scheduler"].startswith("tcp://")
        # 2 experiments x with and without a torque limit (structure), a loop and a lane library each: the
        # first of each experiment was built before any task, the other two when a worker asked for them
        assert summary["libraries_built"] == 8
        local = {r["run"]: r for r in _rows(out)}
        rows = _rows(remote)
        assert len(rows) == 8 and {r["status"] for r in rows} == {"ok"}
        for row in rows:
            assert _same_run(row, local[row["run"]])
        assert not (tmp_path / "worker-cache" / "lib").exists()
    finally:
        for process in (*workers, scheduler):
            process.terminate()
        for process in (*workers, scheduler):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


@pytest.mark.slow
def test_ctrl_c_keeps_the_finished_runs_and_the_same_command_resumes(tmp_path):
    text = """experiment: ch7_smfc
random:
  samples: 1500
  seed: 2
  keys:
    plant.link_masses_kg.link2: {uniform: [1.24, 2.76]}
batch_size: 4
"""
    path = _write(tmp_path, text)
    command = [
        sys.executable,
        "-m",
        "tarek.apps.cli",
        "sweep",
        str(path),
        "--out",
        str(tmp_path / "out"),
        "--no-plots",
        "--quiet",
        "--workers",
        "2",
    ]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, start_new_session=True)
    table = tmp_path / "out" / "runs.parquet"
    wait_until(lambda: table.exists() and pq.read_metadata(table).num_rows > 0, 600, "the first saved rows")
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted: keeping the" in err
    kept = _rows(tmp_path / "out")
    assert 0 < len(kept) < 1500
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["complete"] is False
    summary, _ = sweep(path, tmp_path / "out", workers=2, plots=False, progress=False)
    assert summary["kept_from_before"] == len(kept) and summary["complete"]
    assert sorted(r["run"] for r in _rows(tmp_path / "out")) == list(range(1500))


def test_a_row_that_comes_with_the_next_start_is_finished_before_that_run_starts():
    """A worker sends each row with the next run's start (one event per run): the client records
    the row, forgets that run as running and follows the new one; a lone row (a batch's last)
    finishes its run too."""
    from tarek.sweep.tasks import TaskLoop

    class NoScheduler:
        def run_on_scheduler(self, function):
            raise OSError("no scheduler")

    rows: dict[int, dict] = {}
    loop = TaskLoop(NoScheduler(), None, rows, lambda row: rows.update({row["run"]: row}), lambda: None, None, None)
    loop.events.put({"start": 0, "worker": "w"})
    loop._events()
    assert set(loop.running) == {0} and not rows
    loop.events.put({"start": 1, "worker": "w", "rows": [{"run": 0, "status": "ok"}]})
    loop._events()
    assert set(rows) == {0} and set(loop.running) == {1} and loop.starts == {0: 1, 1: 1}
    loop.events.put({"rows": [{"run": 1, "status": "ok"}]})
    loop._events()
    assert set(rows) == {0, 1} and not loop.running and loop.unsaved


def test_a_lost_batch_whose_runs_ran_together_is_sent_again_one_by_one():
    """Runs simulated together all started before their worker was lost: none is blamed, they are
    sent again one by one; a batch where one run alone had started blames that run."""
    from distributed.scheduler import KilledWorker

    from tarek.sweep.spec import Run
    from tarek.sweep.tasks import TaskLoop

    class NoScheduler:
        def run_on_scheduler(self, function):
            raise OSError("no scheduler")

    class Lost:
        status = "error"

        def exception(self):
            return KilledWorker("run_batch", "tcp://w", 3)

    def lost(starts: dict) -> tuple[set, list]:
        rows: dict[int, dict] = {}
        loop = TaskLoop(NoScheduler(), None, rows, lambda row: rows.update({row["run"]: row}), lambda: None, None, None)
        sent: list = []
        loop.submit = lambda runs, together=True: sent.append(([run.index for run in runs], together))  # type: ignore[method-assign]
        future = Lost()
        loop.futures[future] = [Run(i, "ch7_smc", {}) for i in range(3)]
        loop.together.add(future)
        loop.starts.update(starts)
        loop._ended(future)
        return set(rows), sent

    assert lost({0: 4, 1: 4, 2: 4}) == (set(), [([0, 1, 2], False)])
    assert lost({0: 4}) == ({0}, [([1, 2], False)])
