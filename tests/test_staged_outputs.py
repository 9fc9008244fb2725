"""`tarek animate -o`, `tarek identify` and `tarek reproduce` replace their output as a whole, as
`tarek run` does (tarek/outputs/run_folder.py): killed at random moments, each leaves the earlier output
or the new one, never a truncated file or new files beside old ones; the next command finishes
or removes what a killed one left. Also: the lock file exists only while a command runs, and an
output that cannot be written is one error naming the folder that cannot be written."""

import contextlib
import json
import random
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from tarek.apps.cli import main

TAREK = [sys.executable, "-m", "tarek.apps.cli"]


def _files(folder: Path, skip_keys=()) -> dict[str, object]:
    """Every file below ``folder`` (hidden ones too) by relative path; JSON without ``skip_keys``."""
    out: dict[str, object] = {}
    for file in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = str(file.relative_to(folder))
        if file.suffix == ".json" and skip_keys:
            out[name] = {k: v for k, v in json.loads(file.read_text()).items() if k not in skip_keys}
        else:
            out[name] = file.read_bytes()
    return out


def _kill_at_random_moments(command, reset, snapshot, old, new, kills: int, rng: random.Random):
    """Run ``command`` ``kills`` times over the old output (``reset()`` puts it back), each time
    killed after a multiple of the time a whole run takes (measured first; its output is the new
    one if ``new`` is None): the first kill at 0.1 (early: the old output must be there), the second
    at 3 (the run has ended: the new one), the others at 0.3 to 1.2 (uniform; a run slower than the
    measured one may still be writing at 1.2). Count what the output then holds: the old one, the
    new one or a mix (anything else). The first two make the counts of old and new at least 1 on
    any machine (timing alone made them flaky: a reproduce run faster than the measured one left
    three kills that all came after its end). Returns the counts and the new output."""
    reset()
    start = time.monotonic()
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    whole = time.monotonic() - start
    if new is None:
        new = snapshot()
    assert old != new and snapshot() == new, "an uninterrupted run does not give the new output"
    outcomes: Counter = Counter()
    assert kills >= 2, "the first two kills are the early and the late one"
    for k in range(kills):
        reset()
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        moment = 0.1 if k == 0 else 3.0 if k == 1 else rng.uniform(0.3, 1.2)
        try:
            proc.wait(timeout=moment * whole)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        now = snapshot()
        outcomes["old" if now == old else "new" if now == new else "mixed"] += 1
    return outcomes, new


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# -- tarek animate -o F --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runs")
    for name, duration in (("old", "0.3"), ("new", "0.6")):
        assert (
            main(
                [
                    "run",
                    "ch7_pid_test1",
                    "--out",
                    str(tmp / name),
                    "--quiet",
                    "--no-plots",
                    "--set",
                    f"duration={duration}",
                ]
            )
            == 0
        )
        assert main(["animate", str(tmp / name), "-o", str(tmp / f"{name}.html")]) == 0
    return tmp


def _animate_kills(tmp_path, two_runs, kills, seed) -> Counter:
    old, new = (two_runs / "old.html").read_bytes(), (two_runs / "new.html").read_bytes()
    target = tmp_path / "page.html"
    outcomes, _ = _kill_at_random_moments(
        [*TAREK, "animate", str(two_runs / "new"), "-o", str(target)],
        lambda: target.write_bytes(old),
        lambda: target.read_bytes() if target.exists() else b"(missing)",
        old,
        new,
        kills,
        random.Random(seed),
    )
    assert main(["animate", str(two_runs / "new"), "-o", str(target)]) == 0  # removes what killed ones left
    assert target.read_bytes() == new and sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]
    return outcomes


def test_a_killed_animate_leaves_the_old_page_or_the_new(tmp_path, two_runs):
    outcomes = _animate_kills(tmp_path, two_runs, 4, 1)
    assert outcomes["mixed"] == 0 and outcomes["old"] >= 1, outcomes


