"""Real-log input (tarek.identification.logs) on small synthetic logs with a known answer: a
jittered PC clock with exact repeats and dropped samples, one file per signal, columns by joint
name, effort gains, a coupled (motor-side) transmission, windows; bad logs are one clear error
naming the file, the column and the problem. And the shipped TIAGo recording end to end."""

import json
from pathlib import Path

import numpy as np
import pytest

from tarek.apps.cli import main
from tarek.errors import DataError
from tarek.identification.logs import LogSpec, read_log

JOINTS = ["shoulder", "elbow"]
CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DATA = CONFIGS.parent / "data" / "tiago"


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(f"{x:.17g}" for x in r) for r in rows) + "\n")


def _motion(t):
    q = np.column_stack([0.3 * np.sin(t), 0.2 * np.cos(2 * t)])
    tau = np.column_stack([2.0 + np.sin(t), -1.0 + 0.5 * t])  # linear in t between samples: exact interpolation
    return q, tau


@pytest.fixture
def pc_clock():
    """About 100 Hz with +-2 ms jitter, 3 exact repeats and 4 dropped samples."""
    rng = np.random.default_rng(0)
    t = np.arange(400) * 0.01 + rng.uniform(-0.002, 0.002, 400)
    t[0] = 0.0
    t = np.delete(t, [50, 51, 200, 300])
    return t


def test_a_jittered_log_in_three_files_is_resampled_by_joint_name(tmp_path, pc_clock):
    t = pc_clock
    q, tau = _motion(t)
    repeats = [10, 11, 120]  # exact repeated rows, as a logger writes them when a message is late
    idx = np.sort(np.concatenate([np.arange(len(t)), repeats]))
    _write(tmp_path / "pos.csv", ["stamp", *(f"- {j}_position" for j in JOINTS)], np.column_stack([t, q])[idx])
    _write(tmp_path / "eff.csv", ["stamp", *(f"- {j}_effort" for j in JOINTS), "- gripper_effort"],
           np.column_stack([t, tau / [2.0, -4.0], np.zeros(len(t))])[idx])  # fmt: skip
    spec = LogSpec(
        (tmp_path / "pos.csv", tmp_path / "eff.csv"),
        time_column="stamp",
        position="- {joint}_position",
        torque="- {joint}_effort",
        velocity=None,
        acceleration=None,
        resample_hz=100.0,
        torque_gain=np.array([2.0, -4.0]),
    )
    rec, report = read_log(spec, JOINTS)
    assert report.repeats_dropped == 2 * len(repeats) and report.rows_read == 2 * len(idx)
    assert report.resampled and report.rate_hz == 100.0 and report.gaps == 3  # the three runs of drops
    assert 0.006 < report.step_min_s < report.step_median_s < report.step_max_s < 0.035
    assert np.allclose(np.diff(rec.t), 0.01, rtol=1e-9, atol=1e-12) and rec.t[0] == 0.0
    expected_q, _ = _motion(rec.t)
    # linear interpolation between raw samples h apart: error below h^2/8 max|q''| (h: the largest
    # raw step, across the dropped samples; max|q''| = 0.8 rad/s^2)
    h = report.step_max_s
    assert np.abs(rec.q - expected_q).max() < h**2 / 8 * 0.8
    # tau is affine in t except sin(t) on joint 1: joint 2 interpolates exactly, gains applied
    assert np.allclose(rec.tau[:, 1], -1.0 + 0.5 * rec.t, atol=1e-12)
    assert np.abs(rec.tau[:, 0] - (2.0 + np.sin(rec.t))).max() < h**2 / 8


def test_a_uniform_log_is_kept_as_it_is_and_a_non_uniform_one_is_refused_without_resampling(tmp_path, pc_clock):
    t = np.arange(300) * 1e-3
    q, tau = _motion(t)
    _write(tmp_path / "run.csv", ["time", "q[1]", "q[2]", "tau[1]", "tau[2]", "other"], np.column_stack([t, q, tau, t]))
    rec, report = read_log(LogSpec((tmp_path / "run.csv",)), JOINTS)
    assert not report.resampled and np.array_equal(rec.t, t) and np.array_equal(rec.q, q)
    q2, tau2 = _motion(pc_clock)
    _write(tmp_path / "pc.csv", ["time", "q[1]", "q[2]", "tau[1]", "tau[2]"], np.column_stack([pc_clock, q2, tau2]))
    with pytest.raises(DataError, match=r"pc.csv: the samples are not uniformly spaced.*set data.resample_hz"):
        read_log(LogSpec((tmp_path / "pc.csv",), resample_hz=None), JOINTS)
    rec, report = read_log(LogSpec((tmp_path / "pc.csv",)), JOINTS)  # auto: the median step
    assert report.resampled and abs(report.rate_hz - 100.0) < 2.0


