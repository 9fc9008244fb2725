"""Two engines nobody shares code between: MuJoCo's dynamics of an arm equal Pinocchio's, and a
closed-loop run on ``plant.engine: mujoco`` equals the run on tarek's own plant.

MuJoCo's mass matrix (``mj_fullM`` after ``mj_forward``) and bias forces (``qfrc_bias``: Coriolis,
centrifugal and gravity) against tarek's RobotModel (Pinocchio's CRBA and RNEA(q, v, 0)) at
random states, for every arm the tests load: the two shipped planar arms, ur5, the Panda with
its fingers locked, the xArm7, identify_tiago's TIAGo arm, and the shipped geared MJCFs with
their armature and damping set to 0 (then they are the URDFs' arms). Tolerance 1e-9 relative
to the largest entry, the issue's. Measured over 200 states: at most 3.6e-15 on the URDFs and
the planar MJCF, 4.4e-10 on the mass matrix of the vertical geared MJCF (its point masses
carry 1e-10 kg m^2 each, since an MJCF cannot have MuJoCo compile a zero inertia; the URDF
loader sets them exactly).

With armature, MuJoCo's M is CRBA + diag(armature), which is Pinocchio's with ``model.armature``:
also checked. A continuous-joint arm of example-robot-data (kinova) is an unlimited hinge in
MuJoCo and a revolute joint without limits in tarek (one position per joint): compared too.

Runs: the shipped configs of the two planar arms, ur5 and the Panda (fingers locked), once on
tarek's plant and once with ``plant: {engine: mujoco, model: <the same URDF>, integrator: RK4}``
(armature and damping 0: the URDF has none, and the loader sets MuJoCo's to the URDF's), the
same plant step. Max |dq| over the whole run must be <= 1e-6 rad (the issue's); measured over the
full durations: 3.2e-15 (ch7_pid_test1), 7.2e-16 (ch7_smfc), 2.0e-15 (ch9_tarek), 1.6e-14
(ur5_pid), 6.7e-15 rad (panda_smc). The two engines integrate the same equations by the same
method: MuJoCo's RK4 (mj_RungeKutta) is the classical four-stage Butcher tableau on the state
(qpos, qvel) with stage derivatives (qvel_i, qacc_i), which for hinge joints is exactly tarek's
RK4 of q' = v, v' = ABA(q, v, tau), the torque held over the step in both. What differs is how
qacc is computed: MuJoCo factorizes M = L^T D L (mj_factorM) and solves with the bias forces of
its RNE, Pinocchio runs the articulated-body algorithm; the same numbers up to rounding (1e-15
relative), which the closed loop neither amplifies nor damps over these runs. The test runs
shortened durations to stay fast; benchmarks are not tests.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from tarek.dynamics.model import RobotModel  # noqa: E402
from tarek.dynamics.mujoco_model import apply_overrides, match_joints, mujoco_model  # noqa: E402

PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

#: (the MuJoCo model, the URDF tarek's RobotModel reads, locked joints, relative tolerance)
ARMS = [
    ("two_link_arm.urdf", "two_link_arm.urdf", (), 1e-12),
    ("two_link_planar.urdf", "two_link_planar.urdf", (), 1e-12),
    ("ur5", "ur5", (), 1e-12),
    ("panda", "panda", PANDA_FINGERS, 1e-12),
    ("xarm7", "xarm7", (), 1e-12),
    ("kinova", "kinova", (), 1e-12),  # continuous joints: unlimited hinges in MuJoCo, limitless revolute in tarek
    ("two_link_arm_geared.xml", "two_link_arm.urdf", (), 1e-9),
    ("two_link_planar_geared.xml", "two_link_planar.urdf", (), 1e-9),
]


def mujoco_dynamics(model, joints, q, v):
    """MuJoCo's mass matrix and bias forces of the matched joints at (q, v)."""
    data = mujoco.MjData(model)
    data.qpos[list(joints.qpos)] = q
    data.qvel[list(joints.dof)] = v
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = list(joints.dof)
    return full[np.ix_(dof, dof)], data.qfrc_bias[dof].copy()


def worst_relative_errors(robot: RobotModel, model, states: int = 25, seed: int = 11) -> tuple[float, float]:
    """The largest |M_mujoco - M_pin| / max|M_pin| and |bias - nle| / max(1, max|nle|) over random states."""
    joints = match_joints(model, robot.joint_names)
    q, v, _ = robot.random_states(states, seed=seed)
    worst_mass = worst_bias = 0.0
    for qi, vi in zip(q, v, strict=True):
        mass, bias = mujoco_dynamics(model, joints, qi, vi)
        expected_mass, expected_bias = robot.mass_matrix(qi), robot.nonlinear_effects(qi, vi)
        worst_mass = max(worst_mass, np.abs(mass - expected_mass).max() / np.abs(expected_mass).max())
        worst_bias = max(worst_bias, np.abs(bias - expected_bias).max() / max(1.0, np.abs(expected_bias).max()))
    return worst_mass, worst_bias


