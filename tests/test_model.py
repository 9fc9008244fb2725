"""RobotModel: identities between algorithms, derived copies, bad inputs.

Tolerances: identities 1e-9 relative to the torque scale (floored at 1 N m).
"""

import sys

import numpy as np
import pinocchio as pin
import pytest

from tarek import ModelError, RobotModel
from tarek.dynamics.closed_form import PointMassArm


def _scale_close(a, b, rtol=1e-9):
    assert np.abs(a - b).max() <= rtol * max(1.0, np.abs(b).max())


@pytest.mark.parametrize("name", ["two_link", "planar", "ur5", "panda"])
def test_regressor_times_parameters_is_rnea(name, request):
    robot = request.getfixturevalue(name)
    theta = robot.standard_parameters()
    for q, v, a in zip(*robot.random_states(30, seed=7), strict=True):
        _scale_close(robot.regressor(q, v, a) @ theta, robot.inverse_dynamics(q, v, a))


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_nonlinear_effects_mass_matrix_and_aba_agree(name, request):
    robot = request.getfixturevalue(name)
    for q, v, a in zip(*robot.random_states(20, seed=8), strict=True):
        M = robot.mass_matrix(q)
        assert np.array_equal(M, M.T)
        h = robot.nonlinear_effects(q, v)
        _scale_close(M @ a + h, robot.inverse_dynamics(q, v, a))
        _scale_close(robot.forward_dynamics(q, v, M @ a + h), a, 1e-8)
        _scale_close(robot.coriolis(q, v) + robot.gravity_torque(q), h)


def test_estimated_model_of_table_7_1(two_link):
    estimated = two_link.with_link_masses({"link1": 2.5, 2: 2.5})
    exact_cf, est_cf = PointMassArm(), PointMassArm(m1=2.5, m2=2.5)
    assert np.allclose(two_link.link_masses, [3.0, 2.0]), "original must be untouched"
    assert np.allclose(estimated.link_masses, [2.5, 2.5])
    for q, v, a in zip(*two_link.random_states(50, seed=9), strict=True):
        _scale_close(estimated.inverse_dynamics(q, v, a), est_cf.inverse_dynamics(q, v, a), 1e-10)
        _scale_close(
            estimated.inverse_dynamics(q, v, a) - two_link.inverse_dynamics(q, v, a),
            est_cf.inverse_dynamics(q, v, a) - exact_cf.inverse_dynamics(q, v, a),
            1e-10,
        )


def test_payload_of_section_7_2_3(two_link):
    loaded = two_link.with_payload("link2", 2.3)
    cf = PointMassArm(m2=4.3)
    assert np.allclose(loaded.link_masses, [3.0, 4.3])
    for q, v, a in zip(*two_link.random_states(50, seed=10), strict=True):
        _scale_close(loaded.inverse_dynamics(q, v, a), cf.inverse_dynamics(q, v, a), 1e-10)
    unloaded = loaded.with_payload("joint2", -2.3)
    q, v, a = (x[0] for x in two_link.random_states(1, seed=11))
    _scale_close(unloaded.inverse_dynamics(q, v, a), two_link.inverse_dynamics(q, v, a), 1e-12)


def test_payload_at_given_position_adds_point_mass_dynamics(planar):
    loaded = planar.with_payload(2, 0.5, position=[0.25, 0.0, 0.0])
    # a point mass at the link end: extra p1 = m l1^2, p2 = m l2^2, p3 = m l1 l2
    from tarek.dynamics.closed_form import PlanarArm

    cf = PlanarArm((0.24 + 0.5 * 0.375**2, 0.06 + 0.5 * 0.25**2, 0.09 + 0.5 * 0.375 * 0.25, 0.0))
    for q, v, a in zip(*planar.random_states(20, seed=12), strict=True):
        _scale_close(loaded.inverse_dynamics(q, v, a), cf.inverse_dynamics(q, v, a), 1e-10)


def test_friction_enters_inverse_and_forward_dynamics(two_link):
    rough = two_link.with_friction(viscous=[0.5, 0.2], coulomb=[0.3, 0.1])
    for q, v, a in zip(*two_link.random_states(20, seed=13), strict=True):
        expected = two_link.inverse_dynamics(q, v, a) + np.array([0.5, 0.2]) * v + np.array([0.3, 0.1]) * np.sign(v)
        _scale_close(rough.inverse_dynamics(q, v, a), expected, 1e-12)
        _scale_close(rough.forward_dynamics(q, v, expected), a, 1e-9)
    assert not two_link.has_friction


def test_mass_scale_scales_inertial_torques(ur5):
    heavy = ur5.with_mass_scale(1.2)
    for q, v, a in zip(*ur5.random_states(10, seed=14), strict=True):
        _scale_close(heavy.inverse_dynamics(q, v, a), 1.2 * ur5.inverse_dynamics(q, v, a))


def test_gravity_is_changed_in_a_copy(two_link):
    robot = two_link.with_gravity([0, 0, 0])
    assert np.allclose(robot.gravity_torque([0.1, 0.2]), 0)
    assert np.allclose(two_link.gravity, [0, 0, -9.81])  # the original is untouched
    from tarek import deprecation

    deprecation._warned.clear()
    old = two_link.copy()
    with pytest.warns(FutureWarning, match=r"set_gravity\(g\) is deprecated .*with_gravity"):
        old.set_gravity([0, 0, 0])  # the old spelling still changes in place, for one release
    assert np.allclose(old.gravity_torque([0.1, 0.2]), 0)


