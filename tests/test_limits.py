"""Limits that bind: the plant's actuator saturation and hard stops (its generated step, both
backends), ``torque_limit_nm: urdf``, the summary's saturation and contact metrics, the PID's
clamping anti-windup.

The plant cases are hand-computed on a one-joint arm whose axis is the gravity's (no gravity
torque) with its mass on the axis (inertia I = 0.5 kg m^2, no friction): a constant torque tau
gives a = tau / I, which RK4 integrates exactly (q = q0 + a t^2 / 2; tolerance 1e-12 rad).
"""

import numpy as np
import pytest

from tarek.config.build import load_experiment
from tarek.dynamics.model import RobotModel
from tarek.errors import ConfigError
from tarek.outputs.feasibility import reference_excesses
from tarek.outputs.metrics import summarize
from tarek.outputs.summary import Summary
from tarek.outputs.terminal import format_summary
from tarek.simulation.plant import DisturbanceEvent, Plant

INERTIA = 0.5
DT = 1e-3


def _one_joint(
    tmp_path, limit: str = 'lower="-1" upper="0.1"', effort: float = 10.0, speed: float = 10.0
) -> RobotModel:
    urdf = tmp_path / "one_joint.urdf"
    urdf.write_text(
        f"""<?xml version="1.0"?>
<robot name="one_joint">
  <link name="base"/>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit {limit} effort="{effort}" velocity="{speed}"/>
  </joint>
  <link name="rotor">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="{INERTIA}"/>
    </inertial>
  </link>
</robot>
"""
    )
    return RobotModel.load(str(urdf))


@pytest.mark.parametrize("backend", ["compiled", "vm"])
def test_the_actuators_saturate_before_the_disturbance_is_added(tmp_path, backend):
    robot = _one_joint(tmp_path, 'lower="-100" upper="100"')
    steps, t = 200, 200 * DT
    free = Plant(robot, DT, backend=backend)
    limited = Plant(robot, DT, backend=backend, torque_limit=1.0)
    disturbed = Plant(robot, DT, [], [DisturbanceEvent((0.5,), 0.0)], backend=backend, torque_limit=1.0)
    zero = np.zeros(1)
    for plant, tau, applied in ((free, 5.0, 5.0), (limited, 5.0, 1.0), (limited, -3.0, -1.0), (disturbed, 5.0, 1.5)):
        q, v = plant.advance(zero, zero, np.array([tau]), 0, steps)
        a = applied / INERTIA
        assert abs(q[0] - 0.5 * a * t**2) <= 1e-12 and abs(v[0] - a * t) <= 1e-12, (tau, applied)
    q, v = limited.advance(zero, zero, np.array([np.nan]), 0, 3)
    assert np.isnan(q[0]) and np.isnan(v[0])  # NaN stays NaN (fmin/fmax would apply the limit)


@pytest.mark.parametrize("backend", ["compiled", "vm"])
def test_a_hard_stop_holds_the_joint_at_its_limit_with_zero_speed(tmp_path, backend):
    """tau = 1 N m from rest at q = 0 towards the upper limit 0.1 rad: a = 2 rad/s^2 reaches it at
    t* = sqrt(2 0.1 / 2) = 0.3162 s; before that the motion is free, from then on q = 0.1, v = 0;
    pushed back it leaves the stop freely."""
    robot = _one_joint(tmp_path)
    plant = Plant(robot, DT, backend=backend, hard_stops=True)
    a, upper = 1.0 / INERTIA, 0.1
    contact = int(np.ceil(np.sqrt(2 * upper / a) / DT))  # the first plant step that would pass the limit
    zero, push = np.zeros(1), np.array([1.0])
    q, v = plant.advance(zero, zero, push, 0, contact - 1)
    t = (contact - 1) * DT
    assert abs(q[0] - 0.5 * a * t**2) <= 1e-12 and q[0] < upper
    q, v = plant.advance(q, v, push, contact - 1, 1)
    assert (q[0], v[0]) == (upper, 0.0)
    q, v = plant.advance(q, v, push, contact, 500)
    assert (q[0], v[0]) == (upper, 0.0)
    q, v = plant.advance(q, v, -push, contact + 500, 100)
    t = 100 * DT
    assert abs(q[0] - (upper - 0.5 * a * t**2)) <= 1e-12 and abs(v[0] + a * t) <= 1e-12
    q, v = plant.advance(np.array([np.nan]), zero, push, 0, 2)
    assert np.isnan(q[0])


