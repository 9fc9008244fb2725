"""tarek.dynamics.mujoco_model: URDFs into MuJoCo with their inertials exact, MJCFs as written,
locked joints welded, the pipeline's joints matched by name, armature and damping overrides.

The oracle is Pinocchio (tarek's RobotModel of the same file): its mass matrix and nonlinear
effects at random states must equal MuJoCo's (mj_fullM, qfrc_bias) to 1e-12 relative, which only
holds when every body's mass, centre of mass and inertia are the same in both. The same
comparison on every arm the tests load, and runs of both engines, are tests/test_two_engines.py."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from tarek.dynamics.model import RobotModel  # noqa: E402
from tarek.dynamics.mujoco_model import (  # noqa: E402
    JointMap,
    apply_overrides,
    match_joints,
    mujoco_model,
)
from tarek.errors import ModelError  # noqa: E402


def _dynamics(model, joints: JointMap, q, v):
    """MuJoCo's mass matrix and bias forces of the matched joints at (q, v)."""
    data = mujoco.MjData(model)
    data.qpos[list(joints.qpos)] = q
    data.qvel[list(joints.dof)] = v
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = list(joints.dof)
    return full[np.ix_(dof, dof)], data.qfrc_bias[dof].copy()


def _assert_same_dynamics(robot: RobotModel, model, tol=1e-12, states=10):
    joints = match_joints(model, robot.joint_names)
    q, v, _ = robot.random_states(states, seed=3)
    for qi, vi in zip(q, v, strict=True):
        mass, bias = _dynamics(model, joints, qi, vi)
        expected_mass = robot.mass_matrix(qi)
        expected_bias = robot.nonlinear_effects(qi, vi)
        assert np.abs(mass - expected_mass).max() <= tol * np.abs(expected_mass).max()
        assert np.abs(bias - expected_bias).max() <= tol * max(1.0, np.abs(expected_bias).max())


def _write(tmp_path, text: str, name: str = "arm.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _mjcf(joints: str, actuators: str = "") -> str:
    return f"""<mujoco>
  <worldbody>
    <body name="link1">
      {joints}
      <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>"""


# ------------------------------------------------------------------------- URDFs, exact inertials
def test_point_masses_of_the_chapter_vii_arm_are_exact():
    """MuJoCo refuses the URDF's zero inertias (mjMINVAL); the loader compiles a placeholder and
    then writes the exact point masses: 3 kg and 2 kg at the links' ends, zero rotational inertia."""
    with pytest.raises(ValueError, match="mjMINVAL"):
        from tarek.shipped import SHIPPED_ROOT

        mujoco.MjModel.from_xml_path(str(SHIPPED_ROOT / "urdf" / "two_link_arm.urdf"))
    model = mujoco_model("two_link_arm.urdf")
    link1 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link1")
    link2 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link2")
    assert model.body_mass[link1] == 3.0 and model.body_mass[link2] == 2.0
    np.testing.assert_array_equal(model.body_inertia[[link1, link2]], np.zeros((2, 3)))
    np.testing.assert_allclose(model.body_ipos[link1], [0.375, 0, 0], atol=1e-15)
    np.testing.assert_allclose(model.body_ipos[link2], [0.25, 0, 0], atol=1e-15)
    assert model.body_subtreemass[link1] == 5.0  # mj_setConst recomputed what MuJoCo derives
    _assert_same_dynamics(RobotModel.load("two_link_arm.urdf"), model)


def test_urdf_joints_are_as_tarek_plant_has_them():
    """The xArm7's URDF has damping 10 and friction 1 and limited joints: MuJoCo would read them,
    tarek's plant does not, so the loaded model has none (the same arm in both engines)."""
    model = mujoco_model("xarm7")
    assert not model.jnt_limited.any()
    assert not model.dof_damping.any() and not model.dof_frictionloss.any()
    assert model.neq == 0 and model.nu == 0 and model.ngeom == 0


def _urdf(inertial1: str, extra: str = "", dynamics: str = "") -> str:
    return f"""<robot name="arm">
  {extra}
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>{dynamics}</joint>
  <link name="l1">{inertial1}
    <visual><geometry><mesh filename="package://nowhere/l1.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://nowhere/l1.stl"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="0.3 -0.2 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0.0002" ixz="-0.0001" iyy="0.003" iyz="0.0003" izz="0.002"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.2 0.05 0" rpy="0 0.4 0"/></joint>
  <link name="tip"><inertial><origin xyz="0.01 0 0"/><mass value="0.3"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
</robot>"""


def test_refused_inertias_are_exact_after_fusing(tmp_path):
    """A massless moving link, a point mass on a fixed child (fused into its parent by
    fusestatic) and a balanceinertia request in a <mujoco> element: MuJoCo would refuse or change
    all three; the loaded model's dynamics equal Pinocchio's, and its meshes are ignored."""
    text = _urdf(
        '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>',
        extra='<mujoco><compiler balanceinertia="true"/></mujoco>',
    )
    path = _write(tmp_path, text, "arm.urdf")
    robot = RobotModel.load(path)
    model = mujoco_model(path)
    assert model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "l1")] == 0.0
    _assert_same_dynamics(robot, model)


