"""Log files as tables of named numeric columns: CSV of any common dialect, Parquet, ROS bags.

:func:`read_columns` reads one file into a :class:`Columns` (the file's column names, and the
wanted ones as float64 arrays); :mod:`tarek.identification.logs` joins, cleans and resamples
them. The format comes from the file's name (:func:`log_format`), or ``data.format``:

* **CSV** (``.csv``, ``.tsv``, ``.txt``; anything else not listed here): parsed by
  ``pyarrow.csv``, a C++ parser with RFC 4180 quoting (``"time","q1"`` as
  ``pyarrow.csv.write_csv`` writes it), chosen over Python's ``csv`` module for speed: a
  2-minute 1 kHz log of a 7-joint arm (120 000 rows x 22 columns, 53 MB) reads in 0.3 s against
  2.5 s. What it lacks is done first: lines starting with ``#`` are dropped (blank lines it
  skips), the delimiter (``,``, ``;`` or tab) is found by ``csv.Sniffer`` on the header and the
  first data lines, and header names are read by ``csv`` (quotes, spaces after delimiters).
* **Parquet** (``.parquet``, ``.pq``): ``pyarrow.parquet``, e.g. tarek's own
  ``timeseries.parquet`` (``output.format: parquet``).
* **ROS bags** (``.bag``: ROS 1; a folder with ``metadata.yaml``, or the ``.db3``/``.mcap``
  file inside it: ROS 2 with sqlite3 or MCAP storage) through the pure-Python ``rosbags``
  package: the ``sensor_msgs/msg/JointState`` messages of one topic (``data.topic``; null: the
  bag's only JointState topic), joints matched by name (others ignored), as the columns
  ``time``, ``position[JOINT]``, ``velocity[JOINT]`` (when the messages carry velocities) and
  ``effort[JOINT]``. ``time`` is the header stamp, in seconds from the first message's, or the
  bag's receive time when every stamp is zero (:attr:`Columns.clock` says which).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tarek.errors import DataError

__all__ = ["Columns", "FORMATS", "BAG_COLUMNS", "log_format", "read_columns"]

FORMATS = ("csv", "parquet", "rosbag")
_SUFFIXES = {".parquet": "parquet", ".pq": "parquet", ".bag": "rosbag", ".mcap": "rosbag", ".db3": "rosbag"}
JOINT_STATE = "sensor_msgs/msg/JointState"
#: the column patterns of a bag's JointState table
BAG_COLUMNS = {"position": "position[{joint}]", "velocity": "velocity[{joint}]", "torque": "effort[{joint}]"}


@dataclass
class Columns:
    """One log file: every column name it has (``header``, in order) and the wanted ones' values."""

    path: Path
    header: list[str]
    values: dict[str, np.ndarray]
    format: str
    clock: str  # where the time column came from


def log_format(path: Path, override: str = "auto") -> str:
    """``csv``, ``parquet`` or ``rosbag``: ``override`` unless it is ``auto``, else by the name
    (a folder holding ``metadata.yaml`` is a ROS 2 bag)."""
    if override != "auto":
        if override not in FORMATS:
            raise DataError(f"unknown log format {override!r}; allowed: auto, {', '.join(FORMATS)}")
        return override
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag"
        raise DataError(f"{path} is a folder without metadata.yaml: not a ROS 2 bag; give a file")
    return _SUFFIXES.get(path.suffix.lower(), "csv")


def read_columns(
    path: Path, wanted: set[str], fmt: str = "auto", topic: str | None = None, joints: list[str] | None = None
) -> Columns:
    """The ``wanted`` columns of ``path`` (those it has) as float64 arrays, and all its names; for a
    bag, the JointState table of ``joints`` (module docstring)."""
    if not path.exists():
        raise DataError(f"data file not found: {str(path)!r}")
    kind = log_format(path, fmt)
    if kind == "rosbag":
        return _read_bag(path, topic, list(joints or []))
    if kind == "parquet":
        return _read_parquet(path, wanted)
    return _read_csv(path, wanted)


def _float_columns(path: Path, table, names: list[str]) -> dict[str, np.ndarray]:
    import pyarrow as pa
    import pyarrow.compute as pc

    out = {}
    for name in names:
        column = table.column(name)
        try:
            column = pc.cast(column, pa.float64())
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            raise DataError(f"{path}: column {name!r} is not numbers ({exc})") from None
        out[name] = column.to_numpy(zero_copy_only=False).astype(float)  # nulls (empty cells) -> NaN
    return out


def _read_parquet(path: Path, wanted: set[str]) -> Columns:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        header = list(pq.read_schema(path).names)
        names = [h for h in header if h in wanted]
        table = pq.read_table(path, columns=names)
    except (pa.ArrowException, OSError) as exc:
        raise DataError(f"{path}: cannot read it as Parquet ({exc})") from None
    return Columns(path, header, _float_columns(path, table, names), "parquet", "")


def _dialect(lines: list[bytes], path: Path) -> str:
    """The delimiter of a CSV (``,``, ``;`` or tab) from its header and first data lines."""
    sample = b"".join(lines[:6]).decode("utf-8", "replace")
    try:
        return csv.Sniffer().sniff(sample, delimiters=",;\t").delimiter
    except csv.Error:
        header = lines[0].decode("utf-8", "replace")
        counts = {d: header.count(d) for d in ",;\t"}
        best = max(counts, key=lambda d: counts[d])
        if counts[best] == 0:
            raise DataError(
                f"{path}: the header {header.strip()!r} has no ',', ';' or tab: not a table with a time column"
            ) from None
        return best