def test_a_joint_without_position_limits_is_never_stopped(tmp_path):
    """A URDF limit without lower and upper (both 0: no range) is not a stop: the motion is free."""
    robot = _one_joint(tmp_path, limit="")
    plant = Plant(robot, DT, hard_stops=True)
    assert not plant.stopped.any()
    q, _ = plant.advance(np.zeros(1), np.zeros(1), np.array([1.0]), 0, 1000)
    assert abs(q[0] - 0.5 * (1.0 / INERTIA) * 1.0**2) <= 1e-12


def test_torque_limit_urdf_takes_the_effort_limits_by_joint_and_names_a_joint_without_one(tmp_path):
    experiment = load_experiment(
        "ch7_pid_test1", ["duration=0.01", "controller.torque_limit_nm=urdf", "plant.torque_limit_nm=urdf"]
    )
    assert experiment.pipeline.torque_limit.tolist() == [200.0, 200.0]  # two_link_arm.urdf: effort="200"
    assert experiment.plant.torque_limit.tolist() == [200.0, 200.0]
    _one_joint(tmp_path, effort=0.0)
    config = tmp_path / "c.yaml"
    config.write_text(
        "robot: one_joint.urdf\nduration: 0.01\ntrajectory: {type: constant}\n"
        "controller: {type: pid, kp: 1, kd: 1, torque_limit_nm: urdf}\n"
    )
    with pytest.raises(ConfigError, match=r"controller.torque_limit_nm: urdf: .*no effort limit .*joint\(s\) spin"):
        load_experiment(config)


def _limited_run(sets):
    return load_experiment("ch7_pid_test1", ["duration=1.0", "controller.anti_windup=none", *sets])


def test_the_plant_limit_applies_what_the_controller_limit_would_and_the_summary_measures_the_excess():
    """The same PID (no anti-windup) with its output clipped at 20 N m, or the plant's actuators
    saturating at 20 N m: the arm gets the same torque, so the runs are equal (1e-12 rad) and the
    recorded torque of the first is the second's clipped. The summary's excess and times, against
    NumPy on the recorded torque."""
    by_controller = _limited_run(["controller.torque_limit_nm=20"])
    by_plant = _limited_run(["plant.torque_limit_nm=20"])
    a, b = by_controller.run(), by_plant.run()
    assert np.abs(a.q - b.q).max() <= 1e-12
    assert np.abs(a.tau - np.clip(b.tau, -20, 20)).max() <= 1e-12
    assert np.abs(b.tau).max() > 30  # the plant was sent more than it applied
    limits = summarize(b, by_plant).limits
    excess = np.maximum(np.abs(b.tau) - 20.0, 0.0)
    T = by_plant.pipeline.dt
    assert limits.plant_torque_limit_nm == [20.0, 20.0]
    assert np.allclose(limits.torque_over_limit_time_s, (excess > 0).sum(axis=0) * T, rtol=0, atol=1e-12)
    assert np.allclose(limits.torque_over_limit_fraction, (excess > 0).mean(axis=0), rtol=0, atol=1e-15)
    assert np.allclose(limits.max_torque_excess_nm, excess.max(axis=0), rtol=1e-15)
    assert np.allclose(limits.rms_torque_excess_nm, np.sqrt((excess**2).mean(axis=0)), rtol=1e-12)
    assert limits.torque_over_limit_time_s[0] > 0.1 and limits.controller_saturation_time_s is None
    controller = summarize(a, by_controller).limits
    assert controller.plant_torque_limit_nm is None
    assert np.allclose(controller.controller_saturation_time_s, (np.abs(a.tau) >= 20 * (1 - 1e-12)).sum(axis=0) * T)
    summary = summarize(b, by_plant)
    assert any(w.startswith("limits: joint joint1's actuator saturated at 20 N m") for w in summary.warnings)
    assert Summary.from_dict(summary.to_dict()) == summary  # summary.json reads back, limits included
    assert b.status.startswith("diverged")  # without anti-windup, near the end of the second
    assert format_summary(summary).splitlines()[-1].startswith("beyond limits: 1 'limits:' warning(s) above")
    unlimited = load_experiment("ch7_pid_test1", ["duration=0.2"])
    plain = summarize(unlimited.run(), unlimited)
    assert plain.limits is None and "plant_torque_limit_nm" not in plain.to_dict()
    assert "beyond limits" not in format_summary(plain)