def test_triangle_inequality_broken_in_the_urdf_is_kept(tmp_path):
    """Pinocchio takes an inertia that breaks A + B >= C as written; MuJoCo refuses it (or
    balances it with balanceinertia): the loader keeps it as written."""
    tensor = 'ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"'
    text = _urdf(f'<inertial><mass value="1"/><inertia {tensor}/></inertial>')
    path = _write(tmp_path, text, "arm.urdf")
    _assert_same_dynamics(RobotModel.load(path), mujoco_model(path))


def test_urdf_armature_is_read(tmp_path):
    """tarek reads <dynamics armature>, MuJoCo's URDF parser does not: the loader sets it."""
    tensor = 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"'
    inertial = f'<inertial><mass value="1"/><inertia {tensor}/></inertial>'
    path = _write(tmp_path, _urdf(inertial, dynamics='<dynamics damping="2" armature="0.05"/>'), "arm.urdf")
    model = mujoco_model(path)
    j1 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "j1")
    assert model.dof_armature[model.jnt_dofadr[j1]] == 0.05
    assert model.dof_damping[model.jnt_dofadr[j1]] == 0.0
    _assert_same_dynamics(RobotModel.load(path), model)


def test_locked_joint_at_a_position_equals_pinocchio_reduced_model():
    """ur5 with elbow_joint welded at 0.7 rad and wrist_2 at -0.4: Pinocchio's buildReducedModel
    at the same positions has the same dynamics."""
    locked = {"elbow_joint": 0.7, "wrist_2_joint": -0.4}
    robot = RobotModel.load("ur5", locked_joints=list(locked), locked_positions=locked)
    model = mujoco_model("ur5", locked_joints=list(locked), locked_positions=locked)
    assert model.njnt == 4
    _assert_same_dynamics(robot, model)


def test_locked_slide_and_hinge_of_an_mjcf(tmp_path):
    """An MJCF's hinge and slide welded away from their reference: the body sits where the joint
    would have put it (its world pose equals the free model's at that position)."""
    text = """<mujoco><worldbody><body name="a" pos="0.1 0 0" euler="10 20 30">
      <joint name="h" type="hinge" pos="0.05 0 0" axis="0 1 1" ref="0.2"/>
      <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.025"/>
      <body name="b" pos="0.3 0 0"><joint name="s" type="slide" axis="1 1 0"/>
        <inertial pos="0 0.1 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>
        <body name="c" pos="0.2 0 0"><joint name="k" type="hinge" axis="0 0 1"/>
          <inertial pos="0.1 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/></body></body></body>
    </worldbody></mujoco>"""
    path = _write(tmp_path, text)
    free = mujoco_model(path)
    data = mujoco.MjData(free)
    data.qpos[:] = [0.9, -0.15, 0.3]
    mujoco.mj_kinematics(free, data)
    welded = mujoco_model(path, locked_joints=["h", "s"], locked_positions={"h": 0.9, "s": -0.15})
    assert welded.njnt == 1
    wdata = mujoco.MjData(welded)
    wdata.qpos[:] = [0.3]
    mujoco.mj_kinematics(welded, wdata)
    for name in ("a", "b", "c"):
        i, k = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name) for m in (free, welded))
        np.testing.assert_allclose(wdata.xpos[k], data.xpos[i], atol=1e-14)
        np.testing.assert_allclose(wdata.xmat[k], data.xmat[i], atol=1e-14)


def test_bad_locks_are_refused():
    with pytest.raises(ModelError, match="cannot lock 'nope': two_link_arm.urdf has joints joint1, joint2"):
        mujoco_model("two_link_arm.urdf", locked_joints=["nope"])
    with pytest.raises(ModelError, match="'joint2', which is not locked"):
        mujoco_model("two_link_arm.urdf", locked_joints=["joint1"], locked_positions={"joint2": 1.0})


# ------------------------------------------------------------------------- MJCFs
def test_mjcf_that_does_not_compile_names_file_and_message(tmp_path):
    path = _write(tmp_path, _mjcf('<joint name="j" type="hinge"/>').replace('mass="1"', 'mass="-1"'))
    with pytest.raises(ModelError, match=r"MuJoCo cannot compile .*arm\.xml: .*mass") as raised:
        mujoco_model(path)
    assert "\n" not in str(raised.value)
    broken = _write(tmp_path, "<mujoco><worldbody><body></worldbody></mujoco>", "broken.xml")
    with pytest.raises(ModelError, match=r"MuJoCo cannot read .*broken\.xml"):
        mujoco_model(broken)


def test_missing_model_file():
    with pytest.raises(ModelError, match="MuJoCo model not found: 'no_such_arm.xml'"):
        mujoco_model("no_such_arm.xml")


def test_mjcf_is_compiled_as_written(tmp_path):
    """An MJCF keeps its armature, damping and limits (unlike a URDF, it is MuJoCo's own model)."""
    path = _write(tmp_path, _mjcf('<joint name="j" type="hinge" armature="0.1" damping="0.3" range="-1 1"/>'))
    model = mujoco_model(path)
    assert model.dof_armature[0] == 0.1 and model.dof_damping[0] == 0.3 and model.jnt_limited[0]


