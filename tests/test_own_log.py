"""The own-log case of issue 28: a 3 s xArm7 log made from a `tarek run` timeseries.csv (generic_pid
on example-robot-data's xarm7), written the way a user's tools write it (pyarrow.csv.write_csv:
quoted header names, columns time, q1..q7, tau1..tau7, no velocities), identified with a config
of two keys. Before: the default decimation kept 11 samples for 43 parameters, and the
physically consistent step crashed with `numpy.linalg.LinAlgError: Eigenvalues did not converge`
(a traceback); the header gave `no time column 'time'`. Now it ends with a message; the same
log as Parquet and as a ROS 2 MCAP bag identifies exactly like the CSV (estimates to 1e-9
relative: the numbers are the same float64, only the bag's clock is rounded to nanoseconds)."""

import json

import numpy as np
import pytest
import yaml
from bag_support import write_bag

from tarek.apps.cli import main
from tarek.errors import DataError
from tarek.identification.config import load_identification_config
from tarek.identification.workflow import run_identification

JOINTS = [f"joint{i}" for i in range(1, 8)]
PARAMETERS = 43  # xarm7's base parameters
START_NS = 1_766_534_400_000_000_000


@pytest.fixture(scope="module")
def own_log(tmp_path_factory):
    """The run's positions and torques as (CSV, Parquet, MCAP bag), and the identification config."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    folder = tmp_path_factory.mktemp("own_log")
    run = folder / "run"
    assert main(["run", "generic_pid", "--set", "robot=xarm7", "--out", str(run), "--quiet", "--no-plots"]) == 0
    series = pcsv.read_csv(run / "timeseries.csv")
    t = series.column("time").to_numpy()
    q = np.column_stack([series.column(f"q[{i}]").to_numpy() for i in range(1, 8)])
    tau = np.column_stack([series.column(f"tau[{i}]").to_numpy() for i in range(1, 8)])
    assert len(t) == 3000 and t[-1] == pytest.approx(2.999)
    columns = {"time": t, **{f"q{i + 1}": q[:, i] for i in range(7)}, **{f"tau{i + 1}": tau[:, i] for i in range(7)}}
    table = pa.table(columns)
    pcsv.write_csv(table, folder / "xarm7.csv")
    pq.write_table(table, folder / "xarm7.parquet")
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS2_HUMBLE).types
    Time, Header, JointState = (types[k] for k in ("builtin_interfaces/msg/Time", "std_msgs/msg/Header",
                                                   "sensor_msgs/msg/JointState"))  # fmt: skip
    messages = []
    for k in range(len(t)):
        ns = START_NS + round(t[k] * 1e9)
        stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        messages.append(
            (ns, JointState(Header(stamp, "base"), JOINTS[::-1], q[k, ::-1].copy(), np.zeros(0), tau[k, ::-1].copy()))
        )
    write_bag(folder / "xarm7_bag", "mcap", {"/xarm/joint_states": messages})
    config = folder / "xarm7_identify.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "robot": "xarm7",
                "data": {"position_column": "q{i}", "torque_column": "tau{i}", "velocity_column": None},
            }
        )
    )
    assert (folder / "xarm7.csv").read_text().startswith('"time","q1","q2"')
    return folder, config


def _identify(config, data, out, *sets):
    return main(["identify", str(config), "--data", str(data), "--out", str(out), "--no-plots", "--quiet",
                 *[a for s in sets for a in ("--set", s)]])  # fmt: skip


def test_the_issues_log_ends_with_a_message_that_says_what_to_do(own_log, tmp_path, capsys):
    folder, config = own_log
    assert _identify(config, folder / "xarm7.csv", tmp_path / "id") == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 2  # 'identifying ...' and the one-line error
    assert "tarek: error:" in err and "the log does not excite every parameter" in err
    assert "above estimation.max_condition_number = 100" in err and "`tarek identify` with an excitation:" in err
    assert "least excited combination of parameters, here of mcx_3, " in err
    assert float(err.split("condition number is ")[1].split(",")[0]) > 100  # measured 640
    assert not (tmp_path / "id").exists()


def test_the_default_decimation_keeps_ten_equations_per_parameter(own_log):
    """3 s at 1 kHz, the last quarter held out, 0.2 s Savitzky-Golay window (201 samples): one per
    window kept 11 samples; the default now keeps ceil(10 * 43 / 7) = 62 or more."""
    folder, config = own_log
    c, file = load_identification_config(
        config, ["estimation.max_condition_number=1000", "physically_consistent.enabled=false"]
    )
    run = run_identification(c, file, folder / "xarm7.csv")
    raw = 2250 - 2 * 100  # the fitting part without the filter's half windows
    assert len(run.names) == PARAMETERS and run.fit.decimate == raw // 62 == 33
    assert run.fit.count == -(-raw // 33) >= 62 and run.estimate.rows == 7 * run.fit.count
    (folder / "xarm7.log").write_bytes((folder / "xarm7.parquet").read_bytes())  # Parquet by data.format
    sets = ["estimation.max_condition_number=1000", "physically_consistent.enabled=false", "data.format=parquet"]
    same = run_identification(*load_identification_config(config, sets), folder / "xarm7.log")
    assert np.array_equal(same.estimate.values, run.estimate.values)
    c, file = load_identification_config(config, ["data.derivatives.decimate=201"])
    with pytest.raises(DataError, match=r"11 samples are kept for 43 parameters .*decimated by 201\): too few\."):
        run_identification(c, file, folder / "xarm7.csv")


@pytest.fixture(scope="module")
def identified(own_log, tmp_path_factory):
    """The three formats identified with the condition-number stop raised to 1000."""
    folder, config = own_log
    out = {}
    for name in ("xarm7.csv", "xarm7.parquet", "xarm7_bag"):
        target = tmp_path_factory.mktemp("id")
        assert _identify(config, folder / name, target, "estimation.max_condition_number=1000") == 0
        out[name] = json.loads((target / "identification.json").read_text()), target
    return out


def test_parquet_and_a_ros2_mcap_bag_identify_like_the_csv(identified):
    csv_report, _ = identified["xarm7.csv"]
    estimate = np.array(csv_report["estimate"])
    assert csv_report["fit_samples"] == 63 and csv_report["data"]["format"] == "csv"
    for name, fmt in (("xarm7.parquet", "parquet"), ("xarm7_bag", "rosbag")):
        report, _ = identified[name]
        assert report["data"]["format"] == fmt
        assert report["fit_samples"] == csv_report["fit_samples"]
        assert report["fit_equations"] == csv_report["fit_equations"]
        assert report["data"]["samples"] == csv_report["data"]["samples"] == 3000
        assert np.allclose(report["estimate"], estimate, rtol=1e-9, atol=1e-9 * np.abs(estimate).max()), name
    assert identified["xarm7_bag"][0]["data"]["clock"] == "/xarm/joint_states: header stamps, from the first message's"


def test_a_validation_worse_than_the_urdf_is_a_warning(identified):
    report, _ = identified["xarm7.csv"]
    ours, nominal = report["validation_torque_rms_nm"], report["validation_torque_rms_nominal_nm"]
    worse = [JOINTS[j] for j in range(7) if ours[j] > nominal[j]]
    assert worse  # a single 15 deg cosine on every joint: the URDF (the plant itself) predicts better
    (warning,) = [w for w in report["warnings"] if "worse than the nominal URDF" in w]
    assert all(f"{j} (" in warning for j in worse) and sum(f"{j} (" in warning for j in JOINTS) == len(worse)


def test_a_numerical_failure_of_the_consistent_step_is_reported_and_the_least_squares_result_written(
    own_log, tmp_path, capsys, monkeypatch
):
    """The consistent step's optimizer ends with the first link's mass at 0 (its log-Cholesky
    exponential underflowed), where Pinocchio's inertia (c = mc / m) is NaN and eigvalsh raised
    'Eigenvalues did not converge' (the issue's traceback). On the issue's machine decimate 38 on
    this log ended there by itself; whether it does depends on the processor's BLAS kernels (an
    AMD EPYC's OpenBLAS path ends at a consistent estimate), so the optimizer's end point is put
    there: body 1's alpha at -400, e^(2 alpha) = 0 in float64."""
    import tarek.identification.consistent as consistent

    solve = consistent.least_squares

    def ends_with_body_1_massless(*args, **kwargs):
        result = solve(*args, **kwargs)
        result.x = result.x.copy()
        result.x[0] = -400.0  # body 1's alpha: xi = (alpha, d1, ...) of the first body
        return result

    monkeypatch.setattr(consistent, "least_squares", ends_with_body_1_massless)
    folder, config = own_log
    sets = ("estimation.max_condition_number=1000", "data.derivatives.decimate=38")
    assert _identify(config, folder / "xarm7.csv", tmp_path, *sets) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    report = json.loads((tmp_path / "identification.json").read_text())
    assert "physically_consistent" not in report and not (tmp_path / "identified.urdf").exists()
    failure = report["physically_consistent_failed"]
    assert failure.startswith("FloatingPointError: its optimizer drove the mass of body 1")
    assert "warning: the physically consistent estimate failed (FloatingPointError" in captured.out
    assert "warning: the estimate predicts the validation torques worse than the nominal URDF on " in captured.out
    assert np.isfinite(report["estimate"]).all() and report["fit_samples"] == -(-2050 // 38) == 54