def test_panda_fingers_locked(panda):
    assert panda.n == 7 and all("finger" not in j for j in panda.joint_names)


# ---------------------------------------------------------------- bad inputs
def test_missing_urdf_file():
    with pytest.raises(ModelError, match="URDF file not found: 'nowhere/arm.urdf'"):
        RobotModel.load("nowhere/arm.urdf")


def test_malformed_urdf_is_one_error_without_the_parser_s_raw_messages(tmp_path, capfd):
    """urdfdom prints its C++ errors to file descriptor 2; tarek keeps them out of the terminal and
    says what the parser found in its own error."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ModelError, match=r"cannot read URDF .*bad.urdf.*\(Error=XML_ERROR"):
        RobotModel.load(bad)
    assert capfd.readouterr().err == ""
    assert RobotModel.load("urdf/two_link_arm.urdf").n == 2  # stderr is back in place afterwards
    print("after", file=sys.stderr)
    assert capfd.readouterr().err == "after\n"


def test_unknown_robot_name_lists_valid_names():
    with pytest.raises(ModelError, match=r"unknown robot 'ur55'.*did you mean 'ur5'.*names:.*panda.*ur5"):
        RobotModel.load("ur55")


def _write_arm(tmp_path, joint_type):
    path = tmp_path / f"{joint_type}.urdf"
    path.write_text(
        f"""<robot name="r"><link name="base"/>
        <joint name="j1" type="{joint_type}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""
    )
    return path


def test_pinocchios_own_continuous_joint_is_rejected_and_points_to_load(tmp_path):
    """A continuous joint loads through RobotModel.load (tests/test_continuous_joints.py); Pinocchio's
    own model of it (nq = 2) given as a model is refused."""
    native = pin.buildModelFromUrdf(str(_write_arm(tmp_path, "continuous")))
    with pytest.raises(ModelError, match=r"j1 \(JointModelRUBZ, nq=2, nv=1\).*through RobotModel.load"):
        RobotModel(native)


def test_robot_without_moving_joint_rejected(tmp_path):
    with pytest.raises(ModelError, match="no moving joint"):
        RobotModel.load(_write_arm(tmp_path, "fixed"))


def test_locking_unknown_joint():
    with pytest.raises(ModelError, match="cannot lock joint 'finger'.*panda_joint1"):
        RobotModel.load("panda", locked_joints=["finger"])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda r: r.mass_matrix([0.1, 0.2, 0.3]), r"q must be a vector of 2 values .* got shape \(3,\)"),
        (lambda r: r.inverse_dynamics([0, 0], [0], [0, 0]), r"v must be a vector of 2 values"),
        (lambda r: r.forward_dynamics([0, 0], [0, 0], [[1, 2]]), r"tau must be a vector of 2 values"),
        (lambda r: r.with_link_masses({"link3": 1.0}), r"no joint or link 'link3'.*joints: joint1, joint2"),
        (lambda r: r.with_link_masses({1: -1.0}), r"must be a positive number of kg"),
        (lambda r: r.with_payload(5, 1.0), r"joint index 5 out of range"),
        (lambda r: r.with_payload(2, -3.0), r"non-physical body"),
        (lambda r: r.with_gravity([0, -9.81]), r"gravity must be a vector of 3 values"),
    ],
)
def test_bad_arguments_raise_model_error(two_link, call, message):
    with pytest.raises(ModelError, match=message):
        call(two_link)


def test_friction_is_one_law_for_numpy_and_casadi():
    """F(v) = viscous v + coulomb sign(v), sign(0) = 0, the same numbers from NumPy and from CasADi
    (evaluated through an SX function), and the model's inverse and forward dynamics add and
    remove exactly it (to 1e-12 N m, closed form against the functions)."""
    import casadi as ca

    from tarek.dynamics.friction import add_friction, friction_torque, remove_friction

    viscous, coulomb = np.array([0.3, 0.0, 2.0]), np.array([1.5, 0.7, 0.0])
    v = np.array([-2.0, 0.0, 0.5])
    expected = np.array([0.3 * -2.0 - 1.5, 0.0, 2.0 * 0.5])
    np.testing.assert_allclose(friction_torque(viscous, coulomb, v), expected, atol=1e-15)
    x = ca.SX.sym("v", 3)
    symbolic = ca.Function("f", [x], [friction_torque(viscous, coulomb, x), add_friction(x, viscous, coulomb, x)])
    F, plus = (np.asarray(out).ravel() for out in symbolic(v))
    np.testing.assert_array_equal(F, friction_torque(viscous, coulomb, v))
    np.testing.assert_array_equal(plus, add_friction(v, viscous, coulomb, v))
    np.testing.assert_allclose(
        remove_friction(add_friction(v, viscous, coulomb, v), viscous, coulomb, v), v, atol=1e-15
    )
    robot = RobotModel.load("ur5").with_friction(viscous=0.4, coulomb=1.2)
    q, v6, a = robot.random_states(1, seed=3)
    rigid = pin.rnea(robot.model, robot.data, q[0], v6[0], a[0])
    tau = robot.inverse_dynamics(q[0], v6[0], a[0])
    np.testing.assert_allclose(tau - rigid, 0.4 * v6[0] + 1.2 * np.sign(v6[0]), atol=1e-12)
    np.testing.assert_allclose(robot.forward_dynamics(q[0], v6[0], tau), a[0], atol=1e-9)