def test_windows_by_rows_and_time(tmp_path):
    t = np.arange(1000) * 0.01
    q, tau = _motion(t)
    _write(tmp_path / "log.csv", ["time", "q[1]", "q[2]", "tau[1]", "tau[2]"], np.column_stack([t, q, tau]))
    rec, report = read_log(LogSpec((tmp_path / "log.csv",), rows=(101, 600)), JOINTS)
    assert rec.t[0] == pytest.approx(1.0) and rec.t[-1] == pytest.approx(5.99) and len(rec.t) == 500
    rec, _ = read_log(LogSpec((tmp_path / "log.csv",), rows=(101, 600), window_s=(2.0, 9.0)), JOINTS)
    assert rec.t[0] == pytest.approx(2.0) and rec.t[-1] == pytest.approx(5.99)
    with pytest.raises(DataError, match=r"data.rows \[1, 5000\]: the file has 1000 rows"):
        read_log(LogSpec((tmp_path / "log.csv",), rows=(1, 5000)), JOINTS)


def test_a_coupled_motor_side_transmission(tmp_path):
    """A differential wrist: q_m = R q; the log is motor side. tau = R^T tau_m keeps the power."""
    R = np.array([[50.0, 50.0], [-50.0, 50.0]])
    t = np.arange(300) * 1e-3
    q, tau = _motion(t)
    q_m = q @ R.T
    tau_m = np.linalg.solve(R.T, tau.T).T
    _write(tmp_path / "m.csv", ["time", "qm[1]", "qm[2]", "tm[1]", "tm[2]"], np.column_stack([t, q_m, tau_m]))
    rec, _ = read_log(LogSpec((tmp_path / "m.csv",), position="qm", torque="tm", transmission=R), JOINTS)
    assert np.allclose(rec.q, q, atol=1e-13) and np.allclose(rec.tau, tau, atol=1e-12)
    assert np.allclose(
        np.sum(tau_m * np.gradient(q_m, t, axis=0), axis=1), np.sum(rec.tau * np.gradient(rec.q, t, axis=0), axis=1)
    )
    with pytest.raises(DataError, match="more than 4 pi for a revolute joint.*transmission"):
        read_log(LogSpec((tmp_path / "m.csv",), position="qm", torque="tm"), JOINTS)
    with pytest.raises(DataError, match="singular"):
        read_log(LogSpec((tmp_path / "m.csv",), position="qm", torque="tm", transmission=np.ones((2, 2))), JOINTS)


@pytest.mark.parametrize(
    "header, change, message",
    [
        (
            ["time", "q[1]", "q[2]", "tau[1]"],
            None,
            r"no torque column 'tau\[2\]' in the data files \(headers: bad.csv: time",
        ),
        (["t", "q[1]", "q[2]", "tau[1]", "tau[2]"], None, r"bad.csv: no time column 'time' \(data.time_column\)"),
        (None, ("nan", 7, 2), r"bad.csv: column 'q\[2\]' has 1 NaN or infinite values \(first at kept row 8\)"),
        (None, ("back", 30, 0), r"bad.csv: time must increase; data row 31 .* does not come after row 30"),
        (None, ("degrees", None, 1), r"column 'q\[1\]' \(joint shoulder\): \|q\| reaches .* degrees"),
    ],
)
def test_bad_logs_are_one_error_naming_the_file_the_column_and_the_problem(tmp_path, header, change, message):
    t = np.arange(100) * 0.01
    q, tau = _motion(t)
    rows = np.column_stack([t, q, tau])
    header = header or ["time", "q[1]", "q[2]", "tau[1]", "tau[2]"]
    if change is not None:
        kind, row, column = change
        if kind == "nan":
            rows[row, column] = np.nan
        elif kind == "back":
            rows[row, 0] = rows[row - 2, 0]
        else:
            rows[:, column] = np.rad2deg(rows[:, column]) * 100
    _write(tmp_path / "bad.csv", header, rows[:, : len(header)])
    with pytest.raises(DataError, match=message):
        read_log(LogSpec((tmp_path / "bad.csv",)), JOINTS)