STEP = ["duration=3", "trajectory={type: constant, value_deg: 20}", "plant.initial_q_deg=[0, 0]"]


def test_clamping_anti_windup_overshoots_less_on_a_saturated_step():
    """A 20 deg step of both joints with the torque limited to 40 N m: the PID saturates for the
    first tenths of a second; without anti-windup its integral winds up and joint 1 overshoots
    17.6 deg, with clamping 12.0 deg (the limit from the controller or from the plant alike)."""
    overshoot = {}
    for limit in ("controller", "plant"):
        for method in ("clamping", "none"):
            sets = [*STEP, f"{limit}.torque_limit_nm=40", f"controller.anti_windup={method}"]
            result = load_experiment("ch7_pid_test1", sets).run()
            assert result.status == "ok"
            overshoot[limit, method] = np.rad2deg(result.q[:, 0].max()) - 20.0
    for limit in ("controller", "plant"):
        assert overshoot[limit, "clamping"] < 0.8 * overshoot[limit, "none"], overshoot
    free = load_experiment("ch7_pid_test1", STEP).pipeline.controller
    assert free.windup_limit is None  # no limit: no anti-windup, the law of eq. (3.21)


def test_the_generated_pid_law_with_clamping_is_the_numpy_law():
    """The generated step (Pipeline.step, the compiled pipeline) against the discrete law written
    in NumPy on the controller model's RNEA: e = q_ref - q, candidate eps + e dt, tau = M u + N,
    the integral kept where tau is beyond the limit in e's direction, the output clipped; over
    400 samples of measurements that saturate both ways (tolerance 1e-9 N m, 1e-15 rad s)."""
    experiment = load_experiment("ch7_pid_test1", [*STEP, "controller.torque_limit_nm=[40, 10]"])
    pipeline = experiment.pipeline
    c, model, limit, dt = pipeline.controller, pipeline.controller.model, pipeline.torque_limit, pipeline.dt
    assert c.windup_limit.tolist() == [40.0, 10.0]
    context = pipeline.new_context()
    rng = np.random.default_rng(1)
    eps = np.zeros(2)
    frozen_seen = np.zeros(2, dtype=bool)
    for k in range(400):
        t = k * dt
        q, v = rng.normal(0.35, 0.4, 2), rng.normal(0.0, 1.0, 2)
        tau = pipeline.step(context, t, q, v)
        q_ref, v_ref, a_ref = (x.ravel() for x in pipeline.trajectory(t))
        e = q_ref - q
        candidate = eps + e * dt
        u = a_ref + c.kd * (v_ref - v) + c.kp * e + c.ki * candidate
        law = model.inverse_dynamics(q, v, u)
        frozen = ((law > limit) & (e > 0)) | ((law < -limit) & (e < 0))
        frozen_seen |= frozen
        eps = np.where(frozen, eps, candidate)
        assert np.abs(tau - np.clip(law, -limit, limit)).max() <= 1e-9, k
        assert np.abs(context.state - eps).max() <= 1e-15, k
    assert frozen_seen.all() and np.abs(eps).max() > 0


