"""The cache: concurrent builds of one entry build it once, killed builds' leftovers are removed,
a build's files are checked before they are committed, a damaged entry is rebuilt with one line,
and a cache or output folder that cannot be written is one ``tarek: error:`` line."""

import errno
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tarek
from tarek.apps.cli import main
from tarek.codegen.compiler import run_build
from tarek.errors import BuildError, StorageError
from tarek.store import build_context
from tarek.store.build_context import BuildContext
from tarek.store.cache import MANIFEST, STALE_AFTER_S, cached_entry, verify_entry

REPO = Path(tarek.__file__).parents[1]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh build context on an empty cache folder (nothing loaded in this process counts)."""
    root = tmp_path / "cache"
    monkeypatch.setattr(build_context, "_current", BuildContext(cache_root=root))
    return root


def _env(cache_root: Path) -> dict[str, str]:
    return {
        **os.environ,
        "TAREK_CACHE_DIR": str(cache_root),
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }


def _wait_for(condition, what: str, timeout: float = 120.0) -> None:
    """Wait until ``condition()`` holds (an event, polled); the timeout only catches a hang."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


_SLOW_BUILD = """
import sys, time
from pathlib import Path
from tarek.store.cache import cached_entry

work = Path(sys.argv[1])

def build(tmp):
    with open(work / "builds", "a") as f:
        f.write("built\\n")
    (work / "started").touch()
    while not (work / "release").exists():  # the test says when the build may finish
        time.sleep(0.01)
    (tmp / "out.txt").write_text("the entry")

folder, built = cached_entry("test", "k", build, ["out.txt"])
print(folder, built, (folder / "out.txt").read_text())
"""


def test_concurrent_processes_build_an_entry_once(tmp_path):
    """Three processes need the same entry: one builds it, the other two wait and say so, and all
    three use that one entry."""
    script = tmp_path / "slow_build.py"
    script.write_text(_SLOW_BUILD)
    env = _env(tmp_path / "cache")

    def start(n: int) -> tuple[subprocess.Popen, Path]:
        err = tmp_path / f"stderr{n}"
        with open(err, "w") as f:
            proc = subprocess.Popen(
                [sys.executable, str(script), str(tmp_path)], env=env, stdout=subprocess.PIPE, stderr=f, text=True
            )
        return proc, err

    first = start(0)
    _wait_for(lambda: (tmp_path / "started").exists(), "the first build to start")
    others = [start(n) for n in (1, 2)]
    waiting = "tarek: waiting for another process building test k"
    for _, err in others:
        _wait_for(lambda err=err: waiting in err.read_text(), "a second process to wait for the lock")
    (tmp_path / "release").touch()
    outputs = []
    for proc, err in (first, *others):
        out, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, err.read_text()
        outputs.append(out.split())
    assert (tmp_path / "builds").read_text() == "built\n"  # built once
    folder = str(tmp_path / "cache" / "test" / "k")
    assert outputs == [
        [folder, "True", "the", "entry"],
        [folder, "False", "the", "entry"],
        [folder, "False", "the", "entry"],
    ]
    assert [err.read_text().count(waiting) for _, err in others] == [1, 1]
    assert first[1].read_text() == ""


def test_a_killed_builds_temporary_folder_is_removed(cache):
    """The next build of a key removes that key's leftover temporary folders, and those of other
    keys older than a day; a recent one of another key (a build that may be running) stays."""
    kind = cache / "test"
    mine, old, recent = kind / ".k-abc123_z", kind / ".other-def456xy", kind / ".other-ghi789xy"
    longer_key = kind / ".k-longer-jkl012ab"  # a temporary folder of key 'k-longer', not of 'k'
    for folder in (mine, old, recent, longer_key):
        folder.mkdir(parents=True)
        (folder / "half-written.o").write_bytes(b"\0" * 10)
    day_ago = time.time() - STALE_AFTER_S - 60
    os.utime(old, (day_ago, day_ago))
    folder, built = cached_entry("test", "k", lambda tmp: (tmp / "out").write_text("x"), ["out"])
    assert built and (folder / "out").read_text() == "x"
    assert not mine.exists() and not old.exists()
    assert recent.exists() and longer_key.exists()


def _write(files: dict[str, bytes]):
    def build(tmp: Path) -> None:
        for name, data in files.items():
            (tmp / name).write_bytes(data)

    return build


