"""Where tarek keeps what it compiles: ``$TAREK_CACHE_DIR`` (default ``~/.cache/tarek``).

Entries are folders named by a content hash of everything that went into them, written to a
temporary folder and renamed into place, so a crashed or concurrent build never leaves a
half-written entry behind. The cache root and whether building is allowed come from the
process's :class:`~tarek.codegen.build_context.BuildContext` (a sweep's worker, which runs what its
client built, forbids it: an entry it lacks is then a :class:`~tarek.errors.CodeNotProvided`
error instead of a build).
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .build_context import current

__all__ = ["cache_dir", "content_hash", "cached_entry"]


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


def cached_entry(kind: str, key: str, build: Callable[[Path], None]) -> tuple[Path, bool]:
    """The folder ``<cache>/<kind>/<key>``, built by ``build(tmp_folder)`` if absent.

    Returns the folder and whether it was built now (False: it was cached).
    """
    final = cache_dir() / kind / key
    if final.is_dir():
        return final, False
    current().check_builds_allowed(f"{kind} {key}")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=final.parent))
    try:
        build(tmp)
        try:
            tmp.rename(final)
        except OSError:  # another process finished the same entry first
            if not final.is_dir():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final, True
