"""Log files as robots record them (tarek.identification.log_files, through read_log): one log
written in every CSV dialect tarek reads, as Parquet and as ROS 1 / ROS 2 (sqlite3, MCAP) bags
made by rosbags' own writers, reads back to the same recording. The oracle is the numbers
written: CSV numbers are written with repr (exact round trip), Parquet and bags carry float64,
so positions and torques must come back bit for bit; a bag's time is integer nanoseconds, so its
clock agrees to 1e-12 s. Bad logs are one error naming what was found."""

import numpy as np
import pytest
from bag_support import write_bag

from tarek.errors import DataError
from tarek.identification.logs import LogSpec, read_log

JOINTS = ["shoulder", "elbow"]
N = 200
DT = 1e-3


def _motion():
    t = np.arange(N) * DT
    q = np.column_stack([0.3 * np.sin(5 * t), 0.2 * np.cos(7 * t)])
    v = np.column_stack([1.5 * np.cos(5 * t), -1.4 * np.sin(7 * t)])
    tau = np.column_stack([2.0 + np.sin(t), -1.0 + 0.5 * t])
    return t, q, v, tau


HEADER = ["time", "q[1]", "q[2]", "v[1]", "v[2]", "tau[1]", "tau[2]"]


def _rows():
    t, q, v, tau = _motion()
    return np.column_stack([t, q, v, tau])


def _text(delimiter=",", quote=False, comments=False, blanks=False, spaces=False) -> str:
    """The log as text; ``quote``: every cell quoted (QUOTE_ALL), or "names" only; ``spaces``
    after each delimiter."""

    def cell(x):
        text = x if isinstance(x, str) else repr(float(x))
        quoted = quote is True or (quote == "names" and isinstance(x, str))
        return (" " if spaces else "") + (f'"{text}"' if quoted else text)

    lines = ["# a logger's preamble", "# recorded 2026-12-24"] if comments else []
    lines.append(delimiter.join(cell(h) for h in HEADER))
    for k, row in enumerate(_rows()):
        if comments and k == 50:
            lines.append("# operator: pause")
        if blanks and k % 40 == 0:
            lines.append("")
        lines.append(delimiter.join(cell(x) for x in row))
    return "\n".join(lines) + "\n"


def _expected():
    t, q, v, tau = _motion()
    return t, q, v, tau


