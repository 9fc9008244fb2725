"""Results worth computing once: a value stored as JSON under the cache (``<cache>/memo/``), named
by a content hash of everything it depends on, and checked by a SHA-256 of its own text.

Two uses: the SMC and SMFC gain design, which evaluates M(q) and N(q, v) over the operating
region for every vertex of the mass box (in one batch: 11 ms for ch7_smfc, 0.2 s for the Panda's
128 vertices, against under 1 ms to read it back) and depends only on the model, the bounds and the
design's numbers; and the SMFC's compiled fuzzy rule table (1.6 s of rule evaluation on its
121 x 121 grid). A stored value that does not verify (a damaged or hand-edited file) is recomputed
with a one-line notice; a cache that cannot be written only costs the recomputation next time.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

from tarek.errors import StorageError
from tarek.store.cache import cache_dir, content_hash

__all__ = ["memoized"]

T = TypeVar("T")


def memoized(
    kind: str,
    parts: Iterable[bytes | str],
    compute: Callable[[], T],
    encode: Callable[[T], object],
    decode: Callable[[Any], T],
    what: Callable[[], str],
) -> T:
    """``compute()``, or the value stored for ``kind`` and the content ``parts`` (``encode`` turns
    a value into JSON data and ``decode`` back, exactly: floats round-trip through JSON bit for
    bit). ``what()`` names the work in the notice printed once it is computed (called only then:
    a stored value costs nothing to describe; a computation that raises prints nothing, so its
    error stays the one line ``tarek`` gives)."""
    key = content_hash([kind, *parts])
    try:
        path = cache_dir() / "memo" / f"{kind}-{key}.json"
    except StorageError:
        return compute()
    try:
        stored = json.loads(path.read_text())
        text = json.dumps(stored["value"], sort_keys=True)
        if hashlib.sha256(text.encode()).hexdigest() == stored["sha256"]:
            return decode(stored["value"])
        print(f"tarek: the stored {what()} ({path.name}) does not verify; computing it again", file=sys.stderr)
    except (OSError, ValueError, KeyError, TypeError):
        pass  # not stored yet (or unreadable): computed below
    value = compute()  # the notice after it: a design that fails leaves its error as the only line
    stored_now = _store(path, encode(value))
    ending = "stored for the next run" if stored_now else "not stored (the cache cannot be written)"
    print(f"tarek: {what()}: done, {ending}", file=sys.stderr, flush=True)
    return value


def _store(path: Path, data: object) -> bool:
    """Write ``data`` with its SHA-256 to ``path`` atomically (a temporary file beside it, renamed
    into place); whether it was stored. A read-only or full cache stores nothing and leaves no
    temporary file: the next run computes the value again."""
    text = json.dumps(data, sort_keys=True)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=f".{path.name}-", delete=False) as f:
            tmp = f.name
            json.dump({"sha256": hashlib.sha256(text.encode()).hexdigest(), "value": data}, f)
        os.replace(tmp, path)
        return True
    except OSError:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        return False