@pytest.mark.parametrize(
    ("files", "message"),
    [
        ({"crba_pi.casadi": b"", "aba_pi.casadi": b"x"}, "wrote an empty crba_pi.casadi (a full disk?)"),
        ({"aba_pi.casadi": b"x"}, "did not write crba_pi.casadi"),
    ],
)
def test_an_incomplete_build_is_not_cached(cache, files, message):
    """A 0-byte file (what a full disk leaves) or a missing one fails the build with one line,
    and nothing enters the cache."""
    with pytest.raises(BuildError, match=r"building the cache entry test/k ") as error:
        cached_entry("test", "k", _write(files), ["aba_pi.casadi", "crba_pi.casadi"])
    assert message in str(error.value) and "\n" not in str(error.value)
    assert os.listdir(cache / "test") == [".k.lock"]  # no entry, no temporary folder


def test_an_entry_records_and_checks_its_files(cache):
    """The manifest records every file; a changed byte, size or file is found, and the entry is
    rebuilt with one line naming the file."""
    build = _write({"a.so": b"\x7fELF" + bytes(range(256)), "b.c": b"int x;"})
    folder, built = cached_entry("test", "k", build)
    assert built and verify_entry(folder) is None
    assert cached_entry("test", "k", build) == (folder, False)
    data = bytearray((folder / "a.so").read_bytes())
    data[100] ^= 0x10
    (folder / "a.so").write_bytes(data)
    assert verify_entry(folder) == "a.so: its SHA-256 differs from the recorded one"
    (folder / "a.so").write_bytes(data[:50])
    assert verify_entry(folder) == "a.so: 50 bytes, 260 recorded"
    (folder / "a.so").unlink()
    assert verify_entry(folder) == "a.so: missing"
    (folder / MANIFEST).write_text("{not json")
    assert verify_entry(folder).startswith(f"{MANIFEST}: unreadable")
    (folder / MANIFEST).unlink()
    assert verify_entry(folder) == f"{MANIFEST}: missing (an entry from before tarek checked its cache)"
    assert cached_entry("test", "k", build) == (folder, True)
    assert verify_entry(folder) is None and (folder / "a.so").stat().st_size == 260


def test_an_executable_that_lost_its_execute_bit_is_restored_and_runs(cache, capsys):
    """A cached program whose execute bit was removed (a chmod) is found by the check when used:
    its content verifies, so the bit is restored with one line instead of every later run failing
    to start it; a program that cannot be started at all is one BuildError saying why."""

    def build(tmp: Path) -> None:
        (tmp / "prog").write_text("#!/bin/sh\necho ran\n")
        (tmp / "prog").chmod(0o755)

    folder, built = cached_entry("test", "k", build)
    assert built
    (folder / "prog").chmod(0o644)
    assert cached_entry("test", "k", build) == (folder, False)
    assert capsys.readouterr().err == "tarek: cache entry test/k: prog had lost its execute bit; restored\n"
    assert os.access(folder / "prog", os.X_OK)
    run_build([str(folder / "prog")], "running prog")  # it runs again
    assert cached_entry("test", "k", build) == (folder, False) and capsys.readouterr().err == ""
    (folder / "prog").chmod(0o644)  # what a noexec mount looks like to exec: EACCES
    with pytest.raises(BuildError) as error:
        run_build([str(folder / "prog")], "running prog")
    message = str(error.value)
    assert message.startswith(f"running prog: cannot run {folder / 'prog'} (Permission denied); it is not executable")
    assert "TAREK_CACHE_DIR" in message and "writing" not in message
    # an entry whose manifest predates the record (the generator of an older tarek): its caller
    # names the program, which is restored all the same
    import json

    manifest = json.loads((folder / MANIFEST).read_text())
    manifest["files"]["prog"].pop("executable")
    (folder / MANIFEST).write_text(json.dumps(manifest))
    assert cached_entry("test", "k", build) == (folder, False) and not os.access(folder / "prog", os.X_OK)
    capsys.readouterr()
    assert cached_entry("test", "k", build, executables=["prog"]) == (folder, False)
    assert "prog had lost its execute bit; restored" in capsys.readouterr().err
    assert os.access(folder / "prog", os.X_OK)


def test_a_full_disk_during_a_build_is_one_error_line(cache):
    def build(tmp: Path) -> None:
        (tmp / "loop.c").write_text("int x;")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp / "loop.so"))

    with pytest.raises(
        StorageError, match=r"^writing the cache entry .*/test/k failed: No space left on device "
    ) as error:
        cached_entry("test", "k", build)
    assert "\n" not in str(error.value) and "TAREK_CACHE_DIR" in str(error.value)
    assert os.listdir(cache / "test") == [".k.lock"]


