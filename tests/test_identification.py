"""Offline identification (tarek.identification, `tarek identify`).

Tolerances and noise, stated once:

* noise-free: exact q, v, a of a random 5-harmonic Fourier motion and torques from the true
  model's RNEA; every base parameter is recovered to 1e-6 relative (parameters below 1e-6 of
  the largest: to 1e-6 of the largest, absolute);
* realistic noise (the shipped configs, closed-loop PID simulation with an unknown payload
  and friction): positions 0.005 deg (UR5) / 0.01 deg (two-link) standard deviation, torques
  0.5 N m (UR5 joints 1-3), 0.1 N m (joints 4-6), 0.05 N m (two-link), seeded; at least 90 %
  of the errors within 3 reported standard deviations and none beyond 6;
* the optimized trajectory's condition number is below the random start's and below that of
  the difficult trajectory of chapter VII (eqs. 7.1-7.3 on every joint) by at least 100x for
  the UR5 (36 base + 12 friction parameters) and 5x for the two-link arm (6 + 4: its
  optimum is limited by the friction columns, sign(v) and v, against the inertial ones);
* the identified URDF reproduces the consistent estimate's base parameters to 1e-9 relative.
"""

import json

import numpy as np
import pytest

from tarek import RobotModel
from tarek.apps.cli import main
from tarek.dynamics.base_parameters import base_parameters
from tarek.errors import ConfigError, TarekError
from tarek.identification import (
    DataError,
    LogSpec,
    Recording,
    Samples,
    consistent_estimate,
    identify,
    limits_from_model,
    process,
    random_excitation,
    read_log,
)
from tarek.identification.config import load_identification_config
from tarek.identification.workflow import run_identification

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def _exact_samples(robot: RobotModel, truth: RobotModel, seed=0, duration=10.0, count=400, harmonics=5):
    limits = limits_from_model(robot, acceleration=5.0, margin=0.1)
    motion = random_excitation(robot.n, limits, harmonics, 0.1, seed=seed)
    t = np.linspace(0.0, duration, count, endpoint=False)
    q, v, a = motion.trajectory()(t)
    tau = np.array([truth.inverse_dynamics(*s) for s in zip(q, v, a, strict=True)])
    return Samples(t, q, v, a, tau)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_noise_free_data_recover_the_base_parameters(name, request):
    """Truth = the URDF with a payload (so it is not the nominal model); 1e-6 relative."""
    robot = request.getfixturevalue(name)
    truth = robot.with_payload(robot.n, 0.7, (0.01, 0.02, 0.03))
    base = base_parameters(robot)
    estimate = identify(robot, base, _exact_samples(robot, truth), weighted=True)
    true = base.from_standard(truth.standard_parameters())
    scale = np.abs(true).max()
    error = np.abs(estimate.values - true)
    big = np.abs(true) > 1e-6 * scale
    assert np.all(error[big] <= 1e-6 * np.abs(true[big])), np.max(error[big] / np.abs(true[big]))
    assert np.all(error[~big] <= 1e-6 * scale)


def test_noise_free_friction_is_recovered(two_link):
    truth = two_link.with_friction([0.2, 0.1], [0.3, 0.2])
    base = base_parameters(two_link)
    estimate = identify(two_link, base, _exact_samples(two_link, truth), friction=True)
    true = np.concatenate([base.from_standard(truth.standard_parameters()), [0.2, 0.1, 0.3, 0.2]])
    assert estimate.names[-4:] == ["viscous_1", "viscous_2", "coulomb_1", "coulomb_2"]
    assert np.allclose(estimate.values, true, rtol=1e-6, atol=1e-9)


# ------------------------------------------------------------------ the shipped configs
@pytest.fixture(scope="module")
def ur5_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify_ur5")
    assert main(["identify", "configs/identify_ur5.yaml", "--out", str(out)]) == 0
    return json.loads((out / "identification.json").read_text()), out


@pytest.fixture(scope="module")
def two_link_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify_two_link")
    assert main(["identify", "identify_two_link", "--out", str(out)]) == 0
    return json.loads((out / "identification.json").read_text()), out