def test_a_joint_driven_into_its_stop_stays_there_and_the_contact_is_recorded(tmp_path):
    """The one-joint arm (upper limit 0.1 rad) asked by a PD to hold 30 deg with at most 1 N m:
    it accelerates at 2 rad/s^2 until the stop (t* = 0.316 s), then stays at 0.1 rad with v = 0:
    one contact, first seen at the first sample after t*, the rest of the run at the limit."""
    _one_joint(tmp_path)
    config = tmp_path / "stop.yaml"
    config.write_text(
        "robot: one_joint.urdf\nduration: 1.0\ncontrol_rate_hz: 1000\nplant_step_s: 1.0e-4\n"
        "trajectory: {type: constant, value_deg: 30}\nplant: {initial_q_deg: [0], joint_limits: stop, "
        "torque_limit_nm: 1}\ncontroller: {type: pid, kp: 400, kd: 40}\ndivergence: {max_position_error_deg: 90}\n"
    )
    experiment = load_experiment(config)
    result = experiment.run()
    limits = summarize(result, experiment).limits
    first = np.sqrt(2 * 0.1 / 2.0)
    k = int(np.ceil(first / 1e-3 - 1e-9))  # the first control sample at or after t*
    assert limits.hard_stop_contacts == [1]
    assert limits.hard_stop_first_contact_s[0] == pytest.approx(k * 1e-3, abs=1.01e-3)
    assert limits.hard_stop_contact_time_s[0] == pytest.approx(1.0 - limits.hard_stop_first_contact_s[0], abs=1e-9)
    after = result.t >= limits.hard_stop_first_contact_s[0]
    assert np.all(result.q[after, 0] == 0.1) and np.all(result.v[after, 0] == 0.0)
    assert np.all(result.q[~after, 0] < 0.1)
    assert np.abs(result.q[~after, 0] - 0.5 * 2.0 * result.t[~after] ** 2).max() <= 1e-9  # saturated from t = 0
    summary = summarize(result, experiment)
    assert not [w for w in summary.warnings if "position range" in w]
    assert [w for w in summary.warnings if "hard stop" in w] == [
        f"limits: joint spin hit its hard stop 1 time(s), first at t = {limits.hard_stop_first_contact_s[0]:.4g} s, "
        f"{limits.hard_stop_contact_time_s[0]:.4g} s at the limit in all"
    ]
    assert format_summary(summary).splitlines()[-1].startswith("status ok, but beyond limits: 2 'limits:' warning")


def test_check_finds_the_speed_and_torque_a_quintic_needs_beyond_the_urdf(tmp_path):
    """A quintic of D = 1 rad in T = 1 s peaks at v = 15 D / (8 T) = 1.875 rad/s (t = 0.5 s) and
    |a| = 10 D / (sqrt(3) T^2) = 5.7735 rad/s^2 (t = 0.5 -+ 0.2887 s), so at tau = I a = 2.8868
    N m on the one-joint arm; limits 1 rad/s and 2 N m are exceeded by those, 2 rad/s and 3 N m
    are not (1e-5 relative: the 1 ms grid misses the acceleration peak by less)."""
    from tarek.blocks import trajectories as tr

    quintic = tr.JointTrajectory([tr.Quintic(0.0, 1.0, 1.0, 0.0)], [0.0])
    tight = _one_joint(tmp_path, 'lower="-10" upper="10"', effort=2.0, speed=1.0)
    found = {e.quantity: e for e in reference_excesses(quintic, tight, 1.0)}
    assert set(found) == {"speed", "torque"}
    speed, torque = found["speed"], found["torque"]
    assert speed.needed == pytest.approx(np.rad2deg(1.875), rel=1e-12) and speed.time_s == pytest.approx(0.5)
    assert (speed.limit, speed.unit) == (pytest.approx(np.rad2deg(1.0)), "deg/s")
    assert torque.needed == pytest.approx(INERTIA * 10 / np.sqrt(3), rel=1e-5) and torque.limit == 2.0
    assert min(abs(torque.time_s - 0.5 + w) for w in (0.5 / np.sqrt(3), -0.5 / np.sqrt(3))) <= 1e-3  # either peak
    assert torque.unit == "N m"
    assert "2.887 N m of torque on joint spin" in str(torque) and "above its URDF limit 2 N m" in str(torque)
    assert reference_excesses(quintic, _one_joint(tmp_path, 'lower="-10" upper="10"', 3.0, 2.0), 1.0) == []
    plant = reference_excesses(quintic, _one_joint(tmp_path, 'lower="-10" upper="10"', 3.0, 2.0), 1.0, np.array([2.5]))
    assert [(e.quantity, e.source, e.limit) for e in plant] == [("torque", "plant", 2.5)]
    beyond = reference_excesses(quintic, _one_joint(tmp_path, 'lower="-0.5" upper="0.5"', 3.0, 2.0), 1.0)
    assert [(e.quantity, e.needed, e.limit) for e in beyond] == [
        ("position", pytest.approx(np.rad2deg(1.0)), pytest.approx(np.rad2deg(0.5)))
    ]