@pytest.mark.parametrize(
    "name, text",
    [
        ("plain.csv", _text()),
        ("quoted.csv", _text(quote=True)),
        ("semicolon.csv", _text(";", comments=True, blanks=True)),
        ("tabs.tsv", _text("\t", spaces=True, comments=True)),
        ("spaced.txt", _text(",", quote="names", spaces=True, blanks=True)),
    ],
)
def test_every_csv_dialect_reads_the_numbers_written(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    rec, report = read_log(LogSpec((tmp_path / name,)), JOINTS)
    t, q, v, tau = _expected()
    assert report.format == "csv" and report.rows_read == N and not report.resampled
    assert np.array_equal(rec.t, t) and np.array_equal(rec.q, q) and np.array_equal(rec.tau, tau)
    assert np.array_equal(rec.v, v)


def test_the_header_pyarrow_writes_and_parquet(tmp_path):
    """pyarrow.csv.write_csv quotes every header name ("time","q[1]",...): the issue's log."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    table = pa.table({h: _rows()[:, k] for k, h in enumerate(HEADER)})
    pcsv.write_csv(table, tmp_path / "arrow.csv")
    assert (tmp_path / "arrow.csv").read_text().startswith('"time","q[1]"')
    pq.write_table(table, tmp_path / "log.parquet")
    t, q, v, tau = _expected()
    for name in ("arrow.csv", "log.parquet"):
        rec, report = read_log(LogSpec((tmp_path / name,)), JOINTS)
        assert np.array_equal(rec.t, t) and np.array_equal(rec.q, q) and np.array_equal(rec.tau, tau), name
        assert np.array_equal(rec.v, v)
    assert report.format == "parquet"
    # the format by an explicit key: a Parquet file with another name
    (tmp_path / "log.dat").write_bytes((tmp_path / "log.parquet").read_bytes())
    rec, _ = read_log(LogSpec((tmp_path / "log.dat",), format="parquet"), JOINTS)
    assert np.array_equal(rec.q, q)
    with pytest.raises(DataError, match="cannot read the numbers"):
        read_log(LogSpec((tmp_path / "log.dat",)), JOINTS)  # read as CSV by its name


def test_a_missing_column_names_the_columns_found_without_quotes(tmp_path):
    import pyarrow as pa
    import pyarrow.csv as pcsv

    table = pa.table({h: _rows()[:, k] for k, h in enumerate(HEADER) if h != "tau[2]"})
    pcsv.write_csv(table, tmp_path / "arrow.csv")
    with pytest.raises(DataError) as error:
        read_log(LogSpec((tmp_path / "arrow.csv",)), JOINTS)
    message = str(error.value)
    assert "no torque column 'tau[2]'" in message and "arrow.csv: time, q[1], q[2], v[1], v[2], tau[1]" in message
    assert '"' not in message and "\n" not in message
    with pytest.raises(DataError, match=r"no time column 'stamp' \(data.time_column\); the columns are time, q\[1\]"):
        read_log(LogSpec((tmp_path / "arrow.csv",), time_column="stamp"), JOINTS)
    (tmp_path / "text.csv").write_text("time;q[1];q[2];tau[1];tau[2]\n0;1;2;3;4\n0,1;1;2;3;4\n")
    with pytest.raises(DataError, match=r"text.csv: cannot read the numbers \(.*column 'time'.*'0,1'; decimal commas"):
        read_log(LogSpec((tmp_path / "text.csv",)), JOINTS)


# ------------------------------------------------------------------ ROS bags
def _joint_states(typestore, stamps_ns, receive_ns, names, velocity=True):
    """JointState messages of the motion: joints in ``names``' order (extra ones get zeros)."""
    T = typestore.types
    Time, Header, JointState = (T[k] for k in ("builtin_interfaces/msg/Time", "std_msgs/msg/Header",
                                               "sensor_msgs/msg/JointState"))  # fmt: skip
    _, q, v, tau = _motion()
    extra = {"seq": 0} if "seq" in Header.__dataclass_fields__ else {}
    order = [JOINTS.index(n) if n in JOINTS else None for n in names]

    def pick(x, k):
        return np.array([x[k, i] if i is not None else 0.0 for i in order])

    for k, (stamp, received) in enumerate(zip(stamps_ns, receive_ns, strict=True)):
        yield (
            int(received),
            JointState(
                header=Header(stamp=Time(sec=int(stamp) // 10**9, nanosec=int(stamp) % 10**9), frame_id="", **extra),
                name=list(names),
                position=pick(q, k),
                velocity=pick(v, k) if velocity else np.zeros(0),
                effort=pick(tau, k),
            ),
        )


def _typestore(kind):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)


START_NS = 1_766_534_400_123_456_789  # a header stamp of 2025: seconds since 1970


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
def test_a_bag_of_joint_states_reads_like_the_csv(tmp_path, kind):
    """Joints in another order, a gripper joint the robot does not have (ignored); the clock is the
    header stamp (receive times jittered by up to 0.4 ms, which must not matter)."""
    stamps = START_NS + np.arange(N) * 1_000_000
    received = stamps + np.random.default_rng(0).integers(0, 400_000, N)
    names = ["elbow", "gripper", "shoulder"]
    path = tmp_path / ("log.bag" if kind == "ros1" else "log")
    write_bag(path, kind, {"/joint_states": list(_joint_states(_typestore(kind), stamps, received, names))})
    t, q, v, tau = _expected()
    files = [path] if kind == "ros1" else [path, next(path.glob("*.db3" if kind == "sqlite3" else "*.mcap"))]
    for file in files:  # a ROS 2 bag by its folder or by its storage file
        rec, report = read_log(LogSpec((file,)), JOINTS)
        assert report.format == "rosbag" and "header stamps" in report.clock and not report.resampled
        assert np.allclose(rec.t, t, rtol=0, atol=1e-12)
        assert np.array_equal(rec.q, q) and np.array_equal(rec.tau, tau) and np.array_equal(rec.v, v)
        assert report.columns["torque"] == ["effort[shoulder]", "effort[elbow]"]


def test_a_bag_with_zero_stamps_uses_its_receive_times_and_velocity_is_optional(tmp_path):
    received = START_NS + np.arange(N) * 1_000_000
    messages = list(_joint_states(_typestore("mcap"), np.zeros(N), received, JOINTS, velocity=False))
    write_bag(tmp_path / "bag", "mcap", {"/arm/joint_states": messages})
    rec, report = read_log(LogSpec((tmp_path / "bag",)), JOINTS)
    assert report.clock == "/arm/joint_states: bag receive times (every header stamp is zero), from the first message's"
    assert rec.v is None and "velocity" not in report.columns
    assert np.allclose(rec.t, _expected()[0], rtol=0, atol=1e-12) and np.array_equal(rec.q, _expected()[1])


def test_bag_topics_and_joints_are_chosen_by_name_with_errors_that_list_what_is_there(tmp_path):
    stamps = START_NS + np.arange(N) * 1_000_000
    ts = _typestore("sqlite3")
    arm = list(_joint_states(ts, stamps, stamps, JOINTS))
    gripper = list(_joint_states(ts, stamps, stamps, ["finger"]))
    write_bag(tmp_path / "two", "sqlite3", {"/arm/joint_states": arm, "/gripper/joint_states": gripper})
    with pytest.raises(DataError, match=r"give data.topic.*its JointState topics: /arm/joint_states, /gripper/joint"):
        read_log(LogSpec((tmp_path / "two",)), JOINTS)
    with pytest.raises(DataError, match=r"no sensor_msgs/JointState topic '/joint_states' \(data.topic\); its Joint"):
        read_log(LogSpec((tmp_path / "two",), topic="/joint_states"), JOINTS)
    rec, _ = read_log(LogSpec((tmp_path / "two",), topic="/arm/joint_states"), JOINTS)
    assert np.array_equal(rec.q, _expected()[1])
    with pytest.raises(DataError, match=r"topic /gripper/joint_states: no message has the robot's joints shoulder, "
                                        r"elbow \(the topic's joints: finger\)"):  # fmt: skip
        read_log(LogSpec((tmp_path / "two",), topic="/gripper/joint_states"), JOINTS)
    write_bag(tmp_path / "short", "sqlite3", {"/joint_states": list(_joint_states(ts, stamps, stamps, ["shoulder"]))})
    with pytest.raises(DataError, match=r"a message has shoulder but not elbow"):
        read_log(LogSpec((tmp_path / "short",)), JOINTS)
    with pytest.raises(DataError, match="a ROS bag is read alone"):
        read_log(LogSpec((tmp_path / "short", tmp_path / "two")), JOINTS)
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="a folder without metadata.yaml"):
        read_log(LogSpec((tmp_path / "empty",)), JOINTS)


def test_a_locked_joint_at_its_recorded_position_in_a_bag(tmp_path):
    """locked_positions: recorded reads a bag's joint by name (the mean over every message)."""
    from tarek.identification.logs import recorded_positions

    stamps = START_NS + np.arange(N) * 1_000_000
    write_bag(tmp_path / "b.bag", "ros1", {"/joint_states": list(_joint_states(_typestore("ros1"), stamps, stamps,
                                                                                 ["elbow", "shoulder"]))})  # fmt: skip
    means = recorded_positions(LogSpec((tmp_path / "b.bag",)), ["elbow"])
    assert means == {"elbow": pytest.approx(float(np.mean(_expected()[1][:, 1])), rel=1e-15)}