@pytest.mark.parametrize("which", ["ur5_report", "two_link_report"])
def test_noisy_errors_are_within_three_reported_std(which, request):
    report, _ = request.getfixturevalue(which)
    z = np.array(report["error_over_std"], dtype=float)
    assert len(z) == len(report["names"]) == len(report["estimate"]) == len(report["true"])
    assert np.mean(z <= 3) >= 0.9 and z.max() <= 6, z
    assert report["fraction_within_3_std"] == pytest.approx(np.mean(z <= 3))
    # the estimate predicts unseen (validation) torques as well as the true parameters do, to 10 %
    rms, rms_true = np.array(report["validation_torque_rms_nm"]), np.array(report["validation_torque_rms_true_nm"])
    assert np.all(rms <= 1.1 * rms_true + 0.01)


@pytest.mark.parametrize("which, factor", [("ur5_report", 100), ("two_link_report", 5)])
def test_optimized_trajectory_is_much_better_conditioned_than_the_difficult_one(which, factor, request):
    report, _ = request.getfixturevalue(which)
    x = report["excitation"]
    assert x["condition_number"] * factor < x["difficult_trajectory_condition_number"]
    assert x["condition_number"] < x["initial_condition_number"]
    limits = x["limits"]
    for key, bound in (
        ("q_max_deg", "upper_deg"),
        ("v_max_deg_s", "velocity_deg_s"),
        ("a_max_deg_s2", "acceleration_deg_s2"),
    ):
        assert np.all(np.array(x[key]) <= np.array(limits[bound]) * (1 + 1e-9))
    assert np.all(np.array(x["q_min_deg"]) >= np.array(limits["lower_deg"]) - 1e-9)


def test_report_numbers_fit_together_and_files(ur5_report):
    """The report's numbers agree with each other: the errors and their standard deviations, and a
    well-conditioned fit (within 10x the excitation's design value, which the filtering of measured
    data loses, and far below the difficult trajectory's). Validation: see the test above."""
    report, out = ur5_report
    assert len(report["names"]) == 36 + 12 and len(report["validation_torque_rms_nm"]) == 6
    estimate, true, std = (np.array(report[k], dtype=float) for k in ("estimate", "true", "std"))
    assert np.array(report["error"]) == pytest.approx(estimate - true, rel=1e-12, abs=1e-15)
    assert np.array(report["error_over_std"]) == pytest.approx(np.abs(estimate - true) / std, rel=1e-9)
    nonzero = estimate != 0
    assert np.array(report["relative_std"])[nonzero] == pytest.approx(
        std[nonzero] / np.abs(estimate[nonzero]), rel=1e-9
    )
    x = report["excitation"]
    assert 1 < report["condition_number"] < 10 * x["condition_number"] < x["difficult_trajectory_condition_number"]
    for png in ("validation_torques.png", "excitation.png"):
        assert (out / png).stat().st_size > 10_000
    assert (out / "identified.urdf").is_file() and (out / "exciting_trajectory.yaml").is_file()


def test_identified_urdf_loads_and_has_the_estimated_base_parameters(ur5_report, tmp_path):
    report, out = ur5_report
    consistent = report["physically_consistent"]
    assert consistent["consistent"] and all(
        b["positive_mass"] and b["positive_definite"] and b["triangle_inequalities"] for b in consistent["bodies"]
    )
    robot = RobotModel.load(out / "identified.urdf")
    base = base_parameters(RobotModel.load("ur5"))
    values = np.array(consistent["estimate"])
    loaded = base.from_standard(robot.standard_parameters())
    assert np.allclose(loaded, values[: base.count], rtol=1e-9, atol=1e-12 * np.abs(values).max())
    # the consistent model stays with the data: within 0.5 std of the least-squares estimate here
    assert np.nanmax(np.abs(np.array(consistent["deviation_over_std"], dtype=float))) < 0.5
    # and an experiment config can point robot: at it
    assert (
        main(
            [
                "run",
                "generic_pid",
                "--set",
                f"robot={out / 'identified.urdf'}",
                "--set",
                "duration=0.1",
                "--out",
                str(tmp_path),
                "--quiet",
                "--no-plots",
            ]
        )
        == 0
    )


