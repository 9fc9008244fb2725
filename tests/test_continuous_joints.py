"""URDF ``continuous`` joints load as revolute joints without position limits (tarek/dynamics/urdf.py).

The oracle is Pinocchio's own model of the same URDF, where a continuous joint has two position
coordinates (cos q, sin q) and one velocity: RNEA, ABA and the mass matrix of tarek's model at q
equal Pinocchio's at the mapped configuration, to 1e-12 relative to the largest magnitude (floored
at 1), over 100 random states of kinova (three continuous joints of six). So do the generated
(CasADi) functions the compiled loop runs.
"""

import json

import numpy as np
import pinocchio as pin
import pytest

from tarek import RobotModel
from tarek.apps.cli import main
from tarek.dynamics.urdf import example_robot_urdf

CONTINUOUS = ["j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6"]


@pytest.fixture(scope="module")
def kinova():
    return RobotModel.load("kinova")


@pytest.fixture(scope="module")
def native():
    return pin.buildModelFromUrdf(str(example_robot_urdf("kinova")))


def _native_q(native: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of joint angles q: (cos, sin) for a continuous joint."""
    out = np.zeros(native.nq)
    for i in range(native.njoints - 1):
        joint = native.joints[i + 1]
        if joint.nq == 2:
            out[joint.idx_q : joint.idx_q + 2] = np.cos(q[i]), np.sin(q[i])
        else:
            out[joint.idx_q] = q[i]
    return out


def _close(value, reference, rtol=1e-12):
    value, reference = np.asarray(value, float), np.asarray(reference, float)
    assert np.abs(value - reference).max() <= rtol * max(1.0, np.abs(reference).max())


def test_kinova_loads_with_one_position_per_joint_and_no_position_limit_on_its_continuous_joints(kinova, native):
    assert [native.joints[native.getJointId(j)].nq for j in CONTINUOUS] == [2, 2, 2]  # what Pinocchio gives
    assert kinova.n == kinova.model.nq == kinova.model.nv == 6
    lower, upper = kinova.position_limits
    for i, name in enumerate(kinova.joint_names):
        if name in CONTINUOUS:
            assert lower[i] == -np.inf and upper[i] == np.inf
        else:  # the revolute joints keep the URDF's range
            j = native.getJointId(name)
            assert (lower[i], upper[i]) == (
                native.lowerPositionLimit[native.joints[j].idx_q],
                native.upperPositionLimit[native.joints[j].idx_q],
            )
    np.testing.assert_array_equal(kinova.effort_limit, native.effortLimit)  # effort and speed limits kept
    np.testing.assert_array_equal(kinova.velocity_limit, native.velocityLimit)


def test_the_dynamics_equal_pinocchios_continuous_joint_model(kinova, native):
    data = native.createData()
    rng = np.random.default_rng(3)
    for _ in range(100):
        q = rng.uniform(-4.0, 4.0, 6)  # beyond +-pi: the angle does not wrap
        v, a, tau = rng.standard_normal((3, 6))
        qn = _native_q(native, q)
        _close(kinova.inverse_dynamics(q, v, a), pin.rnea(native, data, qn, v, a))
        _close(kinova.forward_dynamics(q, v, tau), pin.aba(native, data, qn, v, tau))
        M = pin.crba(native, data, qn)
        _close(kinova.mass_matrix(q), np.triu(M) + np.triu(M, 1).T)
        _close(kinova.gravity_torque(q), pin.computeGeneralizedGravity(native, data, qn))


def test_the_generated_functions_equal_pinocchios_continuous_joint_model(kinova, native):
    from tarek.codegen.dynamics import Dynamics

    dyn, data, pi = Dynamics.of(kinova), native.createData(), kinova.standard_parameters()
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-4.0, 4.0, 6)
        v, a, tau = rng.standard_normal((3, 6))
        qn = _native_q(native, q)
        _close(dyn.rnea_pi(q, v, a, pi).full().ravel(), pin.rnea(native, data, qn, v, a))
        _close(dyn.aba_pi(q, v, tau, pi).full().ravel(), pin.aba(native, data, qn, v, tau))
        M = pin.crba(native, data, qn)
        _close(np.asarray(dyn.crba_pi(q, pi).full()), np.triu(M) + np.triu(M, 1).T)


def _arm(tmp_path, limit: str):
    path = tmp_path / "wheel.urdf"
    path.write_text(
        f"""<robot name="r"><link name="base"/>
        <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>{limit}</joint>
        <link name="l1"><inertial><mass value="1"/><origin xyz="0.3 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
        <link name="l2"><inertial><mass value="0.5"/><origin xyz="0.2 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""
    )
    return path


