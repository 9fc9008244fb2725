"""What steers building and loading compiled code, in one object instead of module globals.

A :class:`BuildContext` holds the cache root, whether this process may build (a sweep's worker
may not: it runs what its client built), the libraries compiled elsewhere and handed in, and
what was loaded already: shared libraries by path, the generated dynamics by arm structure, and
the closed-loop libraries by content (the pipeline's generated code and the plant's structure),
never by object identity. One context is current per process (:func:`current`); a sweep's worker
sets up its own (:class:`tarek.sweep.worker.WorkerSetup`, a Dask WorkerPlugin) and makes it
current with :func:`install`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tarek.errors import CodeNotProvided, StorageError

__all__ = ["BuildContext", "current", "install"]

WRITABLE = "set TAREK_CACHE_DIR to a writable folder"


@dataclass
class BuildContext:
    """Build state of a process (see the module docstring)."""

    #: the cache root; ``None``: ``$TAREK_CACHE_DIR``, else ``~/.cache/tarek``
    cache_root: Path | None = None
    #: why this process may not build (``None``: it may)
    builds_forbidden: str | None = None
    #: libraries compiled elsewhere, by the content hash of their sources
    provided: dict[str, Path] = field(default_factory=dict)
    #: loaded shared libraries by path
    libraries: dict[Path, Any] = field(default_factory=dict)
    #: loaded generated dynamics (``Dynamics``) by arm structure key
    dynamics: dict[str, Any] = field(default_factory=dict)
    #: closed-loop libraries by (the pipeline's ``code_key``, the plant's dynamics key, its ``structure``)
    loops: dict[tuple[str, str, tuple], Any] = field(default_factory=dict)

    def cache_dir(self) -> Path:
        """The cache root, created on demand (a StorageError if it cannot be)."""
        root = self.cache_root or Path(os.environ.get("TAREK_CACHE_DIR") or Path.home() / ".cache" / "tarek")
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StorageError.of(f"creating the cache folder {root}", exc, WRITABLE) from None
        return root

    @property
    def builds_allowed(self) -> bool:
        return self.builds_forbidden is None

    def forbid_builds(self, reason: str) -> None:
        """From now on a missing cache entry raises CodeNotProvided (``reason`` says why)."""
        self.builds_forbidden = reason

    def check_builds_allowed(self, what: str) -> None:
        """Raise CodeNotProvided if this context may not build ``what``."""
        if self.builds_forbidden is not None:
            raise CodeNotProvided(f"{what} is needed but was not provided, and {self.builds_forbidden}")

    def provide_library(self, key: str, path: Path) -> None:
        """``path`` is the library of the sources whose ``sources_key`` is ``key``, compiled elsewhere."""
        self.provided[key] = Path(path)


_current = BuildContext()


def current() -> BuildContext:
    """The build context of this process."""
    return _current


def install(context: BuildContext) -> None:
    """Make ``context`` the current one for the rest of the process (a sweep worker's setup)."""
    global _current
    _current = context