def test_excitation_starts_at_rest_within_limits(ur5):
    limits = limits_from_model(ur5, acceleration=3.0, margin=0.2)
    motion = random_excitation(ur5.n, limits, 5, 0.1, seed=3)
    q, v, a = motion.trajectory()(np.linspace(0, motion.period, 5000))
    assert np.abs(v[0]).max() < 1e-12 and np.abs(a[0]).max() < 1e-12
    assert np.all(q >= limits.lower) and np.all(q <= limits.upper)
    assert np.all(np.abs(v) <= limits.velocity) and np.all(np.abs(a) <= limits.acceleration)


# ------------------------------------------------------------------ recorded data
def test_identify_from_a_tarek_run_csv(two_link_report, tmp_path):
    """Design (two_link_report) -> `tarek run` on the exciting trajectory -> identify from its CSV.
    The run's plant is the URDF itself (no noise, no friction): the CSV's estimate matches the
    URDF's base parameters to 1 % of the largest (ZOH and filtering are the only errors)."""
    _, out = two_link_report
    import yaml

    trajectory = yaml.safe_load((out / "exciting_trajectory.yaml").read_text())["trajectory"]
    experiment = {
        "robot": "urdf/two_link_arm.urdf",
        "duration": 20.0,
        "control_rate_hz": 1000,
        "plant_step_s": 2e-4,
        "trajectory": trajectory,
        "controller": {"type": "pid", "kp": 400, "kd": 40},
    }
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(experiment))
    assert main(["run", str(tmp_path / "exp.yaml"), "--out", str(tmp_path / "run"), "--quiet", "--no-plots"]) == 0
    ident = tmp_path / "identify.yaml"
    ident.write_text(
        yaml.safe_dump(
            {
                "robot": "urdf/two_link_arm.urdf",
                "excitation": {"limits": {"acceleration_deg_s2": 600}},
                "physically_consistent": {"enabled": False},
            }
        )
    )
    assert (
        main(
            [
                "identify",
                str(ident),
                "--data",
                str(tmp_path / "run" / "timeseries.csv"),
                "--out",
                str(tmp_path / "id"),
                "--no-plots",
            ]
        )
        == 0
    )
    report = json.loads((tmp_path / "id" / "identification.json").read_text())
    assert report["true"] is None and "excitation" not in report
    robot = RobotModel.load("urdf/two_link_arm.urdf")
    base = base_parameters(robot)
    true = base.from_standard(robot.standard_parameters())
    assert np.abs(np.array(report["estimate"]) - true).max() < 1e-2 * np.abs(true).max()


def _write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(f"{x:.17g}" for x in r) for r in rows) + "\n")


def test_bad_data_give_clear_errors(tmp_path, two_link):
    t = np.arange(200) * 1e-3
    good = np.column_stack([t, np.sin(t), np.cos(t), t, t])
    _write_csv(tmp_path / "cols.csv", ["time", "q[1]", "x[2]", "tau[1]", "tau[2]"], good)
    joints = ["joint1", "joint2"]
    with pytest.raises(DataError, match=r"no position column 'q\[2\]'"):
        read_log(LogSpec((tmp_path / "cols.csv",)), joints)
    nan = good.copy()
    nan[[5, 17], 2] = np.nan
    _write_csv(tmp_path / "nan.csv", ["time", "q[1]", "q[2]", "tau[1]", "tau[2]"], nan)
    with pytest.raises(
        DataError, match=r"nan.csv: column 'q\[2\]' has 2 NaN or infinite values \(first at kept row 6\)"
    ):
        read_log(LogSpec((tmp_path / "nan.csv",)), joints)
    _write_csv(tmp_path / "short.csv", ["time", "q[1]", "q[2]", "tau[1]", "tau[2]"], good[:10])
    with pytest.raises(DataError, match="too short: 10 samples"):
        read_log(LogSpec((tmp_path / "short.csv",)), joints)
    with pytest.raises(DataError, match="too short"):
        process(Recording(t, good[:, 1:3], good[:, 3:5]), window_s=0.5)
    with pytest.raises(DataError, match="uniformly spaced"):
        Recording(t**2 + t, good[:, 1:3], good[:, 3:5])
    # a motionless arm: only gravity is seen, the inertias are not excited
    base = base_parameters(two_link)
    q = np.tile([0.3, -0.2], (300, 1)) + 1e-3 * np.random.default_rng(0).standard_normal((300, 2))
    still = Samples(
        np.arange(300) * 1e-3, q, np.zeros_like(q), np.zeros_like(q), np.array([two_link.gravity_torque(x) for x in q])
    )
    with pytest.raises(DataError, match="do not excite"):
        identify(two_link, base, still)
    assert issubclass(DataError, TarekError)