def test_an_uncreatable_cache_is_one_error_line(tmp_path, monkeypatch, capsys):
    """TAREK_CACHE_DIR under a regular file (uncreatable, also for root): exit 2, one line."""
    (tmp_path / "file").write_text("")
    monkeypatch.setattr(build_context, "_current", BuildContext())
    monkeypatch.setenv("TAREK_CACHE_DIR", str(tmp_path / "file" / "sub"))
    assert (
        main(
            ["run", "ch7_pid_test1", "--out", str(tmp_path / "out"), "--quiet", "--no-plots", "--set", "duration=0.05"]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(
        f"tarek: error: creating the cache folder {tmp_path / 'file' / 'sub'} failed: Not a directory"
    )
    assert not any("Traceback" in line for line in err)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_cache_is_one_error_line(cache):
    cache.mkdir()
    cache.chmod(0o555)
    try:
        with pytest.raises(StorageError, match=r"^writing the cache entry .* failed: Permission denied"):
            cached_entry("test", "k", _write({"a": b"x"}))
    finally:
        cache.chmod(0o755)


def test_outputs_on_a_full_disk_are_one_error_line(tmp_path, monkeypatch, capsys):
    from tarek.outputs import results

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "timeseries.csv"))

    monkeypatch.setattr(results, "write_timeseries", full)
    assert (
        main(["run", "ch7_pid_test1", "--out", str(tmp_path), "--quiet", "--no-plots", "--set", "duration=0.05"]) == 2
    )
    written = tmp_path / "timeseries.csv"
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f"tarek: error: writing the outputs into {tmp_path} failed: No space left on device ({written})"
    )


# --- damaged entries of a real run: each is found, rebuilt, and the run equals a clean one ---


def _run(cache_root: Path, out: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "tarek.apps.cli", "run", "ch7_pid_test1", "--out", str(out), "--quiet", "--no-plots"]
    return subprocess.run(
        [*cmd, "--set", "duration=0.5"], env=_env(cache_root), capture_output=True, text=True, cwd=REPO
    )


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    """A cache seeded with this machine's generator (copied, not rebuilt) and filled by one clean
    run of ch7_pid_test1, and that run's time series."""
    from tarek.codegen.generator import generator_binary

    root = tmp_path_factory.mktemp("clean") / "cache"
    generator = generator_binary().parent
    shutil.copytree(generator, root / "generator" / generator.name)
    proc = _run(root, root.parent / "out")
    assert proc.returncode == 0, proc.stderr
    assert " is damaged (" not in proc.stderr
    return root, (root.parent / "out" / "timeseries.csv").read_bytes()


def _entry(root: Path, kind: str, file: str) -> Path:
    (folder,) = [p for p in (root / kind).iterdir() if (p / file).is_file()]
    return folder


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip_a_bit(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x04
    path.write_bytes(data)


@pytest.mark.parametrize(
    ("kind", "file", "damage", "why"),
    [
        ("lib", "loop.so", _truncate, "bytes,"),
        ("lib", "loop.so", _flip_a_bit, "its SHA-256 differs"),
        ("dynamics", "crba_pi.casadi", lambda p: p.write_bytes(b""), "0 bytes,"),
        ("dynamics", "aba_pi.casadi", _flip_a_bit, "its SHA-256 differs"),
        ("lib", "generated.c", Path.unlink, "missing"),
        ("dynamics", MANIFEST, Path.unlink, "missing (an entry from before"),
    ],
    ids=["truncated-so", "flipped-bit-so", "empty-casadi", "garbled-casadi", "deleted-file", "no-manifest"],
)
def test_a_damaged_entry_is_rebuilt(clean_run, tmp_path, kind, file, damage, why):
    seed, timeseries = clean_run
    root = tmp_path / "cache"
    shutil.copytree(seed, root)
    folder = _entry(root, kind, "loop.so" if kind == "lib" else "crba_pi.casadi")
    damage(folder / file)
    proc = _run(root, tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    notices = [line for line in proc.stderr.splitlines() if " is damaged (" in line]
    assert len(notices) == 1 and notices[0].startswith(f"tarek: cache entry {kind}/{folder.name} is damaged ({file}: ")
    assert why in notices[0] and notices[0].endswith("); rebuilding")
    assert verify_entry(folder) is None
    assert (tmp_path / "out" / "timeseries.csv").read_bytes() == timeseries
