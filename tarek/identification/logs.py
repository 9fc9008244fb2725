"""Real robot logs: files joined on time, columns by joint name, resampling, windows, effort to torque.

What a robot PC records is not what the least squares needs. :func:`read_log` turns it into a
uniformly sampled :class:`~tarek.identification.data.Recording` of joint positions and torques:

1. **Files and columns.** One log file, or several (one per signal, as ROS exports write them),
   each with a time column (``time_column``): CSV of any common dialect, Parquet, or a ROS bag
   (:mod:`~tarek.identification.log_files`; a bag is read alone, its JointState messages give
   the columns and the time). Columns are found by joint name: a
   pattern with ``{joint}`` (the URDF joint name) or ``{i}`` (1-based joint index), e.g.
   ``- {joint}_position``; a pattern without either is a prefix, ``q`` meaning ``q[1]..q[n]``
   (tarek's own ``timeseries.csv``). Other columns are ignored.
2. **Clean rows.** Rows that repeat the previous row exactly (time and the columns used) are dropped;
   time must then increase strictly. NaN or infinite values are an error naming the file, the
   column and the row.
3. **Window.** ``rows = [first, last]`` (1-based data rows of the first file, inclusive) and
   ``window_s = [start, end]`` (s, the log's clock) keep part of the log.
4. **Resample.** With ``resample_hz`` (a rate, or ``auto``: the median step's) every column is
   interpolated linearly onto a uniform grid over the time all files share; a log that is
   uniform already (steps within 0.1 %) and one file is kept as it is under ``auto``.
   ``resample_hz: null`` refuses a non-uniform log. :class:`LogReport` says what was done:
   rows read, repeats dropped, the clock's step (minimum, median, maximum) and its gaps.
5. **Effort to torque.** ``tau_m = torque_gain * effort`` per joint (e.g. reduction ratio times
   motor constant); with a ``transmission`` matrix R the recorded positions, velocities and
   accelerations are motor-side, ``q = R^-1 q_m``, and ``tau = R^T tau_m`` (a coupled wrist:
   R not diagonal; the virtual work ``tau_m . q_m' = tau . q'`` is kept).
6. **Units that cannot be right.** A revolute joint whose |q| exceeds 4 pi after all of this is
   an error (degrees, or motor-side angles without their transmission, are the usual causes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tarek.errors import DataError
from tarek.identification.data import Recording
from tarek.identification.log_files import BAG_COLUMNS, log_format, read_columns

__all__ = ["LogSpec", "LogReport", "read_log", "column_names", "UNIFORM_TOLERANCE"]

#: a log whose steps all lie within this fraction of their mean is uniform (kept as it is)
UNIFORM_TOLERANCE = 1e-3
#: |q| above this (rad) on a revolute joint cannot be a joint angle
MAX_REVOLUTE_ANGLE = 4 * np.pi


@dataclass(frozen=True)
class LogSpec:
    """Where the signals of a log are and how to turn them into joint positions and torques (the
    identification config's ``data:`` section, resolved; see the module docstring)."""

    files: tuple[Path, ...]
    time_column: str = "time"
    position: str = "q"
    torque: str = "tau"
    velocity: str | None = "v"
    acceleration: str | None = "a"
    resample_hz: float | str | None = "auto"
    rows: tuple[int, int] | None = None
    window_s: tuple[float, float] | None = None
    torque_gain: np.ndarray | None = None
    transmission: np.ndarray | None = None
    format: str = "auto"  # csv, parquet, rosbag; auto: by the file's name
    topic: str | None = None  # a bag's JointState topic; None: its only one


@dataclass
class LogReport:
    """What reading a log did (JSON-ready)."""

    files: list[str]
    rows_read: int
    repeats_dropped: int
    step_min_s: float
    step_median_s: float
    step_max_s: float
    gaps: int  # steps longer than 1.5 median steps (dropped samples)
    resampled: bool
    rate_hz: float
    samples: int
    start_s: float
    end_s: float
    columns: dict[str, list[str]] = field(default_factory=dict)
    format: str = "csv"
    clock: str = ""  # where the time came from (a bag: header stamps or receive times)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _is_template(pattern: str) -> bool:
    """Whether a column pattern names joints (``{joint}`` or ``{i}``) rather than being a prefix."""
    return "{joint}" in pattern or "{i}" in pattern


def column_names(pattern: str, joints: Sequence[str]) -> list[str]:
    """The column of every joint: ``pattern`` with ``{joint}`` and ``{i}`` filled, or ``pattern[i]``."""
    if _is_template(pattern):
        try:
            return [pattern.format(joint=name, i=i + 1) for i, name in enumerate(joints)]
        except (KeyError, IndexError, ValueError) as exc:
            raise DataError(f"column pattern {pattern!r}: only {{joint}} and {{i}} can be filled ({exc})") from None
    return [f"{pattern}[{i + 1}]" for i in range(len(joints))]


@dataclass
class _Table:
    path: Path
    header: list[str]  # every column name of the file
    names: list[str]  # the columns of ``values``
    values: np.ndarray  # (rows, columns)
    time: np.ndarray
    repeats: int
    format: str = "csv"
    clock: str = ""


def _read_table(
    path: Path, time_column: str, wanted: set[str], fmt: str = "auto", topic: str | None = None, joints=()
) -> _Table:
    log = read_columns(path, wanted | {time_column}, fmt, topic, list(joints))
    header = log.header
    if time_column not in header:
        shown = ", ".join(header[:12]) + (", ..." if len(header) > 12 else "")
        raise DataError(f"{path}: no time column {time_column!r} (data.time_column); the columns are {shown}")
    names = list(log.values)
    values = np.column_stack([log.values[k] for k in names])
    if values.shape[0] == 0:
        raise DataError(f"{path}: no data rows")
    time = log.values[time_column]
    repeat = np.zeros(len(time), dtype=bool)
    repeat[1:] = np.all(values[1:] == values[:-1], axis=1)
    kept, time = values[~repeat], time[~repeat]
    if not np.isfinite(time).all():
        k = int(np.flatnonzero(~np.isfinite(time))[0])
        raise DataError(f"{path}: time column {time_column!r} has a missing or non-finite value (kept row {k + 1})")
    step = np.diff(time)
    if np.any(step <= 0):
        k = int(np.flatnonzero(step <= 0)[0])
        raw = np.flatnonzero(~repeat)  # data row numbers of the kept rows
        raise DataError(
            f"{path}: time must increase; data row {raw[k + 1] + 1} (t = {time[k + 1]:.9g} s) does not come after "
            f"row {raw[k] + 1} (t = {time[k]:.9g} s) and is not an exact repeat of it"
        )
    return _Table(path, header, names, kept, time, int(repeat.sum()), log.format, log.clock)


def _tables(spec: LogSpec, joints: Sequence[str], wanted: set[str]) -> tuple[list[_Table], LogSpec]:
    """The spec's files read, and the spec their columns are found with: a bag's own patterns."""
    paths = [Path(f) for f in spec.files]
    if any(p.exists() and log_format(p, spec.format) == "rosbag" for p in paths):
        if len(paths) > 1:
            raise DataError(f"a ROS bag is read alone: give one bag as data.file, not {len(paths)} files")
        table = _read_table(paths[0], "time", set(), "rosbag", spec.topic, joints)
        velocity = BAG_COLUMNS["velocity"] if f"velocity[{joints[0]}]" in table.header else None
        return [table], replace(
            spec,
            time_column="time",
            position=BAG_COLUMNS["position"],
            torque=BAG_COLUMNS["torque"],
            velocity=velocity,
            acceleration=None,
        )
    return [_read_table(p, spec.time_column, wanted, spec.format) for p in paths], spec


def _columns(tables: list[_Table], names: list[str], what: str) -> tuple[np.ndarray, list[np.ndarray]]:
    """Which table holds each column (index) and its values."""
    where, values = [], []
    for name in names:
        hits = [k for k, t in enumerate(tables) if name in t.names]
        if not hits:
            headers = "; ".join(
                f"{t.path.name}: {', '.join(t.header[:10])}{', ...' if len(t.header) > 10 else ''}" for t in tables
            )
            raise DataError(f"no {what} column {name!r} in the data files (headers: {headers})")
        k = hits[0]
        column = tables[k].values[:, tables[k].names.index(name)]
        bad = ~np.isfinite(column)
        if bad.any():
            raise DataError(
                f"{tables[k].path}: column {name!r} has {int(bad.sum())} NaN or infinite values "
                f"(first at kept row {int(np.flatnonzero(bad)[0]) + 1}); remove or interpolate them"
            )
        where.append(k)
        values.append(column)
    return np.array(where), values


def read_log(
    spec: LogSpec, joints: Sequence[str], revolute: Sequence[bool] | None = None
) -> tuple[Recording, LogReport]:
    """The uniformly sampled joint-side recording of ``spec``'s log for ``joints`` (URDF joint
    names, the model's order) and what was done to get it (module docstring). ``revolute``:
    which joints are revolute, for the units check (default all)."""
    if not spec.files:
        raise DataError("no data file given")
    n = len(joints)

    def signal_columns(spec: LogSpec) -> dict[str, list[str] | None]:
        return {
            "position": column_names(spec.position, joints),
            "torque": column_names(spec.torque, joints),
            "velocity": None if spec.velocity is None else column_names(spec.velocity, joints),
            "acceleration": None if spec.acceleration is None else column_names(spec.acceleration, joints),
        }

    wanted = {name for names in signal_columns(spec).values() for name in names or []}
    tables, spec = _tables(spec, joints, wanted)
    signals = signal_columns(spec)
    found: dict[str, tuple[np.ndarray, list[np.ndarray]]] = {}
    for what, names in signals.items():
        if names is None:
            continue
        prefix_only = not _is_template(getattr(spec, what))
        present = all(any(name in t.names for t in tables) for name in names)
        if what in ("velocity", "acceleration") and prefix_only and not present:
            signals[what] = None  # a prefix such as tarek's own v[i]: used when present
            continue
        found[what] = _columns(tables, names, what)
    first = tables[0].time
    start, end = max(t.time[0] for t in tables), min(t.time[-1] for t in tables)
    if spec.rows is not None:
        a, b = spec.rows
        if not 1 <= a < b <= len(first):
            raise DataError(
                f"{tables[0].path}: data.rows [{a}, {b}]: the file has {len(first)} rows (after exact repeats)"
            )
        start, end = max(start, first[a - 1]), min(end, first[b - 1])
    if spec.window_s is not None:
        start, end = max(start, spec.window_s[0]), min(end, spec.window_s[1])
    if not end > start:
        raise DataError(f"data window [{start:.6g}, {end:.6g}] s is empty: the files' times and the window do not meet")
    inside = (first >= start - 1e-12) & (first <= end + 1e-12)
    steps = np.diff(first[inside]) if inside.sum() > 1 else np.array([np.nan])
    mean = (first[inside][-1] - first[inside][0]) / max(1, inside.sum() - 1)
    same_clock = all(len(t.time) == len(first) and np.array_equal(t.time, first) for t in tables)
    uniform = same_clock and bool(np.abs(steps - mean).max() <= UNIFORM_TOLERANCE * mean)
    rate = spec.resample_hz
    if rate is None and not uniform:
        raise DataError(
            f"{tables[0].path}: the samples are not uniformly spaced in time (steps {np.nanmin(steps):.6g} to "
            f"{np.nanmax(steps):.6g} s{'' if same_clock else ', and the files have different clocks'}); "
            "set data.resample_hz (a rate in Hz, or auto)"
        )
    resampled = not (uniform and rate in (None, "auto"))
    if resampled:
        hz = float(1.0 / np.median(steps)) if rate == "auto" else float(rate)  # type: ignore[arg-type]
        count = int(np.floor((end - start) * hz * (1 + 1e-12))) + 1
        t = start + np.arange(count) / hz
    else:
        t = first[inside]
        hz = 1.0 / mean

    def series(what: str) -> np.ndarray | None:
        if what not in found:
            return None
        where, columns = found[what]
        if not resampled:
            return np.column_stack([c[inside] for c in columns])
        return np.column_stack([np.interp(t, tables[k].time, c) for k, c in zip(where, columns, strict=True)])

    q, tau, v, acc = (series(w) for w in ("position", "torque", "velocity", "acceleration"))
    assert q is not None and tau is not None
    if spec.torque_gain is not None:
        tau = tau * np.broadcast_to(np.asarray(spec.torque_gain, float), (n,))
    if spec.transmission is not None:
        R = np.asarray(spec.transmission, float)
        if R.shape != (n, n):
            raise DataError(f"data.transmission must be {n} x {n} (one row per joint), got {R.shape}")
        if abs(np.linalg.det(R)) < 1e-12:
            raise DataError("data.transmission is singular: motor-side positions would not determine the joints'")
        q, v, acc = (None if x is None else np.linalg.solve(R, x.T).T for x in (q, v, acc))
        tau = tau @ R  # tau = R^T tau_m, row by row
    assert q is not None
    revolute = [True] * n if revolute is None else list(revolute)
    for j, name in enumerate(joints):
        if revolute[j] and np.abs(q[:, j]).max() > MAX_REVOLUTE_ANGLE:
            raise DataError(
                f"column {signals['position'][j]!r} (joint {name}): |q| reaches {np.abs(q[:, j]).max():.4g} rad, "  # type: ignore[index]
                "more than 4 pi for a revolute joint: are the positions in degrees, or motor-side without "
                "data.transmission?"
            )
    all_steps = np.diff(first)  # the clock's steps (the first file's; a ROS export's files share it)
    report = LogReport(
        files=[str(f) for f in spec.files],
        rows_read=int(sum(len(tb.time) + tb.repeats for tb in tables)),
        repeats_dropped=int(sum(tb.repeats for tb in tables)),
        step_min_s=float(all_steps.min()),
        step_median_s=float(np.median(all_steps)),
        step_max_s=float(all_steps.max()),
        gaps=int(np.sum(all_steps > 1.5 * np.median(all_steps))),
        resampled=resampled,
        rate_hz=hz,
        samples=len(t),
        start_s=float(t[0]),
        end_s=float(t[-1]),
        columns={k: v for k, v in signals.items() if v is not None and k in found},
        format=tables[0].format,
        clock=tables[0].clock or f"time column {spec.time_column!r}",
    )
    source = ", ".join(str(f) for f in spec.files)
    return Recording(t, q, tau, v, acc, source), report


def recorded_positions(spec: LogSpec, joints: Sequence[str]) -> dict[str, float]:
    """The mean recorded position of each of ``joints`` over the whole log (every row of its
    files: ``rows`` and ``window_s`` do not apply), for joints the model locks where the robot
    held them; the position pattern must name joints."""
    tables, used = _tables(spec, joints, set(column_names(spec.position, joints)))
    if not _is_template(used.position):
        raise DataError(
            f"locked_positions: recorded needs data.position_column with {{joint}} (got {spec.position!r}): "
            "the locked joints' columns are found by name"
        )
    if "{i}" in used.position:
        raise DataError("locked_positions: recorded needs {joint} in data.position_column, not {i}")
    out = {}
    for name, column in zip(joints, column_names(used.position, joints), strict=True):
        _, (values,) = _columns(tables, [column], "position")
        out[name] = float(np.mean(values))
    return out