def test_bad_data_through_the_cli_is_one_line_error(tmp_path, capsys):
    _write_csv(tmp_path / "bad.csv", ["time", "q[1]", "tau[1]"], np.ones((50, 3)))
    assert (
        main(["identify", "identify_two_link", "--data", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "o")]) == 2
    )
    err = capsys.readouterr().err
    assert "tarek: error:" in err and "no position column 'q[2]'" in err and "Traceback" not in err


def test_bad_identification_config_names_the_key(tmp_path):
    (tmp_path / "c.yaml").write_text("robot: ur5\nexcitation: {limits: {acceleration_deg_s2: 100}, harmonic: 3}\n")
    with pytest.raises(ConfigError, match=r"excitation.harmonic: unknown key; allowed keys here: center_deg"):
        load_identification_config(tmp_path / "c.yaml")
    with pytest.raises(ConfigError, match=r"simulation.torque_noise_nm: 3 values given, the robot has 2 joints"):
        config, file = load_identification_config(
            "identify_two_link", ["simulation.torque_noise_nm=[1, 2, 3]", "excitation.max_iterations=2"]
        )
        run_identification(config, file)


def test_consistent_estimate_is_physical_even_from_a_poor_prior(two_link):
    """Noise-free data, prior = the URDF with masses x 0.5: the consistent model is physical and
    its base parameters equal the least-squares estimate (1e-6 relative)."""
    truth = two_link.with_payload(2, 0.5)
    base = base_parameters(two_link)
    estimate = identify(two_link, base, _exact_samples(two_link, truth))
    result = consistent_estimate(two_link, base, estimate, prior=two_link.with_mass_scale(0.5))
    assert result.consistent
    assert np.allclose(result.base, estimate.values, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("which", ["ur5_report", "two_link_report"])
def test_every_well_determined_parameter_is_within_three_std(which, request):
    """Relative std below 5 %: the data decide the parameter, so its error must be noise (UR5
    joint 6 sticks; its slow samples are left out of the friction fit)."""
    report, _ = request.getfixturevalue(which)
    z, relative_std = np.array(report["error_over_std"]), np.array(report["relative_std"])
    well = relative_std < 0.05
    assert well.sum() >= 8
    assert np.all(z[well] <= 3), [(n, s) for n, s, w in zip(report["names"], z, well, strict=True) if w and s > 3]


def test_sticking_samples_biased_the_friction_fit(tmp_path):
    """With the slow samples kept (friction_min_speed_deg_s: 0) UR5 joint 6's Coulomb coefficient
    is off by more than 3 std, as before the fix."""
    assert (
        main(
            [
                "identify",
                "identify_ur5",
                "--out",
                str(tmp_path),
                "--no-plots",
                "--set",
                "estimation.friction_min_speed_deg_s=0",
            ]
        )
        == 0
    )
    report = json.loads((tmp_path / "identification.json").read_text())
    z = dict(zip(report["names"], report["error_over_std"], strict=True))
    assert z["coulomb_6"] > 3


def test_identification_configuration_docs_are_current():
    from pathlib import Path

    from tarek.identification.docs import markdown

    committed = (Path(__file__).resolve().parents[1] / "docs" / "identification-configuration.md").read_text()
    assert committed == markdown(), (
        "docs/identification-configuration.md is stale: run "
        "python -m tarek.identification.docs > docs/identification-configuration.md"
    )


def test_the_normalized_condition_number_against_the_angle_between_two_columns():
    """Two columns at an angle theta, scaled by 1e3 apart: normalized, the Gram matrix is
    [[1, cos theta], [cos theta, 1]], so the condition number is sqrt((1 + cos) / (1 - cos)) =
    cot(theta / 2), whatever the scales (1e-9 relative); both columns make the worst combination."""
    from tarek.identification.estimate import least_excited

    theta = 0.01
    W = np.array([[1.0, 1e3 * np.cos(theta)], [0.0, 1e3 * np.sin(theta)], [0.0, 0.0]])
    cond, worst = least_excited(W, ["a", "b"])
    assert cond == pytest.approx(1 / np.tan(theta / 2), rel=1e-9) and sorted(worst) == ["a", "b"]