def test_the_tiago_recording_identifies_from_its_raw_logs(tmp_path):
    """configs/identify_tiago.yaml on data/tiago/ as recorded (no conversion script): the held-out
    torque RMS of the estimate is below the nominal URDF's on every fitted joint."""
    assert main(["identify", "identify_tiago", "--out", str(tmp_path), "--no-plots", "--quiet"]) == 0
    report = json.loads((tmp_path / "identification.json").read_text())
    joints = report["joints"]
    assert joints[0] == "torso_lift_joint" and len(joints) == 8
    estimate, nominal = report["validation_torque_rms_nm"], report["validation_torque_rms_nominal_nm"]
    consistent = report["physically_consistent"]
    assert estimate[0] is None and nominal[0] is None  # the torso moves the model but is not fitted
    assert consistent["consistent"] and report["timings_s"]["consistent_s"] < 10
    for j in range(1, 8):
        assert estimate[j] < nominal[j], (joints[j], estimate[j], nominal[j])
        assert consistent["validation_torque_rms_nm"][j] < nominal[j], joints[j]
    moving, rest = report["validation_torque_rms_moving_nm"], report["validation_torque_rms_at_rest_nm"]
    assert moving[0] is None and all(m is not None and r is not None for m, r in zip(moving[1:], rest[1:], strict=True))
    names = report["names"]
    k = names.index("armature_1")
    assert report["estimate"][k] == 0.0 and report["std"][k] is None  # absorbed by arm_1's link
    from tarek.dynamics.model import RobotModel  # the identified arm, rotor inertias included, loads for experiments

    identified = RobotModel.load(tmp_path / "identified.urdf", joints=joints)
    armature = [consistent["estimate"][names.index(f"armature_{j}")] for j in range(1, 9)]
    assert np.allclose(identified.model.armature, armature, rtol=1e-12, atol=0)
    data = report["data"]
    assert data["resampled"] and data["rate_hz"] == 100.0 and 0.0076 < data["step_min_s"] < 0.0078
    assert data["step_max_s"] > 0.0123 - 1e-4 and data["samples"] == 5870


def _tiago(tmp_path, **changes):
    import yaml

    from tarek.identification.config import load_identification_config
    from tarek.identification.workflow import run_identification

    config = yaml.safe_load(open(CONFIGS / "identify_tiago.yaml"))
    for key, value in changes.items():
        node = config
        *path, last = key.split(".")
        for part in path:
            node = node[part]
        node[last] = value
    config["data"]["file"] = [str(CONFIGS / f) for f in config["data"]["file"]]
    config["physically_consistent"]["enabled"] = False
    (tmp_path / "tiago.yaml").write_text(yaml.safe_dump(config))
    return run_identification(*load_identification_config(tmp_path / "tiago.yaml"))


def test_a_joint_locked_where_the_log_holds_it_and_validation_by_time_window(tmp_path):
    """The torso locked at its recorded mean position instead of moving: arm_1's joint frame is
    higher than with the torso at its neutral 0 by exactly that mean; validation on a window of
    the log's own clock after the fitting rows."""
    arm = [f"arm_{i}_joint" for i in range(1, 8)]
    run = _tiago(
        tmp_path,
        joints=arm,
        locked_positions={"torso_lift_joint": "recorded"},
        **{
            "estimation.fit_joints": arm,
            "data.torque_gain": [13.6, 13.6, -8.7, -8.7, -20.5968, -20.5968, -20.5968],
            "data.rows": [921, 5000],
            "data.validation_window_s": [51.0, 67.0],
        },
    )
    torso = np.loadtxt(DATA / "tiago_position.csv", delimiter=",", skiprows=1, usecols=1)
    from tarek.dynamics.model import RobotModel

    neutral = RobotModel.load(DATA / "tiago_48_hey5.urdf", joints=arm)
    lift = run.robot.model.jointPlacements[1].translation - neutral.model.jointPlacements[1].translation
    assert run.robot.joint_names == arm
    assert np.allclose(lift, [0.0, 0.0, torso.mean()], atol=1e-12)
    assert run.log.end_s < 51.0 and run.validation_log.start_s == pytest.approx(51.0)
    assert run.validation_log.end_s == pytest.approx(67.0, abs=0.01)
    with pytest.raises(Exception, match="overlaps the fitting data"):
        _tiago(tmp_path, **{"data.rows": [921, 6791], "data.validation_window_s": [51.0, 67.0]})


def test_a_joint_name_not_in_the_urdf_is_one_error(tmp_path):
    from tarek.errors import ConfigError

    with pytest.raises(ConfigError, match=r"robot: no joint 'arm_9_joint' in tiago_48_hey5.urdf; joints: "):
        _tiago(tmp_path, joints=["arm_1_joint", "arm_9_joint"])
    with pytest.raises(ConfigError, match=r"estimation.fit_joints: 'head_1_joint'; the model's joints: torso"):
        _tiago(tmp_path, **{"estimation.fit_joints": ["head_1_joint"]})
