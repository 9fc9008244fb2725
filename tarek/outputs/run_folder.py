"""A run's output folder, replaced as a whole: a killed run never leaves its files beside an earlier run's.

:class:`RunFolder` writes a run (``tarek run``, ``tarek cosim``) into a temporary folder beside
the output folder (``.<name>.tmp-<pid>``) and, when every file is written, puts it in place of
the output folder in one step (Linux ``renameat2(RENAME_EXCHANGE)``; elsewhere two renames, and a
run that finds the earlier folder under its trash name puts it back). For the whole run it holds
an exclusive ``flock`` on ``.<name>.lock`` beside the folder: a second run into the same folder
fails at once, naming the first one's process. Temporary and trash folders of killed runs are
removed by the next run that takes the lock.

The folder it replaces must be empty or hold only what a run writes (:func:`is_run_output`): an
``--out`` that holds other files (``--out .``, a folder of runs) is refused rather than deleted.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import shutil
from pathlib import Path

from tarek.errors import ConfigError

__all__ = ["RunFolder", "is_run_output"]

#: files a run writes besides the time series (results.TIMESERIES) and the PNG plots
_RUN_FILES = ("summary.json", "config.yaml", "timeseries.csv", "timeseries.parquet", "animation.html")


def is_run_output(name: str) -> bool:
    """Whether ``name`` is a file ``tarek run`` writes into its folder."""
    return name in _RUN_FILES or name.endswith(".png")


class RunFolder:
    """The output folder ``path`` of one run: checked on creation (before any work), locked by
    :meth:`lock`, written through :meth:`staging` and put in place by :meth:`commit`."""

    def __init__(self, path: str | Path, option: str = "--out"):
        self.path, self.option = Path(path), option
        for p in (self.path, *self.path.parents):
            if p.exists() and not p.is_dir():
                raise ConfigError(f"{option} {self.path}: {p} exists and is not a folder")
        if self.path.is_dir():
            foreign = sorted(e.name for e in self.path.iterdir() if not (e.is_file() and is_run_output(e.name)))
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
        self._parent, name = where.parent, where.name
        self._lock_file = self._parent / f".{name}.lock"
        self._prefix = f".{name}."
        self.staging = self._parent / f"{self._prefix}tmp-{os.getpid()}"
        self._fd: int | None = None
        try:
            self._parent.mkdir(parents=True, exist_ok=True)
            os.close(os.open(self._lock_file, os.O_WRONLY | os.O_CREAT, 0o644))  # the probe: can we write there?
        except OSError as exc:
            raise ConfigError(f"{option} {self.path}: cannot write there ({exc.strerror or exc})") from None

    def lock(self) -> RunFolder:
        """Take the folder for this process (until :meth:`release`), clean what killed runs left
        and create the empty staging folder; an error if another run holds it."""
        fd = os.open(self._lock_file, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ConfigError(f"{self.path} is being written by another tarek run (pid {holder})") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        self._clean()
        self.staging.mkdir()
        return self

    def commit(self) -> Path:
        """Put the staging folder in place of the output folder (which then holds only this run)."""
        trash = self._parent / f"{self._prefix}old-{os.getpid()}"
        if self.path.exists() and _exchange(self.staging, self.path):
            shutil.rmtree(self.staging)
            return self.path
        if self.path.exists():
            os.rename(self.path, trash)  # a kill between the renames: the next run renames it back
        os.rename(self.staging, self.path)
        shutil.rmtree(trash, ignore_errors=True)
        return self.path

    def release(self) -> None:
        """Remove the staging folder if it was not committed, and unlock."""
        if self._fd is None:
            return
        shutil.rmtree(self.staging, ignore_errors=True)
        os.close(self._fd)  # releases the flock; the lock file stays (removing it would race a new run's lock)
        self._fd = None

    def __enter__(self) -> RunFolder:
        return self.lock()

    def __exit__(self, *exc) -> None:
        self.release()

    def _clean(self) -> None:
        """With the lock held: a trash folder left between the two renames of a killed commit goes
        back in place; staging and trash folders of killed runs are removed."""
        left = sorted(self._parent.glob(f"{self._prefix}old-*"))
        if left and not self.path.exists():
            os.rename(left.pop(), self.path)
        for stale in (*left, *self._parent.glob(f"{self._prefix}tmp-*")):
            shutil.rmtree(stale, ignore_errors=True)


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