@pytest.mark.slow
def test_many_random_kills_of_animate(tmp_path, two_runs):
    outcomes = _animate_kills(tmp_path, two_runs, 30, 2)
    print(dict(outcomes))
    assert outcomes["mixed"] == 0 and outcomes["old"] >= 5 and outcomes["new"] >= 1, outcomes


def test_animate_into_its_run_folder_leaves_no_lock_and_the_folder_stays_a_run(tmp_path, two_runs, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(two_runs / "new", run)
    assert main(["animate", str(run)]) == 0
    listing = ["animation.html", "config.yaml", "robot", "summary.json", "timeseries.csv"]
    assert sorted(p.name for p in run.iterdir()) == listing
    # what a killed animate leaves in the run folder does not make tarek run refuse the folder
    (run / ".animation.html.tmp-99999").mkdir()
    (run / ".animation.html.lock").write_text("99999\n")
    assert main(["run", "ch7_pid_test1", "--out", str(run), "--quiet", "--no-plots", "--set", "duration=0.3"]) == 0
    assert main(["animate", str(run), "-o", str(run)]) == 2
    assert f"-o {run}: is a folder" in capsys.readouterr().err


# -- tarek identify ------------------------------------------------------------------------------

IDENTIFY = ["identify", "identify_two_link", "--quiet"]
NEW_IDENTIFICATION = ["--set", "simulation.torque_noise_nm=0.2"]


def _identify_kills(tmp_path, kills, seed, plots=True) -> Counter:
    import shutil

    identify = IDENTIFY if plots else [*IDENTIFY, "--no-plots"]
    old_dir, out = tmp_path / "old", tmp_path / "out"
    assert main([*identify, "--out", str(old_dir)]) == 0
    skip = ("timings_s",)
    old = _files(old_dir, skip)
    command = [*TAREK, *identify, "--out", str(out), *NEW_IDENTIFICATION]
    outcomes, new = _kill_at_random_moments(
        command,
        lambda: (shutil.rmtree(out, ignore_errors=True), shutil.copytree(old_dir, out)),
        lambda: _files(out, skip),
        old,
        None,
        kills,
        random.Random(seed),
    )
    assert main([*identify, "--out", str(out), *NEW_IDENTIFICATION]) == 0  # removes what killed ones left
    assert _files(out, skip) == new and _hidden(tmp_path) == []
    assert new["identified.urdf"] != old["identified.urdf"] and new.keys() == old.keys()
    return outcomes


def test_a_killed_identify_leaves_the_old_identification_or_the_new(tmp_path):
    outcomes = _identify_kills(tmp_path, 2, 3, plots=False)
    assert outcomes["mixed"] == 0, outcomes


@pytest.mark.slow
def test_many_random_kills_of_identify(tmp_path):
    outcomes = _identify_kills(tmp_path, 12, 4)
    print(dict(outcomes))
    assert outcomes["mixed"] == 0 and outcomes["old"] >= 2 and outcomes["new"] >= 1, outcomes


def test_identify_refuses_a_folder_of_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main([*IDENTIFY, "--out", str(tmp_path)]) == 2
    assert "holds files a run does not write (notes.txt)" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# -- tarek reproduce -----------------------------------------------------------------------------

#: tarek reproduce with one figure folder (5 plots) and a one-line report (the real one runs 20
#: configs, 50 s): the same staging and swap of several entries, in 6 s; argv[1] is the output
#: folder, argv[2] the runs' duration
SMALL_REPRODUCE = """
import sys
import tarek.apps.reproduction as r
from tarek.config.build import load_experiment

r.PID_CONFIGS, r.MAIN_CONFIGS, r.CH9_CONFIGS, r.RATES_HZ = [], ["ch7_pid_test1"], [], []
r.load_experiment = lambda config, overrides: load_experiment(config, [*overrides, "duration=" + sys.argv[2]])
r._report = lambda runs, rates, exact: "report of %s s runs\\n" % sys.argv[2]
r.reproduce(__import__("pathlib").Path(sys.argv[1]), progress=False)
"""


def _reproduce_kills(tmp_path, command, kills, seed) -> Counter:
    """Kill ``command(out)`` (a reproduce into ``out``) over an earlier report whose figures are
    half other images; the new report and figures are what an uninterrupted run writes."""
    import shutil

    old_dir, new_dir, out = tmp_path / "old", tmp_path / "new", tmp_path / "out"
    subprocess.run(command(new_dir), check=True, capture_output=True, timeout=600)
    shutil.copytree(new_dir, old_dir)
    report = old_dir / "reproduction.md"
    report.write_text(report.read_text() + "(the earlier report)\n")
    for png in sorted((old_dir / "figures").rglob("*.png"))[::2]:
        png.write_bytes(b"an earlier figure")
    old, new = _files(old_dir), _files(new_dir)

    def reset():
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(old_dir, out)
        (out / "figures" / "other.png").write_bytes(b"not reproduce's")  # e.g. docs/figures/robustness_*.png
        (out / "notes.md").write_text("mine")  # e.g. docs/configuration.md

    def snapshot():  # the report and its figures; not what a killed run left (hidden, removed by the next)
        now = _files(out)
        assert now.pop("figures/other.png") == b"not reproduce's" and now.pop("notes.md") == b"mine"
        return {k: v for k, v in now.items() if not k.startswith(".")}

    outcomes, _ = _kill_at_random_moments(command(out), reset, snapshot, old, new, kills, random.Random(seed))
    subprocess.run(command(out), check=True, capture_output=True, timeout=600)  # removes what killed ones left
    assert snapshot() == new and _hidden(out) == []
    return outcomes


def test_a_killed_reproduce_leaves_the_old_report_with_its_figures_or_the_new(tmp_path):
    small = tmp_path / "small_reproduce.py"
    small.write_text(SMALL_REPRODUCE)
    outcomes = _reproduce_kills(tmp_path, lambda out: [sys.executable, str(small), str(out), "1.0"], 2, 5)
    assert outcomes["mixed"] == 0, outcomes


@pytest.mark.slow
def test_random_kills_of_the_real_reproduce(tmp_path):
    outcomes = _reproduce_kills(tmp_path, lambda out: [*TAREK, "reproduce", "--out", str(out)], 3, 6)
    print(dict(outcomes))
    assert outcomes["mixed"] == 0 and outcomes["old"] >= 1, outcomes


# -- the mechanism: a kill during the swaps, locks, unwritable folders ---------------------------


@pytest.mark.parametrize("exchange", [True, False])
def test_a_commit_killed_between_its_swaps_is_finished_by_the_next_command(tmp_path, monkeypatch, exchange):
    """The renames after the commit point are interrupted (the process dies after k of them, with
    and without renameat2); the next command into the output swaps in the rest before it starts."""
    import os

    import tarek.outputs.run_folder as run_folder

    if not exchange:
        monkeypatch.setattr(run_folder, "_exchange", lambda a, b: False)
    entries = ["figures/a", "figures/b", "report.md"]
    total = 4 if exchange else 8  # the commit's rename, then per entry a swap or a rename (or two)
    for stop in range(total + 1):
        out = tmp_path / f"out{stop}"
        (out / "figures" / "a").mkdir(parents=True)
        (out / "figures" / "a" / "x.png").write_text("old a")
        (out / "report.md").write_text("old report")  # figures/b is new
        output = run_folder.StagedOutput(out, "rep", entries).lock()
        (output.root / "figures" / "a").mkdir(parents=True)
        (output.root / "figures" / "a" / "x.png").write_text("new a")
        (output.root / "figures" / "b").mkdir()
        (output.root / "report.md").write_text("new report")
        real_rename, real_exchange, done = os.rename, run_folder._exchange, []

        class Killed(Exception):
            pass

        def counted(call, done=done, stop=stop):
            def wrapper(*args):
                if len(done) == stop:
                    raise Killed
                done.append(args)
                return call(*args)

            return wrapper

        monkeypatch.setattr(run_folder.os, "rename", counted(real_rename))
        monkeypatch.setattr(run_folder, "_exchange", counted(real_exchange))
        with pytest.raises(Killed) if stop < total else contextlib.nullcontext():
            output.commit()
        monkeypatch.setattr(run_folder.os, "rename", real_rename)
        monkeypatch.setattr(run_folder, "_exchange", real_exchange)
        os.close(output._fd)  # the killed process's lock is gone with it (its file stays)
        output._fd = None
        committed = bool(done)  # the first rename is the commit point
        with run_folder.StagedOutput(out, "rep", entries):
            pass
        state = {k: v for k, v in _files(out).items()}
        if committed:
            assert state == {"figures/a/x.png": b"new a", "report.md": b"new report"}, stop
            assert (out / "figures" / "b").is_dir()
        else:
            assert state == {"figures/a/x.png": b"old a", "report.md": b"old report"}, stop
        assert _hidden(out) == [], (stop, _hidden(out))


def test_a_refused_config_and_a_finished_run_leave_no_lock_file(tmp_path, capsys):
    out = tmp_path / "results" / "x"
    assert main(["run", "ch7_pid_test1", "--out", str(out), "--set", "controller.kq=1", "--quiet"]) == 2
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == []
    assert main(["run", "ch7_pid_test1", "--out", str(out), "--set", "duration=0.05", "--quiet", "--no-plots"]) == 0
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["x"]
    capsys.readouterr()


def test_a_lock_file_removed_by_its_holder_is_not_what_a_second_command_holds(tmp_path, monkeypatch):
    """A command that opened the lock file before its holder removed it can lock the removed file:
    it must see that and lock the file at the path, or two commands could hold the output at once."""
    import os

    import tarek.outputs.run_folder as run_folder

    first = run_folder.RunFolder(tmp_path / "out").lock()
    stale = os.open(tmp_path / ".out.lock", os.O_RDWR)  # the second command's open, before the release
    first.release()
    assert not (tmp_path / ".out.lock").exists()
    real_open, opened = os.open, []

    def open_stale_first(path, *args):
        if str(path).endswith(".out.lock") and not opened:
            opened.append(path)
            return stale
        return real_open(path, *args)

    monkeypatch.setattr(run_folder.os, "open", open_stale_first)
    with run_folder.RunFolder(tmp_path / "out") as second:
        monkeypatch.undo()
        assert opened and (tmp_path / ".out.lock").exists()
        third = subprocess.run(
            [*TAREK, "run", "ch7_pid_test1", "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True
        )
        assert third.returncode == 2 and f"(pid {os.getpid()})" in third.stderr, third.stderr
        assert second.staging.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "where"),
    [
        (["run", "ch7_pid_test1", "--out", "/proc/tarek-out/below"], "/proc"),
        (["run", "ch7_pid_test1", "--out", "/proc/tarek-out"], "/proc"),
        (["cosim", "ch7_pid_test1", "--out", "/proc/self/tarek/out"], "/proc/self"),
        (["animate", "{run}", "-o", "/proc/x.html"], "/proc"),
        (["identify", "identify_two_link", "--out", "/proc/a/b"], "/proc"),
        (["reproduce", "--out", "/proc/docs"], "/proc"),
        (["sweep", "sweep_ch7_payload", "--out", "/proc/s"], "/proc"),
    ],
)
def test_an_output_that_cannot_be_written_names_the_folder(capsys, two_runs, args, where):
    args = [a.format(run=two_runs / "old") for a in args]
    option, out = args[-2:]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"tarek: error: {option} {out}: cannot write in {where} (") and err.count("\n") == 1, err
