"""`tarek run` replaces its output folder as a whole and holds it locked while it runs: a run
killed at any moment leaves the earlier run's folder or its own, never a mix; a second run into
the same folder is refused at once. The same mechanism for the outputs of `tarek animate -o`,
`tarek identify` and `tarek reproduce`: tests/test_staged_outputs.py."""

import json
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tarek.apps.cli import main

OLD = ["--set", "duration=0.4"]
NEW = ["--set", "duration=0.6", "--set", "seed=3"]  # plots on: the writing takes a while
RUN = [sys.executable, "-m", "tarek.apps.cli", "run", "ch7_pid_test1"]
#: summary.json keys that differ between two runs of the same config (timings)
TIMINGS = ("wall_time_s", "build_time_s")


def _contents(folder: Path) -> dict[str, bytes | dict]:
    """Every file of a run folder (robot/ too), summary.json without its timings."""
    out: dict[str, bytes | dict] = {}
    for file in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = file.relative_to(folder).as_posix()
        if name == "summary.json":
            out[name] = {k: v for k, v in json.loads(file.read_text()).items() if k not in TIMINGS}
        else:
            out[name] = file.read_bytes()
    return out


def _staged(out: Path) -> list[Path]:
    """The folder a run into ``out`` is writing (in its staging folder ``.out.tmp-<pid>``)."""
    return [root / out.name for root in out.parent.glob(f".{out.name}.tmp-*")]


def _wait(proc: subprocess.Popen, ready, timeout: float = 120) -> bool:
    """Poll until ``ready()`` (an event of the run: a file appearing) or the process ends."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if ready():
            return True
        time.sleep(0.002)
    return False


#: moments to kill at: the staging folder appears (the lock is held), then each file in it
EVENTS = {
    "locked": lambda staging: True,
    "summary written": lambda staging: (staging / "summary.json").exists(),
    "time series written": lambda staging: (staging / "config.yaml").exists(),
    "plots being written": lambda staging: any(staging.glob("*.png")),
    "last plot written": lambda staging: (staging / "torques.png").exists(),
}


def _kill_during_a_rewrite(tmp_path: Path, kills: int, rng: random.Random, jitter: float) -> dict[str, int]:
    """Kill runs rewriting a folder with an earlier run at each event in turn (and a random 0 to
    ``jitter`` s after); count what the folder then held: the old run, the new run (or a mix)."""
    old_dir, new_dir, out = tmp_path / "old", tmp_path / "new", tmp_path / "out"
    for folder, values in ((old_dir, OLD), (new_dir, NEW)):
        assert main(["run", "ch7_pid_test1", "--out", str(folder), "--quiet", *values]) == 0
    old, new = _contents(old_dir), _contents(new_dir)
    assert old != new and "torques.png" in new
    outcomes = {"old": 0, "new": 0, "mixed": 0}
    for k in range(kills):
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(old_dir, out)
        event = list(EVENTS)[k % len(EVENTS)]
        proc = subprocess.Popen([*RUN, "--out", str(out), "--quiet", *NEW], stderr=subprocess.DEVNULL)
        hit = _wait(proc, lambda ready=EVENTS[event]: any(ready(s) for s in _staged(out)))
        assert hit, event
        time.sleep(rng.uniform(0, jitter))
        proc.kill()
        proc.wait()
        now = _contents(out)
        outcome = "old" if now == old else "new" if now == new else "mixed"
        outcomes[outcome] += 1
        assert outcome != "mixed", (event, hit, sorted(now))
    # the next run takes the lock a killed one held, removes what they left and writes
    assert main(["run", "ch7_pid_test1", "--out", str(out), "--quiet", *NEW]) == 0
    assert _contents(out) == new and sorted(p.name for p in tmp_path.iterdir()) == ["new", "old", "out"]
    return outcomes


def test_a_run_killed_while_rewriting_a_folder_leaves_the_old_run_or_the_new(tmp_path):
    outcomes = _kill_during_a_rewrite(tmp_path, 3, random.Random(1), 0.01)  # locked, summary, time series written
    assert outcomes["old"] == 3  # every kill before the rename left the old run


@pytest.mark.slow
def test_many_random_kills_during_a_rewrite(tmp_path):
    outcomes = _kill_during_a_rewrite(tmp_path, 25, random.Random(2), 0.5)
    print(outcomes)
    assert outcomes["old"] >= 5 and outcomes["new"] >= 1


def test_a_second_run_into_a_locked_folder_fails_at_once(tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen([*RUN, "--out", str(out), "--quiet", *NEW], stderr=subprocess.PIPE)
    try:
        assert _wait(first, lambda: bool(_staged(out)))
        first.send_signal(signal.SIGSTOP)  # holds the lock, stopped: the second run cannot race past it
        assert _staged(out), "the first run finished before it could be stopped"
        second = subprocess.run([*RUN, "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=120)
        assert second.returncode == 2
        assert second.stderr == f"tarek: error: {out} is being written by another tarek run (pid {first.pid})\n"
    finally:
        first.send_signal(signal.SIGCONT)
    assert first.wait(timeout=300) == 0, first.stderr.read().decode()[-2000:]
    assert json.loads((out / "summary.json").read_text())["steps"] == 600


def test_a_folder_holding_other_files_or_the_working_folder_is_not_replaced(tmp_path, capsys, monkeypatch):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["run", "ch7_pid_test1", "--out", str(tmp_path), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds files a run does not write (notes.txt)" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path / "empty")
    assert main(["run", "ch7_pid_test1", "--out", ".", "--quiet", "--no-plots"]) == 2
    assert "--out .: is the working folder or holds it" in capsys.readouterr().err


def test_the_default_folder_of_a_run_with_overrides_names_their_values(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    folders = []
    for values in ([], ["duration=0.2"], ["duration=0.20"], ["duration=0.3"], ["duration=6.28"]):
        sets = [a for v in values for a in ("--set", v)]
        assert main(["run", "ch7_pid_test1", "--quiet", "--no-plots", *sets]) == 0
        folders.append(capsys.readouterr().err.split(" -> ")[1].strip())
    base, a, same_a, b, as_written = folders
    assert base == "results/ch7_pid_test1" == as_written  # duration: 6.28 is the file's own value
    assert a == same_a != b and a.startswith("results/ch7_pid_test1-") and len(a) == len(base) + 9
    for folder, duration in ((a, 0.2), (b, 0.3), (base, 6.28)):
        assert json.loads(Path(folder, "summary.json").read_text())["duration_s"] == pytest.approx(duration)


def test_without_an_atomic_exchange_a_commit_renames_twice_and_leaves_only_the_folder(tmp_path, monkeypatch):
    """Where renameat2 cannot swap, commit renames the old folder away, then the new one in (a run
    killed between the two: tests/test_staged_outputs.py); nothing else is left, not the lock."""
    import tarek.outputs.run_folder as run_folder

    monkeypatch.setattr(run_folder, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("old")
    with run_folder.RunFolder(out) as folder:
        (folder.staging / "summary.json").write_text("new")
        assert folder.commit() == out
    assert (out / "summary.json").read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