def test_check_warns_about_the_gravity_torque_of_a_held_reference(capsys):
    """The two-link arm held horizontal (q = 0) needs tau_1 = g (m1 l1 + m2 (l1 + l2)) = 9.81 x
    2.375 = 23.30 N m and tau_2 = g m2 l2 = 4.905 N m: with actuators of 20 N m only joint 1 is
    beyond, which ``tarek run --check`` says in N m."""
    from tarek.apps.cli import main

    sets = ["--set", "trajectory={type: constant, value_deg: 0}", "--set", "plant.torque_limit_nm=20"]
    assert main(["run", "ch7_pid_test1", "--check", *sets]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("warning:")]
    assert lines == [
        f"warning: the reference needs {9.81 * 2.375:.4g} N m of torque on joint joint1 (at t = 0 s), above its plant "
        "limit 20 N m"
    ]
    assert "reference within the arm's limits: no" in out and "no acceleration limits" in out


@pytest.mark.parametrize("version", [2, 3])
def test_the_plant_fmu_saturates_and_stops_like_the_in_process_plant(version):
    """``tarek cosim`` (the plant FMU's generated step) equals ``tarek run`` bit for bit with the
    actuators saturated, a disturbance added after the clip and both joints driven into their hard
    stops at 180 deg (the PID's overshoot from 170 deg to a set-point of 179.5 deg)."""
    from tarek.fmu import cosimulate

    sets = [
        "duration=0.6",
        "trajectory={type: constant, value_deg: 179.5}",
        "plant.initial_q_deg=[170, 170]",
        "controller.kp=900",
        "plant.torque_limit_nm=[20, 5]",
        "plant.joint_limits=stop",
        "events=[{type: disturbance, torque_nm: [2.0, 1.0], start_s: 0.1, end_s: 0.3}]",
    ]
    experiment = load_experiment("ch7_pid_test1", sets)
    run = experiment.run()
    limits = summarize(run, experiment).limits
    assert min(limits.hard_stop_contacts) >= 1 and min(limits.torque_over_limit_time_s) > 0
    cosim = cosimulate("ch7_pid_test1", sets, fmi_version=version).result
    assert cosim.status == run.status == "ok" and cosim.steps == run.steps
    assert np.array_equal(cosim.q, run.q) and np.array_equal(cosim.tau, run.tau)


@pytest.mark.parametrize("version", [2, 3])
def test_the_model_exchange_plant_saturates_its_derivatives(tmp_path, version):
    """The plant FMU's Model Exchange derivatives with actuators of [20, 5] N m and a disturbance
    of [2, -1] N m: v' = forward dynamics of clip(tau) + d, against RobotModel (pin.aba) at
    random states and torques up to 60 N m (1e-9 relative)."""
    import ctypes

    from test_fmu_model_exchange import _Model

    from tarek.fmu import build_fmu

    sets = [
        "duration=0.2",
        "plant.torque_limit_nm=[20, 5]",
        "events=[{type: disturbance, torque_nm: [2.0, -1.0], start_s: 0.0}]",
    ]
    experiment = load_experiment("ch7_pid_test1", sets)
    model = _Model(build_fmu(experiment, tmp_path / "plant.fmu", plant=True, fmi_version=version), version)
    n, robot = 2, experiment.plant_model
    model.start()
    model.update()
    model.fmu.enterContinuousTimeMode()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, v, tau = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-60, 60, n)
        model.fmu.setContinuousStates((ctypes.c_double * (2 * n))(*q, *v), 2 * n)
        model.set(model.refs("tau", n), tau)
        applied = np.clip(tau, [-20, -5], [20, 5]) + [2.0, -1.0]
        expected = np.concatenate([v, robot.forward_dynamics(q, v, applied)])
        np.testing.assert_allclose(model.derivatives(), expected, rtol=1e-9, atol=1e-9)
    model.fmu.terminate()
    model.fmu.freeInstance()