# ------------------------------------------------------------------------- joint matching
def test_joints_matched_by_name_in_the_pipeline_order():
    model = mujoco_model("ur5")
    names = ["wrist_3_joint", "shoulder_pan_joint", "elbow_joint", "wrist_1_joint", "shoulder_lift_joint"]
    names.append("wrist_2_joint")
    joints = match_joints(model, names)
    for name, qpos, dof in zip(names, joints.qpos, joints.dof, strict=True):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert (qpos, dof) == (model.jnt_qposadr[j], model.jnt_dofadr[j])
    assert joints.actuator is None and joints.n == 6


def test_joint_mismatch_names_both_sides():
    model = mujoco_model("two_link_arm.urdf")
    with pytest.raises(ModelError) as raised:
        match_joints(model, ["joint1", "elbow"])
    message = str(raised.value)
    assert "missing in the MuJoCo model: elbow" in message
    assert "not driven by the pipeline: joint2" in message
    assert "pipeline joints: joint1, elbow; MuJoCo model joints: joint1, joint2" in message
    with pytest.raises(ModelError, match="not driven by the pipeline: joint2 .lock them"):
        match_joints(model, ["joint1"])
    with pytest.raises(ModelError, match="2 pipeline joints for 1 model joints"):
        match_joints(mujoco_model("two_link_arm.urdf", locked_joints=["joint2"]), ["joint1", "joint1"])


def test_locked_joint_still_moving_is_refused():
    model = mujoco_model("two_link_arm.urdf")
    with pytest.raises(ModelError, match="locked joint.s. joint2 still move in the model"):
        match_joints(model, ["joint1"], locked_joints=["joint2"])
    welded = mujoco_model("two_link_arm.urdf", locked_joints=["joint2"])
    assert match_joints(welded, ["joint1"], locked_joints=["joint2"]).names == ("joint1",)


@pytest.mark.parametrize("kind", ["free", "ball"])
def test_free_and_ball_joints_are_refused(tmp_path, kind):
    path = _write(tmp_path, _mjcf(f'<joint name="j" type="{kind}"/>'))
    with pytest.raises(ModelError, match=f"the model has j .{kind}. joints"):
        match_joints(mujoco_model(path), ["j"])


def test_motor_actuators_with_gear(tmp_path):
    path = _write(tmp_path, _mjcf('<joint name="j" type="hinge"/>', '<motor name="m" joint="j" gear="50"/>'))
    joints = match_joints(mujoco_model(path), ["j"])
    assert joints.actuator == (0,) and joints.gear == (50.0,) and joints.gain == (1.0,)


@pytest.mark.parametrize(
    "actuators, message",
    [
        ('<position joint="j" kp="100"/>', "position or velocity servo"),
        ('<velocity joint="j" kv="10"/>', "position or velocity servo"),
        ('<motor joint="j"/><motor joint="j"/>', "joint 'j' has 2 actuators"),
        ('<general joint="j" dyntype="filter" dynprm="0.1"/>', "not a torque motor"),
    ],
)
def test_actuators_that_are_no_torque_motors_are_refused(tmp_path, actuators, message):
    path = _write(tmp_path, _mjcf('<joint name="j" type="hinge"/>', actuators))
    with pytest.raises(ModelError, match=message):
        match_joints(mujoco_model(path), ["j"])


# ------------------------------------------------------------------------- overrides
def test_overrides_set_armature_and_damping_of_matched_joints():
    """Armature adds to the mass matrix's diagonal (MuJoCo's M = CRBA + diag(armature)), damping
    gives qfrc_passive = -damping v: both checked against Pinocchio's M."""
    robot = RobotModel.load("two_link_arm.urdf")
    model = mujoco_model("two_link_arm.urdf")
    joints = match_joints(model, ["joint2", "joint1"])
    apply_overrides(model, joints, armature=[0.2, 0.05], damping=0.7)
    data = mujoco.MjData(model)
    q, v = np.array([0.3, -0.4]), np.array([0.5, -1.5])
    data.qpos[:] = q
    data.qvel[:] = v
    mujoco.mj_forward(model, data)
    full = np.zeros((2, 2))
    mujoco.mj_fullM(model, data, full)
    np.testing.assert_allclose(full, robot.mass_matrix(q) + np.diag([0.05, 0.2]), rtol=1e-13)
    np.testing.assert_allclose(data.qfrc_passive, -0.7 * v, rtol=1e-15)
    apply_overrides(model, joints, armature=None, damping=[0.0, 0.1])
    assert model.dof_armature.tolist() == [0.05, 0.2] and model.dof_damping.tolist() == [0.1, 0.0]


@pytest.mark.parametrize("value, message", [([1.0, 2.0, 3.0], "one number or 2"), (-0.1, ">= 0"), (np.nan, "finite")])
def test_bad_overrides_are_refused(value, message):
    model = mujoco_model("two_link_arm.urdf")
    with pytest.raises(ModelError, match=message):
        apply_overrides(model, match_joints(model, ["joint1", "joint2"]), damping=value)