def _read_csv(path: Path, wanted: set[str]) -> Columns:
    import io

    import pyarrow as pa
    import pyarrow.csv as pcsv

    data = path.read_bytes().removeprefix(b"\xef\xbb\xbf")
    if b"#" in data:  # comment lines out (pyarrow has no comment character); blank lines it skips itself
        data = b"".join(line for line in data.splitlines(keepends=True) if not line.lstrip().startswith(b"#"))
    head = [line for line in data[:65536].splitlines(keepends=True) if line.strip()]
    if not head:
        raise DataError(f"{path}: empty (no header line)")
    delimiter = _dialect(head, path)
    first = head[0].decode("utf-8", "replace")
    header = [h.strip() for h in next(csv.reader([first], delimiter=delimiter, skipinitialspace=True))]
    names = list(dict.fromkeys(h for h in header if h in wanted))
    body = data[data.index(head[0]) + len(head[0]) :]
    if not body.strip():
        return Columns(path, header, {name: np.zeros(0) for name in names}, "csv", "")
    try:
        table = pcsv.read_csv(
            io.BytesIO(body),
            read_options=pcsv.ReadOptions(column_names=[f"c{k}" for k in range(len(header))]),
            parse_options=pcsv.ParseOptions(delimiter=delimiter),
            convert_options=pcsv.ConvertOptions(
                include_columns=[f"c{header.index(name)}" for name in names],
                column_types={f"c{header.index(name)}": pa.float64() for name in names},
            ),
        )
    except pa.ArrowInvalid as exc:
        message = str(exc).splitlines()[0]
        for k, name in enumerate(header):  # pyarrow names the column c<k>: give its header name
            message = message.replace(f"column #{k}", f"column {name!r}")
        hint = "; decimal commas? tarek reads numbers with '.'" if delimiter != "," and "," in message else ""
        raise DataError(f"{path}: cannot read the numbers ({message}{hint})") from None
    columns = {name: table.column(f"c{header.index(name)}").to_numpy(zero_copy_only=False) for name in names}
    return Columns(path, header, {k: np.asarray(v, dtype=float) for k, v in columns.items()}, "csv", "")


def _bag_paths(path: Path) -> list[Path]:
    """What ``rosbags`` opens: the ``.bag`` file (ROS 1) or the bag's folder (ROS 2)."""
    if path.suffix == ".bag":
        return [path]
    folder = path if path.is_dir() else path.parent
    if not (folder / "metadata.yaml").is_file():
        raise DataError(f"{path}: a ROS 2 bag is a folder with metadata.yaml (rosbags reads it): none in {folder}")
    return [folder]


def _read_bag(path: Path, topic: str | None, joints: list[str]) -> Columns:
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # pragma: no cover - a dependency of tarek
        raise DataError("reading ROS bags needs the rosbags package: pip install rosbags") from None
    try:
        with AnyReader(_bag_paths(path), default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            states = sorted({c.topic for c in reader.connections if c.msgtype == JOINT_STATE})
            found = f"its JointState topics: {', '.join(states)}" if states else "it has no JointState topic"
            if topic is None:
                if len(states) != 1:
                    raise DataError(f"{path}: give data.topic, the topic of the joint states ({found})")
                topic = states[0]
            elif topic not in states:
                raise DataError(f"{path}: no sensor_msgs/JointState topic {topic!r} (data.topic); {found}")
            connections = [c for c in reader.connections if c.topic == topic]
            messages = [(stamp, reader.deserialize(raw, JOINT_STATE)) for _, stamp, raw in reader.messages(connections)]
    except (AnyReaderError, OSError, KeyError, ValueError) as exc:
        if isinstance(exc, DataError):
            raise
        raise DataError(f"{path}: cannot read it as a ROS bag ({type(exc).__name__}: {exc})") from None
    return _joint_state_table(path, topic, messages, joints)


def _joint_state_table(path: Path, topic: str, messages: list, joints: list[str]) -> Columns:
    """The columns of ``joints`` from JointState messages (bag receive time in ns, message)."""
    where = f"{path}: topic {topic}"
    kept, seen = [], set()
    for stamp, msg in messages:
        names = list(msg.name)
        seen.update(names)
        present = [j for j in joints if j in names]
        if not present:
            continue  # another device's states on the same topic (a gripper's)
        if len(present) < len(joints):
            missing = [j for j in joints if j not in names]
            raise DataError(f"{where}: a message has {', '.join(present)} but not {', '.join(missing)}")
        kept.append((stamp, msg, [names.index(j) for j in joints]))
    if not kept:
        shown = ", ".join(sorted(seen)) or "none"
        raise DataError(f"{where}: no message has the robot's joints {', '.join(joints)} (the topic's joints: {shown})")
    for field in ("position", "effort"):
        empty = sum(len(msg.name) != len(getattr(msg, field)) for _, msg, _ in kept)
        if empty:
            what = "torques (effort)" if field == "effort" else "positions"
            raise DataError(f"{where}: {empty} of {len(kept)} messages have no {field}: tarek needs the {what}")
    velocity = all(len(msg.velocity) == len(msg.name) for _, msg, _ in kept)
    stamps = np.array([msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for _, msg, _ in kept], dtype=np.int64)
    header_stamps = bool(np.any(stamps != 0))
    ns = stamps if header_stamps else np.array([stamp for stamp, _, _ in kept], dtype=np.int64)
    values: dict[str, np.ndarray] = {"time": (ns - ns[0]) * 1e-9}
    for field in ("position", "velocity", "effort") if velocity else ("position", "effort"):
        block = np.array([np.asarray(getattr(msg, field), dtype=float)[idx] for _, msg, idx in kept])
        for j, name in enumerate(joints):
            values[f"{field}[{name}]"] = block[:, j]
    clock = "header stamps" if header_stamps else "bag receive times (every header stamp is zero)"
    return Columns(path, list(values), values, "rosbag", f"{topic}: {clock}, from the first message's")
