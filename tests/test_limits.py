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
from tarek.outputs.metrics import summarize
from tarek.simulation.plant import DisturbanceEvent, Plant

INERTIA = 0.5
DT = 1e-3


def _one_joint(tmp_path, limit: str = 'lower="-1" upper="0.1"', effort: float = 10.0) -> RobotModel:
    urdf = tmp_path / "one_joint.urdf"
    urdf.write_text(
        f"""<?xml version="1.0"?>
<robot name="one_joint">
  <link name="base"/>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit {limit} effort="{effort}" velocity="10"/>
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
    warnings = summarize(b, by_plant).warnings
    assert any(w.startswith("limits: joint joint1's actuator saturated at 20 N m") for w in warnings)
