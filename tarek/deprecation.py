"""Old spellings of the public API, kept for one release: each warns once per process
(``FutureWarning``, which Python shows by default) naming what to write instead."""

from __future__ import annotations

import warnings

__all__ = ["deprecated"]

_warned: set[str] = set()


def deprecated(old: str, new: str) -> None:
    """Warn, the first time ``old`` is used in this process, that it is deprecated for ``new``."""
    if old in _warned:
        return
    _warned.add(old)
    warnings.warn(
        f"{old} is deprecated and will be removed in the next release: use {new}", FutureWarning, stacklevel=3
    )