def test_a_continuous_joint_without_limit_has_none_and_one_with_effort_keeps_it(tmp_path):
    robot = RobotModel.load(_arm(tmp_path, ""))
    native = pin.buildModelFromUrdf(str(_arm(tmp_path, "")))
    assert robot.n == 2 and robot.position_limits[0][0] == -np.inf and robot.position_limits[1][0] == np.inf
    np.testing.assert_array_equal(robot.effort_limit, native.effortLimit)  # inf where the URDF gives none
    np.testing.assert_array_equal(robot.velocity_limit, native.velocityLimit)
    assert robot.effort_limit[0] == np.inf and robot.position_limits[0][1] == -1.0
    with_limit = RobotModel.load(_arm(tmp_path, '<limit effort="7" velocity="3" lower="-2" upper="2"/>'))
    assert with_limit.effort_limit[0] == 7 and with_limit.velocity_limit[0] == 3
    assert with_limit.position_limits[0][0] == -np.inf  # lower/upper of a continuous joint mean nothing
    # a continuous joint can be locked at a position now that it has one coordinate
    locked = RobotModel.load(_arm(tmp_path, ""), locked_joints=["j1"], locked_positions={"j1": 0.5})
    assert locked.n == 1


def test_tarek_info_shows_no_position_limit_for_a_continuous_joint(capsys):
    assert main(["info", "kinova"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.startswith("  j2s6s200")}
    assert rows["j2s6s200_joint_1"].split()[1] == "-" and "36 deg/s" in rows["j2s6s200_joint_1"]
    assert "47 .. 313 deg" in rows["j2s6s200_joint_2"]


def test_a_closed_loop_run_on_kinova_is_ok_and_its_continuous_joints_have_no_position_warning(tmp_path, capsys):
    out = tmp_path / "kinova"
    args = ["run", "generic_pid", "--set", "robot=kinova", "--set", "duration=0.5", "--out", str(out)]
    assert main([*args, "--quiet", "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run_status"] == "ok" and summary["robot"] == "kinova"
    warnings = " ".join(summary["warnings"])
    assert "j2s6s200_joint_2 left its URDF position range" in warnings  # the limited joints are still checked
    assert not any(f"{name} left" in warnings for name in CONTINUOUS)
    assert max(summary["max_abs_position_error_deg"]) < 2.0  # it tracks (about 1 deg, generic_pid's gains)


def test_the_animation_places_kinovas_meshes_as_pinocchios_continuous_joint_model(kinova, native, tmp_path):
    from tarek.apps.animation import _Scene
    from tarek.config import load_config

    config, _ = load_config("generic_pid", ["robot=kinova"])
    scene = _Scene(kinova, config, tmp_path)
    assert scene.meshes is not None and len(scene.meshes["objects"]) > 0
    urdf = example_robot_urdf("kinova")
    packages = [str(p) for p in urdf.resolve().parents]
    geometry = pin.buildGeomFromUrdf(native, str(urdf), pin.GeometryType.VISUAL, package_dirs=packages)
    data, gdata = native.createData(), pin.GeometryData(geometry)
    q = np.array([2.5, 1.2, 0.8, -3.5, 1.0, 4.0])
    pin.forwardKinematics(native, data, _native_q(native, q))
    pin.updateGeometryPlacements(native, data, geometry, gdata)
    objects = geometry.geometryObjects
    expected = [gdata.oMg[k].homogeneous @ np.diag([*objects[k].meshScale, 1.0]) for k in scene.meshes["indices"]]
    _close(np.array(scene.mesh_transforms(q)), np.array(expected))