@pytest.mark.parametrize("source, urdf, locked, tol", ARMS, ids=[a[0] for a in ARMS])
def test_mass_matrix_and_bias_forces_equal_pinocchio(source, urdf, locked, tol):
    robot = RobotModel.load(urdf, locked_joints=locked)
    model = mujoco_model(source, locked_joints=locked)
    apply_overrides(model, match_joints(model, robot.joint_names), armature=0.0, damping=0.0)
    mass, bias = worst_relative_errors(robot, model)
    assert mass <= tol and bias <= tol, (mass, bias)


def test_tiago_arm_with_fifty_locked_joints_equals_pinocchio():
    """identify_tiago's arm (torso and 7 arm joints) in the 58-joint TIAGo URDF: the base's
    continuous wheels, the casters, the head and the mimic-coupled hand welded at 0, their links
    fused (static links with inertias MuJoCo refuses, too). Measured: 2e-16 / 5e-16."""
    from tarek.shipped import SHIPPED_ROOT

    path = SHIPPED_ROOT / "data" / "tiago" / "tiago_48_hey5.urdf"
    moving = ["torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8))]
    robot = RobotModel.load(path, joints=moving)
    everything = mujoco_model(path)
    names = [mujoco.mj_id2name(everything, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(everything.njnt)]
    model = mujoco_model(path, locked_joints=[n for n in names if n not in moving])
    mass, bias = worst_relative_errors(robot, model)
    assert len(names) == 58 and mass <= 1e-12 and bias <= 1e-12, (mass, bias)


def test_armature_is_pinocchio_armature():
    """The geared MJCF's armature as it is against Pinocchio's model with the same
    ``model.armature`` (added to the CRBA's diagonal by both)."""
    model = mujoco_model("two_link_arm_geared.xml")
    robot = RobotModel.load("two_link_arm.urdf")
    robot.model.armature[:] = model.dof_armature
    robot.data = robot.model.createData()
    mass, bias = worst_relative_errors(robot, model)
    assert mass <= 1e-9 and bias <= 1e-9, (mass, bias)


#: (config, the MuJoCo plant's model, overrides that shorten the run)
RUNS = [
    ("ch7_pid_test1", "urdf/two_link_arm.urdf", ["duration=2.0"]),
    ("ch7_smfc", "urdf/two_link_arm.urdf", ["duration=0.5"]),
    ("ch9_tarek", "urdf/two_link_planar.urdf", ["duration=0.5"]),
    ("ur5_pid", "ur5", ["duration=1.0"]),
    ("panda_smc", "panda", ["duration=0.5"]),
]


@pytest.mark.parametrize("config, model, sets", RUNS, ids=[r[0] for r in RUNS])
def test_mujoco_and_pinocchio_engines_give_the_same_run(config, model, sets):
    from tarek.config.build import load_experiment

    tarek_plant = load_experiment(config, sets).run()
    mujoco_plant = load_experiment(
        config, [*sets, "plant.engine=mujoco", f"plant.model={model}", "plant.integrator=RK4"]
    ).run()
    assert tarek_plant.status == mujoco_plant.status == "ok"
    assert tarek_plant.steps == mujoco_plant.steps
    assert np.abs(tarek_plant.q - mujoco_plant.q).max() <= 1e-6
    assert np.abs(tarek_plant.q - mujoco_plant.q).max() <= 1e-12  # what it is: rounding (docstring)


def test_benchmark_mujoco_loop_steps_the_model_as_the_bindings_do(tmp_path):
    """benchmarks/mujoco_loop.c (MuJoCo's own loop of benchmarks/bench_mujoco.py) compiles
    against the wheel and runs the given model: its final qpos after 2000 steps of its PD, the
    torque held 10 steps, equals the same loop through MuJoCo's Python bindings (printed to 6
    digits)."""
    import importlib.util
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("bench_mujoco", root / "benchmarks" / "bench_mujoco.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    try:
        loop = bench.mujoco_loop(tmp_path)
    except (subprocess.CalledProcessError, FileNotFoundError):
        pytest.skip("no C compiler for the benchmark's loop")
    model = mujoco_model("two_link_arm_geared.xml")
    model_file = tmp_path / "arm.mjb"
    mujoco.mj_saveModel(model, str(model_file), None)
    out = subprocess.run([str(loop), str(model_file), "2000", "10", "50", "5", "1"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    data = mujoco.MjData(model)
    for k in range(2000):
        if k % 10 == 0:
            data.ctrl[:] = (50 * (0.3 - data.qpos) - 5 * data.qvel) / model.actuator_gear[:, 0]
        mujoco.mj_step(model, data)
    np.testing.assert_allclose([float(x) for x in out.stdout.split()[1:]], data.qpos, rtol=1e-5)


def test_robustness_example_runs(tmp_path):
    """examples/mujoco_robustness.py (docs/robustness.md's table and figure), shortened."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "mujoco_robustness.py"
    figure = tmp_path / "figure.png"
    out = subprocess.run(
        [sys.executable, str(script), "--duration", "0.05", "--out", str(figure)], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if line.startswith("| SMC |")]
    assert len(rows) == 2 and figure.stat().st_size > 10_000
