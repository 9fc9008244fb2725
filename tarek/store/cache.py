"""Where tarek keeps what it compiles: ``$TAREK_CACHE_DIR`` (default ``~/.cache/tarek``).

Entries are folders ``<cache>/<kind>/<key>`` named by a content hash of everything that went
into them. :func:`cached_entry` returns one, building it first if needed:

* **Built once.** A build holds an exclusive lock (``flock`` on ``<kind>/.<key>.lock``); a
  process that needs the same entry meanwhile prints ``tarek: waiting for another process
  building <kind> <key>`` and uses the entry when the lock is released, instead of compiling its
  own copy. Looking up an entry that exists takes no lock, so a read-only cache that has what a
  run needs still works.
* **Written atomically.** A build writes into a temporary folder ``<kind>/.<key>-<random>`` that
  is renamed into place. A temporary folder left by a killed build is removed by the next
  build of that key (it holds the lock, so no one else is writing there), and those of other
  keys once they are a day old.
* **Checked when written.** Before the rename the build's files are checked (the names the caller
  expects are there, no file is empty: a full disk fails the build with one line instead of
  committing a 0-byte file) and recorded in ``.manifest.json``: every file's size and SHA-256.
* **Checked when used.** An entry is used only if every file of its manifest has the recorded
  size and SHA-256 (all of it, always; measured in a run of ch7_pid_test1: 6.5 ms for the 3.3 MB
  generator, 0.5 ms for the arm's functions, 0.7 ms for the loop library, 8 ms of a 2.5 s run,
  so checking only sizes and times would save too little to leave a loaded binary unchecked),
  and a file recorded as executable (the generator) is still executable: a lost execute bit is
  restored with one line (the content has just been verified); one that cannot be restored (a
  read-only cache) makes the entry damaged.
  An entry that fails, or has no manifest (one written before tarek checked its cache, the
  generator's included: each is rebuilt once), is removed and built again with one line:
  ``tarek: cache entry <kind>/<key> is damaged (<file>: <why>); rebuilding``.

A cache folder that cannot be created or written gives a :class:`~tarek.errors.StorageError`
(``tarek: error: ...`` on the command line). The cache root and whether building is allowed come
from the process's :class:`~tarek.store.build_context.BuildContext` (a sweep's worker, which
runs what its client built, forbids it: an entry it lacks is then a
:class:`~tarek.errors.CodeNotProvided` error instead of a build).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from tarek.errors import BuildError, StorageError, TarekError
from tarek.store.build_context import WRITABLE, current

__all__ = ["cache_dir", "content_hash", "cached_entry", "verify_entry", "MANIFEST"]

#: the file in every entry that records its files' sizes and SHA-256
MANIFEST = ".manifest.json"
#: a temporary folder of another key's build this old is a killed build's leftover
STALE_AFTER_S = 24 * 3600.0


def cache_dir() -> Path:
    """The current build context's cache root, created on demand."""
    return current().cache_dir()


def content_hash(parts: Iterable[bytes | str]) -> str:
    """A short SHA-256 over the given parts (order matters)."""
    digest = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)
    return digest.hexdigest()[:20]


def cached_entry(
    kind: str, key: str, build: Callable[[Path], None], files: Iterable[str] = (), executables: Iterable[str] = ()
) -> tuple[Path, bool]:
    """The folder ``<cache>/<kind>/<key>``, built by ``build(tmp_folder)`` if absent or damaged
    (see the module docstring); ``files``: names the build must write; ``executables``: those of
    them that must stay executable (also in entries whose manifest does not say so).

    Returns the folder and whether it was built now (False: it was cached).
    """
    final = cache_dir() / kind / key
    executables = tuple(executables)
    if final.is_dir() and verify_entry(final, executables) is None:
        return final, False
    current().check_builds_allowed(f"{kind} {key}")
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        with _lock(final, f"{kind} {key}"):
            if final.exists() or final.is_symlink():  # built meanwhile by the lock's holder, or damaged
                damage = verify_entry(final, executables)
                if damage is None:
                    return final, False
                print(f"tarek: cache entry {kind}/{key} is damaged ({damage}); rebuilding", file=sys.stderr, flush=True)
                _remove(final)
            _remove_stale(final.parent, key)
            tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=final.parent))
            try:
                build(tmp)
                _write_manifest(tmp, f"{kind}/{key}", files)
                tmp.rename(final)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
    except TarekError:
        raise
    except OSError as exc:
        raise StorageError.of(f"writing the cache entry {final}", exc, WRITABLE) from None
    return final, True


