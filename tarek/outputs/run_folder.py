"""Outputs replaced as a whole: a killed command leaves the earlier output or its own, never a mix.

:class:`StagedOutput` is the one mechanism. Its output is one or more entries (files or folders)
of a parent folder: ``tarek run`` and ``tarek cosim`` write one folder (:class:`RunFolder`),
``tarek identify`` one folder (:class:`RunFolder` with its own file names), ``tarek animate -o F``
one file (:class:`OutputFile`), ``tarek reproduce`` ``reproduction.md`` and a figure folder per
config. Everything is written into a staging folder beside the entries (``.<name>.tmp-<pid>``);
:meth:`StagedOutput.commit` then renames it to ``.<name>.commit-<pid>`` (the commit point: from
here on the new output is the one that counts) and swaps each entry into place (Linux
``renameat2(RENAME_EXCHANGE)``, one step per entry; elsewhere two renames). A run killed before
the commit point leaves the old output; one killed during the swaps (a few renames) leaves a
``.<name>.commit-<pid>`` folder that the next command into the same output finishes before it
starts: each entry whose inode is not yet the staged one's (recorded in the commit folder's
``journal.json``) is swapped in, so finishing twice changes nothing.

For the whole command it holds an exclusive ``flock`` on ``.<name>.lock`` beside the entries: a
second command into the same output fails at once, naming the first one's process. The lock
file is removed when the command ends (while it is still locked; a command that locks a file
that is no longer the one at its path tries again), so it exists only while a command runs or
after one was killed. A config refused before the run never creates it: the folder is checked
with a probe file that is removed at once. Staging folders of killed commands are removed by
the next one that takes the lock.

A folder that :class:`RunFolder` replaces must be empty or hold only what its command writes
(:func:`is_run_output`, or its ``owns``): an ``--out`` that holds other files (``--out .``, a
folder of runs) is refused rather than deleted.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import os
import re
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

from tarek.errors import ConfigError

__all__ = ["OutputFile", "RunFolder", "StagedOutput", "is_run_output", "writable_folder", "ROBOT_FOLDER"]

#: files a run writes besides the time series (results.TIMESERIES) and the PNG plots
_RUN_FILES = ("summary.json", "config.yaml", "timeseries.csv", "timeseries.parquet", "animation.html")
#: the folder of a run folder that holds the robot's URDF and meshes (:mod:`.results`)
ROBOT_FOLDER = "robot"
#: folders a run writes
_RUN_FOLDERS = (ROBOT_FOLDER,)
#: what killed commands leave beside an output named NAME: its lock, staging and commit folders
_LEFTOVER = re.compile(r"\.(?P<name>.+)\.(lock|tmp-\d+|commit-\d+)")


def is_run_output(name: str) -> bool:
    """Whether ``name`` is a file (or folder: ``robot``) ``tarek run`` writes into its folder."""
    return name in _RUN_FILES or name in _RUN_FOLDERS or name.endswith(".png")


def writable_folder(folder: str | Path, option: str, shown: str | Path | None = None) -> Path:
    """``folder``, created now, after checking that a file can be created in it: else one error
    for ``option`` (about ``shown``, default ``folder``) that names the folder that cannot be
    written (the first existing one up the path, or ``folder``) and why. Also an error if
    ``shown`` or one of its parents is a file."""
    folder = Path(folder)
    shown = folder if shown is None else Path(shown)
    for p in (folder, *folder.parents):
        if p.exists() and not p.is_dir():
            raise ConfigError(f"{option} {shown}: {p} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # the folder that mkdir failed to create is in one that cannot be written
        where = Path(exc.filename).parent if exc.filename else folder
        raise ConfigError(f"{option} {shown}: cannot write in {where} ({exc.strerror or exc})") from None
    probe = folder / f".tarek-write-test-{os.getpid()}"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        probe.unlink()
    except FileExistsError:
        probe.unlink(missing_ok=True)  # left by a killed process with our pid: it could be written
    except OSError as exc:
        raise ConfigError(f"{option} {shown}: cannot write in {folder} ({exc.strerror or exc})") from None
    return folder


class StagedOutput:
    """The ``entries`` (paths relative to ``parent``: ``reproduction.md``, ``figures/ch7_smc``)
    of one command's output, named ``name`` (for its lock and staging folders), written under
    :attr:`root` (the staging folder, a mirror of ``parent``: write ``root / entry``) and put in
    place together by :meth:`commit`. ``shown`` and ``option`` name the output in messages."""

    def __init__(
        self, parent: str | Path, name: str, entries: Sequence[str], option: str = "--out", shown: str | Path = ""
    ):
        self.option, self.shown = option, Path(shown or Path(parent) / name)
        self.parent = Path(os.path.abspath(parent))
        self.entries = list(entries)
        self._prefix = f".{name}."
        self._lock_file = self.parent / f".{name}.lock"
        self.root = self.parent / f"{self._prefix}tmp-{os.getpid()}"
        self._fd: int | None = None
        writable_folder(self.parent, option, self.shown)

    def lock(self) -> StagedOutput:
        """Take the output for this process (until :meth:`release`), finish or remove what killed
        commands left and create the empty staging folder; an error if another command holds it."""
        while True:
            fd = os.open(self._lock_file, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise ConfigError(f"{self.shown} is being written by another tarek run (pid {holder})") from None
            if _same_file(fd, self._lock_file):
                break
            os.close(fd)  # the holder removed it between our open and our lock: lock the new one
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        self._clean()
        self.root.mkdir()
        return self

    def commit(self) -> None:
        """Put the staged entries in place of the old ones (an entry not staged is left alone)."""
        journal = {}
        for entry in self.entries:
            if os.path.lexists(self.root / entry):
                st = os.lstat(self.root / entry)
                journal[entry] = [st.st_dev, st.st_ino]
        (self.root / "journal.json").write_text(json.dumps(journal))
        committed = self.parent / f"{self._prefix}commit-{os.getpid()}"
        os.rename(self.root, committed)  # the commit point
        _finish(committed, self.parent)

    def release(self) -> None:
        """Remove the staging folder if it was not committed, remove the lock file and unlock."""
        if self._fd is None:
            return
        shutil.rmtree(self.root, ignore_errors=True)
        try:
            os.unlink(self._lock_file)  # still locked: a command waiting on this file locks it, sees it gone, retries
        except FileNotFoundError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self):
        return self.lock()

    def __exit__(self, *exc) -> None:
        self.release()

    def _clean(self) -> None:
        """With the lock held: a killed command's commit is finished, its staging folder removed."""
        for committed in sorted(self.parent.glob(f"{self._prefix}commit-*")):
            _finish(committed, self.parent)
        for stale in self.parent.glob(f"{self._prefix}tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)


def _finish(committed: Path, parent: Path) -> None:
    """Swap each entry of the commit folder ``committed`` into ``parent`` unless it is there
    already (its inode is the journal's), then remove the folder, which by then holds the old
    entries."""
    for entry, (dev, ino) in json.loads((committed / "journal.json").read_text()).items():
        target, new = parent / entry, committed / entry
        if not os.path.lexists(new):
            continue  # swapped in, then removed by someone else
        try:
            st = os.lstat(target)
            if (st.st_dev, st.st_ino) == (dev, ino):
                continue  # swapped in before the kill
        except FileNotFoundError:
            target.parent.mkdir(parents=True, exist_ok=True)
            os.rename(new, target)
            continue
        if not _exchange(new, target):
            os.rename(target, committed / f"{entry}.old")  # a kill here: target is missing, new is still staged
            os.rename(new, target)
    shutil.rmtree(committed)


class RunFolder(StagedOutput):
    """The output folder ``path`` of one command: checked on creation (before any work), locked
    by :meth:`lock`, written into :attr:`staging` and put in place by :meth:`commit`. ``owns``
    says which file names in an existing folder are this command's (default: a run's)."""

    def __init__(self, path: str | Path, option: str = "--out", owns: Callable[[str], bool] = is_run_output):
        self.path = Path(path)
        for p in (self.path, *self.path.parents):
            if p.exists() and not p.is_dir():
                raise ConfigError(f"{option} {self.path}: {p} exists and is not a folder")
        if self.path.is_dir():
            foreign = sorted(e.name for e in self.path.iterdir() if not _owned(e, owns))
            if foreign:
                shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
                raise ConfigError(
                    f"{option} {self.path}: holds files a run does not write ({shown}), which replacing the folder "
                    "would delete: give a new folder, an empty one or an earlier run's"
                )
        where = Path(os.path.abspath(self.path))
        if where == Path.cwd() or where in Path.cwd().parents:
            raise ConfigError(
                f"{option} {self.path}: is the working folder or holds it, which the run would replace: "
                "give a folder below it"
            )
        super().__init__(where.parent, where.name, [where.name], option, self.path)
        self.staging = self.root / where.name

    def lock(self) -> RunFolder:
        super().lock()
        self.staging.mkdir()
        return self

    def commit(self) -> Path:  # type: ignore[override]
        """Put the staging folder in place of the output folder (which then holds only this run)."""
        super().commit()
        return self.path


def _owned(entry: Path, owns: Callable[[str], bool]) -> bool:
    """A file (or run folder) of the command's, or what a killed one left of a staged file output
    (``tarek animate``'s)."""
    if (entry.is_file() or entry.is_dir() and entry.name in _RUN_FOLDERS) and owns(entry.name):
        return True
    left = _LEFTOVER.fullmatch(entry.name)
    return left is not None and owns(left["name"])


class OutputFile(StagedOutput):
    """One output file ``path`` (``tarek animate -o F``): written into :attr:`staging` (a file in
    the staging folder) and renamed over ``path`` by :meth:`commit`."""

    def __init__(self, path: str | Path, option: str = "-o"):
        self.path = Path(path)
        if self.path.is_dir():
            raise ConfigError(f"{option} {self.path}: is a folder; give a file name")
        where = Path(os.path.abspath(self.path))
        super().__init__(where.parent, where.name, [where.name], option, self.path)
        self.staging = self.root / where.name

    def commit(self) -> Path:  # type: ignore[override]
        super().commit()
        return self.path


def _same_file(fd: int, path: Path) -> bool:
    """Whether the open file ``fd`` is still the file at ``path``."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)


_AT_FDCWD, _RENAME_EXCHANGE = -100, 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux renameat2); False where the system cannot."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))
