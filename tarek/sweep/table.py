"""``runs.parquet``: one row per finished run of a sweep (pyarrow).

Columns: ``run``, one per varied key (named by the dotted key), ``status`` (ok, diverged,
failed), ``message``, ``warnings`` (the run's summary warnings joined by `` | ``), ``run_time_s`` (the run on
its worker: build, simulation and summary)
and every summary metric (per joint as ``name[i]``). The sweep's identity is stored in the
file's metadata, so that a resume never mixes runs of two different sweeps. The file is written
to a temporary name and renamed, so an interrupted write never leaves half a table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from tarek.errors import TarekError

__all__ = ["read_runs", "write_runs", "columns_of"]

_IDENTITY = b"tarek.sweep.identity"


def read_runs(path: Path, identity: str) -> dict[int, dict]:
    """The rows of an existing table (by run number), or none; a table of another sweep is an error."""
    if not path.exists():
        return {}
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise TarekError(
            f"{path}: not a readable table of runs ({reason}); move it aside (or choose another --out) "
            "to run the sweep from the start"
        ) from None
    theirs = (table.schema.metadata or {}).get(_IDENTITY, b"").decode()
    if theirs != identity:
        raise TarekError(
            f"{path} holds the runs of another sweep (its definition or its experiments changed): "
            "choose another --out, or delete the folder to start again"
        )
    return {row["run"]: {k: v for k, v in row.items() if v is not None} for row in table.to_pylist()}


def columns_of(rows: dict[int, dict], sweep) -> list[str]:
    """Column order: run, the varied keys, status, message, then the metrics in first-seen order."""
    first = ["run", *sweep.varied_keys, "status", "message", "warnings"]
    rest: dict[str, None] = {}
    for row in rows.values():
        rest.update(dict.fromkeys(k for k in row if k not in first))
    return first + list(rest)


def write_runs(path: Path, rows: dict[int, dict], sweep, identity: str) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    ordered = [rows[k] for k in sorted(rows)]
    varied = set(sweep.varied_keys)
    arrays = {}
    for name in columns_of(rows, sweep):
        values = [row.get(name) for row in ordered]
        arrays[name] = pa.array(_typed(values, name in varied or name in ("status", "message", "warnings")))
    table = pa.table(arrays) if arrays else pa.table({"run": pa.array([], pa.int64())})
    table = table.replace_schema_metadata(
        {_IDENTITY: identity.encode(), b"tarek.sweep": json.dumps(sweep.resolved()).encode()}
    )
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)


def _typed(values: list, keep_text: bool) -> list:
    """Numbers stay numbers (ints as ints unless a float is among them); other values are text
    (YAML-like JSON for lists and mappings). Missing values are nulls."""
    present = [v for v in values if v is not None]
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present)
    if present and numbers:
        if all(isinstance(v, int) for v in present):
            return values
        return [None if v is None else float(v) for v in values]
    if present and all(isinstance(v, bool) for v in present):
        return values
    if not present and not keep_text:
        return [math.nan] * len(values)
    return [None if v is None else v if isinstance(v, str) else json.dumps(v) for v in values]
