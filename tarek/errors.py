"""Exceptions of tarek: one hierarchy, each message says what was wrong and what is allowed.

    TarekError
    ├── ConfigError      a configuration file or override (names the file and the key)
    ├── ModelError       a robot model or a block (trajectory, controller, filter) built or used wrongly
    ├── FuzzyError       a fuzzy set, variable, rule table or inference input
    ├── DataError        identification data (names the file or signal)
    ├── BuildError       generating or compiling code
    │   └── CodeNotProvided   a process that may not build needs code it was not given
    └── StorageError     the cache or an output folder cannot be written (missing, read-only, full disk)

ConfigError, ModelError, FuzzyError and DataError are also ``ValueError``; BuildError is a
``RuntimeError``, StorageError an ``OSError``. A run that
diverges is not an exception: it ends with a status naming the time and the signal.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "TarekError",
    "ConfigError",
    "ModelError",
    "FuzzyError",
    "DataError",
    "BuildError",
    "CodeNotProvided",
    "StorageError",
]


class TarekError(Exception):
    """Base class of every error tarek raises on purpose.

    The message is one line (``tarek: error: <message>``); ``details`` are the lines behind it
    (e.g. every problem of a config when the message names the first), which ``tarek --verbose``
    prints after it."""

    def __init__(self, message: str = "", details: Sequence[str] = ()):
        super().__init__(message)
        self.details = tuple(details)


class ConfigError(TarekError, ValueError):
    """An experiment, sweep or identification configuration is invalid (names the file, the key and what is allowed)."""


class ModelError(TarekError, ValueError):
    """A robot model or a block cannot be built or used as asked (missing file, bad URDF, wrong sizes)."""


class FuzzyError(TarekError, ValueError):
    """A fuzzy set, linguistic variable, rule table or inference call is invalid."""


class DataError(TarekError, ValueError):
    """Identification data are unusable (names the file or signal and what is wrong)."""


class BuildError(TarekError, RuntimeError):
    """Generating or compiling code failed (no compiler, a compiler error)."""


class CodeNotProvided(BuildError):
    """A process that may not build code (a sweep's worker) needs code it was not given."""


class StorageError(TarekError, OSError):
    """The cache or an output folder cannot be created or written (names the path and the system's reason)."""

    @classmethod
    def of(cls, what: str, exc: OSError, hint: str = "") -> StorageError:
        """The error for ``exc`` raised while doing ``what`` (e.g. "writing the cache /x"), then ``hint``."""
        where = f" ({exc.filename})" if exc.filename else ""
        return cls(f"{what} failed: {exc.strerror or exc}{where}{'; ' + hint if hint else ''}")