def verify_entry(folder: Path, executables: Iterable[str] = ()) -> str | None:
    """Why ``folder`` is not a sound cache entry (``"<file>: <why>"``), or None if every file of
    its manifest has the recorded size and SHA-256, and those recorded as executable, or named in
    ``executables``, are (a lost execute bit is restored)."""
    executables = set(executables)
    try:
        recorded = json.loads((folder / MANIFEST).read_text())["files"]
    except FileNotFoundError:
        return f"{MANIFEST}: missing (an entry from before tarek checked its cache)"
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return f"{MANIFEST}: unreadable ({exc})"
    if not isinstance(recorded, dict) or not recorded:
        return f"{MANIFEST}: lists no files"
    for name, expected in recorded.items():
        try:
            size, digest = expected["size"], expected["sha256"]
            path = folder / name
            actual = path.stat().st_size
        except FileNotFoundError:
            return f"{name}: missing"
        except (OSError, KeyError, TypeError) as exc:
            return f"{name}: {exc}"
        if actual != size:
            return f"{name}: {actual} bytes, {size} recorded"
        if _sha256(path) != digest:
            return f"{name}: its SHA-256 differs from the recorded one"
        if (expected.get("executable") or name in executables) and not os.access(path, os.X_OK):
            lost = _restore_executable(path)
            if lost is not None:
                return f"{name}: not executable ({lost})"
            entry = f"{folder.parent.name}/{folder.name}"
            print(f"tarek: cache entry {entry}: {name} had lost its execute bit; restored", file=sys.stderr)
    return None


def _restore_executable(path: Path) -> str | None:
    """Give ``path`` (whose content has just been verified) execute bits where it has read bits;
    None if it is executable now, else why not."""
    mode = path.stat().st_mode
    try:
        path.chmod(mode | (mode & 0o444) >> 2)
    except OSError as exc:
        return f"mode {mode & 0o777:o}, and it cannot be changed: {exc.strerror or exc}"
    return None if os.access(path, os.X_OK) else f"mode {mode & 0o777:o}, and execute bits do not help"


def _files(folder: Path) -> Iterator[Path]:
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.name != MANIFEST:
            yield path


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write_manifest(folder: Path, entry: str, expected: Iterable[str]) -> None:
    """Check what a build wrote into ``folder`` and record it (a BuildError if incomplete)."""
    missing = [name for name in expected if not (folder / name).is_file()]
    if missing:
        raise BuildError(f"building the cache entry {entry} did not write {', '.join(missing)}; nothing was cached")
    files = {}
    for path in _files(folder):
        name = path.relative_to(folder).as_posix()
        size = path.stat().st_size
        if size == 0:
            raise BuildError(
                f"building the cache entry {entry} wrote an empty {name} (a full disk?); nothing was cached"
            )
        files[name] = {"size": size, "sha256": _sha256(path), "executable": os.access(path, os.X_OK)}
    if not files:
        raise BuildError(f"building the cache entry {entry} wrote no files; nothing was cached")
    (folder / MANIFEST).write_text(json.dumps({"files": files}, indent=1) + "\n")


@contextmanager
def _lock(final: Path, what: str) -> Iterator[None]:
    """Hold the exclusive lock of the entry ``final``, saying so if another process holds it."""
    with open(final.parent / f".{final.name}.lock", "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"tarek: waiting for another process building {what}", file=sys.stderr, flush=True)
            fcntl.flock(f, fcntl.LOCK_EX)
        yield  # closing the file releases the lock


def _remove(path: Path) -> None:
    """Remove a damaged entry: renamed out of the way first, so no one sees it half removed."""
    trash = path.parent / f".{path.name}-{os.urandom(4).hex()}"
    path.rename(trash)
    if trash.is_dir() and not trash.is_symlink():
        shutil.rmtree(trash, ignore_errors=True)
    else:
        trash.unlink()


def _remove_stale(folder: Path, key: str) -> None:
    """Remove the temporary folders of killed builds: every one of ``key`` (its lock is held),
    and those of other keys older than STALE_AFTER_S."""
    now = time.time()
    mine = f".{key}-"
    with os.scandir(folder) as entries:
        for entry in entries:
            if not entry.name.startswith(".") or not entry.is_dir(follow_symlinks=False):
                continue
            # mkdtemp's random part has no '-': '.<key>-<random>' is this key's, not a longer key's
            if (entry.name.startswith(mine) and "-" not in entry.name[len(mine) :]) or (
                now - entry.stat(follow_symlinks=False).st_mtime > STALE_AFTER_S
            ):
                shutil.rmtree(entry.path, ignore_errors=True)
