"""MuJoCo as the plant (tarek/simulation/mujoco_plant.py, c/mujoco.c): the compiled loop equals
the Python path through MuJoCo's bindings, the joints are matched by name, torques reach the
joints the same way through qfrc_applied or a geared motor, and the events, limits and
divergence behave as with tarek's own plant, which is the independent oracle where both engines
hold the same arm (tolerances stated per test). Bad input is one clean error."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tarek.apps.cli import main
from tarek.blocks.status import RunStatus
from tarek.config.build import load_experiment
from tarek.errors import ConfigError, ModelError
from tarek.simulation.experiment import Experiment
from tarek.simulation.mujoco_plant import MujocoLoop, MujocoPlant, payload_body
from tarek.simulation.plant import DisturbanceEvent, PayloadEvent, Plant
from tarek.store.build_context import current

PLANAR = "urdf/two_link_planar.urdf"
# the planar arm of urdf/two_link_planar.urdf as MJCF: the same inertials, joints about z
LINK2 = """<body name="link2" pos="0.375 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0 0" mass="1.2" diaginertia="0.001 0.012 0.012"/>
      </body>"""
MJCF = """<mujoco model="planar">
  <option timestep="0.002" integrator="Euler"/>
  <worldbody>
    <body name="link1">
      <joint name="joint1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.1875 0 0" mass="1.5" diaginertia="0.001 0.018515625 0.018515625"/>
      {link2}
    </body>
  </worldbody>
  {actuators}
</mujoco>"""
DURATION = 0.5
STEP = 1e-4


def mjcf(tmp_path, actuators: str = "", name: str = "planar.xml", link2: str = LINK2):
    path = tmp_path / name
    path.write_text(MJCF.format(actuators=actuators, link2=link2))
    return path


@pytest.fixture(scope="module")
def experiment():
    """A PID run of the planar arm (1 kHz, plant step 1e-4 s, 0.5 s) with measurement noise."""
    return load_experiment(
        "generic_pid",
        [
            f"robot={PLANAR}",
            f"duration={DURATION}",
            f"plant_step_s={STEP}",
            "measurement.position_noise_deg=0.01",
            "measurement.velocity_noise_deg_s=0.1",
        ],
    )


def mujoco_run(experiment, path, **options):
    options.setdefault("integrator", "RK4")
    plant = MujocoPlant(path, experiment.plant.robot, STEP, **options)
    return run_on(experiment, plant)


def run_on(experiment, plant):
    return Experiment(
        plant,
        experiment.pipeline,
        experiment.duration,
        position_noise=experiment.position_noise,
        velocity_noise=experiment.velocity_noise,
        seed=experiment.seed,
        max_position_error=experiment.max_position_error,
    ).run()


def pinocchio_run(experiment, **options):
    return run_on(experiment, Plant(experiment.plant.robot, STEP, **options))


# ----------------------------------------------------------------- the compiled loop and the Python path
def test_the_compiled_loop_equals_the_python_path_bit_for_bit(experiment, tmp_path):
    """Noise, a disturbance and a payload, through a geared motor: every recorded series equal."""
    path = mjcf(tmp_path, '<actuator><motor joint="joint1" gear="20"/><motor joint="joint2" gear="7"/></actuator>')
    events = dict(
        disturbances=[DisturbanceEvent((0.3, -0.2), 0.1, 0.3)],
        payloads=[PayloadEvent("joint2", 0.5, 0.2, 0.4, (0.25, 0.01, 0.0))],
    )
    compiled = mujoco_run(experiment, path, **events)
    python = mujoco_run(experiment, path, backend="python", **events)
    assert compiled.backend == "compiled" and compiled.status == "ok"
    for name in ("q", "v", "tau", "q_meas", "v_meas", "q_ref"):
        assert np.array_equal(getattr(compiled, name), getattr(python, name)), name
    assert compiled.signals.keys() == python.signals.keys()
    for name in compiled.signals:
        assert np.array_equal(compiled.signals[name], python.signals[name]), name


# ----------------------------------------------------------------- against tarek's own plant (the oracle)
def test_the_same_arm_runs_as_on_tarek_plant(experiment, tmp_path):
    """The planar arm in both engines, RK4 at the same step, the same noise stream: the runs
    agree to 1e-9 rad (measured ~1e-15: the same RK4 stages on the same dynamics)."""
    mujoco = mujoco_run(experiment, mjcf(tmp_path))
    tarek = pinocchio_run(experiment)
    assert mujoco.steps == tarek.steps == int(DURATION * 1000)
    assert np.abs(mujoco.q - tarek.q).max() < 1e-9
    assert np.array_equal(mujoco.q_meas - mujoco.q, tarek.q_meas - tarek.q)  # the same noise


def test_a_disturbance_is_a_generalized_force_as_on_tarek_plant(experiment, tmp_path):
    disturbances = [DisturbanceEvent((0.8, -0.5), 0.1, 0.3)]
    mujoco = mujoco_run(experiment, mjcf(tmp_path), disturbances=disturbances)
    tarek = pinocchio_run(experiment, disturbances=disturbances)
    undisturbed = mujoco_run(experiment, mjcf(tmp_path))
    assert np.abs(mujoco.q - undisturbed.q).max() > 1e-3  # it acts
    assert np.abs(mujoco.q - tarek.q).max() < 1e-9


# link 2's body 0.1 m short of its joint, which sits at pos 0.1 in it: the same arm
SHIFTED = """<body name="link2" pos="0.275 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" pos="0.1 0 0"/>
        <inertial pos="0.3 0 0" mass="1.2" diaginertia="0.001 0.012 0.012"/>
      </body>"""


@pytest.mark.parametrize("link2", [LINK2, SHIFTED], ids=["joint at the body", "joint inside the body"])
def test_a_payload_changes_the_body_as_on_tarek_plant(experiment, tmp_path, link2):
    """A 0.7 kg point mass on link 2 from 0.1 s to 0.35 s, off the link's axis (its position in the
    joint's frame): MuJoCo's body (mass, centre of mass and principal inertia recombined,
    mj_setConst) moves as Pinocchio's; with a second one at link 1's centre of mass from 0.2 s on."""
    payloads = [PayloadEvent("joint2", 0.7, 0.1, 0.35, (0.25, 0.03, 0.0)), PayloadEvent("link1", 0.4, 0.2)]
    mujoco = mujoco_run(experiment, mjcf(tmp_path, link2=link2), payloads=payloads)
    tarek = pinocchio_run(experiment, payloads=payloads)
    unloaded = pinocchio_run(experiment)
    assert np.abs(tarek.q - unloaded.q).max() > 1e-5  # it acts
    assert np.abs(mujoco.q - tarek.q).max() < 1e-9


def test_payload_body_is_the_combined_inertia():
    """A point mass on a body: the inertia tensor about the new centre of mass rebuilt from the
    principal moments and axes payload_body returns equals the parallel-axis sum (1e-12)."""
    import mujoco

    iquat = np.array([np.cos(0.2), 0.0, np.sin(0.2), 0.0])
    body = payload_body(1.5, [0.1, 0.0, 0.02], iquat, [0.01, 0.02, 0.025], 0.4, [0.3, 0.05, 0.0])
    mass, com, quat, moments = body[0], body[1:4], body[4:8], body[8:11]
    R, R0 = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    mujoco.mju_quat2Mat(R0, iquat)
    R, R0 = R.reshape(3, 3), R0.reshape(3, 3)

    def point(m, r):
        d = np.asarray(r) - com
        return m * (d @ d * np.eye(3) - np.outer(d, d))

    expected = R0 @ np.diag([0.01, 0.02, 0.025]) @ R0.T + point(1.5, [0.1, 0, 0.02]) + point(0.4, [0.3, 0.05, 0])
    assert mass == pytest.approx(1.9)
    assert np.allclose(com, (1.5 * np.array([0.1, 0, 0.02]) + 0.4 * np.array([0.3, 0.05, 0])) / 1.9, atol=1e-15)
    assert np.abs(R @ np.diag(moments) @ R.T - expected).max() < 1e-12


def test_the_torque_limit_clips_before_mujoco_as_on_tarek_plant(experiment, tmp_path):
    limit = np.array([0.4, 0.2])
    mujoco = mujoco_run(experiment, mjcf(tmp_path), torque_limit=limit)
    tarek = pinocchio_run(experiment, torque_limit=limit)
    assert np.abs(mujoco.q - tarek.q).max() < 1e-9
    assert np.abs(mujoco.q - mujoco_run(experiment, mjcf(tmp_path)).q).max() > 1e-4  # it clips


# ----------------------------------------------------------------- joints and torques
def test_joints_are_matched_by_name_not_by_order(experiment, tmp_path):
    """A tree: the same two branches in the other order in the MJCF (MuJoCo's qpos order swaps)
    give the same run (1e-12 rad), and the addresses follow the names."""
    robot = tree_urdf(tmp_path)
    exp = load_experiment(
        "generic_pid", [f"robot={robot}", f"duration={DURATION}", f"plant_step_s={STEP}", "trajectory.cos_deg=[10]"]
    )
    branch_a = """<body name="a"><joint name="ja" axis="0 0 1"/>
        <inertial pos="0.2 0 0" mass="1" diaginertia="0.001 0.01 0.01"/>
        <body name="a2" pos="0.4 0 0"><joint name="ja2" axis="0 0 1"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.001 0.004 0.004"/></body></body>"""
    branch_b = """<body name="b"><joint name="jb" axis="0 0 1"/>
        <inertial pos="0.3 0 0" mass="2" diaginertia="0.002 0.02 0.02"/></body>"""
    runs, maps = [], []
    for name, order in (("ab.xml", branch_a + branch_b), ("ba.xml", branch_b + branch_a)):
        path = tmp_path / name
        path.write_text(f'<mujoco><option integrator="RK4"/><worldbody>{order}</worldbody></mujoco>')
        plant = MujocoPlant(path, exp.plant.robot, STEP)
        maps.append(plant.qpos.tolist())
        runs.append(run_on(exp, plant))
    assert exp.plant.robot.joint_names == ["ja", "ja2", "jb"]
    assert maps == [[0, 1, 2], [1, 2, 0]]
    assert np.abs(runs[0].q - runs[1].q).max() < 1e-12
    assert np.abs(runs[0].q - pinocchio_run(exp).q).max() < 1e-9  # and as tarek's plant


def tree_urdf(tmp_path):
    inertial = '<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="{ix}" ixy="0" ixz="0" '
    inertial += 'iyy="{i}" iyz="0" izz="{i}"/></inertial>'

    def link(name, x, m, ix, i):
        return f'<link name="{name}">{inertial.format(x=x, m=m, ix=ix, i=i)}</link>'

    def joint(name, parent, child, x=0.0):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="10"/>'
            "</joint>"
        )

    text = (
        '<robot name="tree"><link name="base"/>'
        + link("a", 0.2, 1, 0.001, 0.01)
        + link("a2", 0.1, 0.5, 0.001, 0.004)
        + link("b", 0.3, 2, 0.002, 0.02)
        + joint("ja", "base", "a")
        + joint("ja2", "a", "a2", 0.4)
        + joint("jb", "base", "b")
        + "</robot>"
    )
    path = tmp_path / "tree.urdf"
    path.write_text(text)
    return path


def test_a_geared_motor_and_qfrc_applied_give_the_same_run(experiment, tmp_path):
    """ctrl = tau / (gear gain): a motor of gear 50 and gain 2 (general, fixed gain) on joint 1 and
    gear 3 on joint 2 apply what qfrc_applied does (1e-12 rad: tau / 100 * 100 rounds)."""
    motors = '<actuator><general joint="joint1" gear="50" gainprm="2"/><motor joint="joint2" gear="3"/></actuator>'
    geared = mujoco_run(experiment, mjcf(tmp_path, motors, "geared.xml"))
    applied = mujoco_run(experiment, mjcf(tmp_path))
    assert np.abs(geared.q - applied.q).max() < 1e-12
    assert geared.plant_warnings == []


def test_mujoco_ctrlrange_clipping_is_reported_how_often_and_how_much(experiment, tmp_path):
    """joint 1's motor (gear 10) has ctrlrange ±0.02: MuJoCo applies at most 0.2 N m. The warning's
    counts equal those computed from the recorded torque (held for 10 plant steps each)."""
    motors = (
        '<actuator><motor joint="joint1" gear="10" ctrllimited="true" ctrlrange="-0.02 0.02"/>'
        '<motor joint="joint2" gear="1"/></actuator>'
    )
    run = mujoco_run(experiment, mjcf(tmp_path, motors, "clipped.xml"))
    over = np.abs(run.tau[:, 0]) - 0.2
    clipped = over > 1e-9 * (1 + np.abs(run.tau[:, 0]))
    assert clipped.sum() > 0
    (warning,) = run.plant_warnings
    assert "joint1" in warning and f"in {10 * clipped.sum()} plant steps" in warning
    assert f"by up to {over.max():.4g} N m" in warning
    assert np.abs(run.q - pinocchio_run(experiment, torque_limit=[0.2, np.inf]).q).max() < 1e-9


# ----------------------------------------------------------------- divergence
def test_an_unstable_mujoco_step_ends_the_run_as_diverged_with_the_steps_so_far(experiment, tmp_path):
    """A disturbance of 1e300 N m at 0.2 s: MuJoCo's BADQACC (it would reset the data and go on):
    the run stops at the next control row, q not finite, the earlier rows those of the run
    without it; on both paths."""
    path = mjcf(tmp_path)
    for backend in ("compiled", "python"):
        run = mujoco_run(experiment, path, backend=backend, disturbances=[DisturbanceEvent((1e300, 0.0), 0.2)])
        calm = mujoco_run(experiment, path, backend=backend)
        assert run.run_status is RunStatus.Q_NOT_FINITE
        assert run.steps == 202 and run.status.startswith("diverged at t = 0.201 s: q[1] is not finite")
        assert np.array_equal(run.q[:-1], calm.q[:201])
        assert any("mjWARN_BADQACC" in w and "t = 0.2 s" in w for w in run.plant_warnings), run.plant_warnings


# ----------------------------------------------------------------- the build
def test_one_build_serves_every_model_and_the_model_is_an_input(experiment, tmp_path):
    """The compiled loop does not contain the model (it gets MuJoCo's mjModel at run time): a model
    with other numbers (joint damping) reuses the library without a build and runs differently; the
    library's sources name the MuJoCo version it was compiled against (mujoco.c refuses another)."""
    import mujoco

    plain = MujocoPlant(mjcf(tmp_path), experiment.plant.robot, STEP, integrator="RK4")
    damped_link = LINK2.replace('axis="0 0 1"/>', 'axis="0 0 1" damping="0.5"/>')
    damped = MujocoPlant(mjcf(tmp_path, "", "damped.xml", damped_link), experiment.plant.robot, STEP)
    MujocoLoop(experiment.pipeline, plain)
    before = dict(current().loops)
    loop = MujocoLoop(experiment.pipeline, damped)
    assert loop.build_time_s == 0.0 and current().loops == before
    assert plain.structure == damped.structure == ("mujoco", mujoco.mj_versionString(), 0)
    assert np.abs(run_on(experiment, plain).q - run_on(experiment, damped).q).max() > 1e-4


# ----------------------------------------------------------------- configs and bad input
def write_config(tmp_path, model, plant: str = "") -> str:
    """A config of the planar arm on the MuJoCo ``model`` (or the ``plant:`` line given)."""
    path = tmp_path / "mj.yaml"
    plant = plant or f"plant: {{engine: mujoco, model: {model}, integrator: RK4}}\n"
    path.write_text(f"extends: generic_pid\nrobot: {PLANAR}\nduration: 0.2\nplant_step_s: 1.0e-4\n{plant}")
    return str(path)


def test_tarek_run_of_a_mujoco_config_and_set_plant_model(tmp_path, capsys):
    """The model path is relative to the config; --set plant.model swaps it; summary.json as usual;
    --animate replays it."""
    mjcf(tmp_path)
    config = write_config(tmp_path, "elsewhere.xml")
    out = tmp_path / "out"
    args = ["run", config, "--set", "plant.model=planar.xml", "--out", str(out), "--quiet", "--no-plots", "--animate"]
    assert main(args) == 0
    assert "two_link_planar.urdf on MuJoCo: planar.xml, pid," in capsys.readouterr().out
    assert (out / "animation.html").stat().st_size > 10_000  # the arm drawn from the pipeline's URDF
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["backend"] == "compiled" and summary["steps"] == 200
    assert summary["plant_engine"] == "mujoco: planar.xml"
    reference = load_experiment(config, ["plant.engine=pinocchio", "plant.model=null", "plant.integrator=null"])
    assert np.abs(load_experiment(config, ["plant.model=planar.xml"]).run().q - reference.run().q).max() < 1e-9


@pytest.mark.parametrize(
    "extra, message",
    [
        ("", "MuJoCo cannot compile"),  # the model does not compile: MuJoCo's message and the file
        ("plant: {engine: mujoco}\n", "plant.engine: mujoco needs plant.model"),
        ("plant: {model: planar.xml}\n", "plant.model is for plant.engine: mujoco"),
        ("plant: {engine: mujoco, model: planar.xml, joint_limits: stop}\n", "give the MuJoCo model's joints range"),
        ("plant: {engine: mujoco, model: planar.xml, friction: {viscous: [0.1]}}\n", "damping and frictionloss"),
        ("plant: {engine: mujoco, model: planar.xml, mass_scale: 1.2}\n", "change the masses in the MuJoCo model"),
        ("plant: {engine: mujoco, model: planar.xml, integrator: Verlet}\n", "integrator"),
        ("plant: {engine: mujoco, model: odd.xml, keep_model_timestep: true}\n", "the model's timestep"),
        ("plant: {engine: mujoco, model: renamed.xml}\n", "joint2"),
        ("plant: {engine: mujoco, model: servo.xml}\n", "position or velocity servo"),
    ],
)
def test_bad_mujoco_input_is_one_clean_error(tmp_path, capsys, extra, message):
    mjcf(tmp_path)
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body><joint/></body></worldbody></mujoco>")
    (tmp_path / "odd.xml").write_text(MJCF.format(actuators="", link2=LINK2).replace("0.002", "0.0003"))
    mjcf(tmp_path, "", "renamed.xml", LINK2.replace('name="joint2"', 'name="elbow"'))
    servo = '<actuator><position joint="joint1" kp="10"/><motor joint="joint2"/></actuator>'
    mjcf(tmp_path, servo, "servo.xml")
    config = write_config(tmp_path, "broken.xml", extra)
    assert main(["run", config, "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tarek: error:") and "Traceback" not in err and err.count("\n") == 1, err
    assert message in err, err
    if not extra:
        assert f"{tmp_path / 'broken.xml'}: mass and inertia of moving bodies must be larger than mjMINVAL" in err


def test_names_on_both_sides_when_the_joints_do_not_match(experiment, tmp_path):
    path = mjcf(tmp_path, "", "renamed.xml", LINK2.replace('name="joint2"', 'name="elbow"'))
    with pytest.raises(ModelError) as error:
        MujocoPlant(path, experiment.plant.robot, STEP)
    assert all(name in str(error.value) for name in ("joint1", "joint2", "elbow"))


def test_the_pipeline_fmu_of_a_mujoco_config_builds_and_its_plant_fmu_is_refused(tmp_path):
    from tarek.fmu.build import build_fmu

    mjcf(tmp_path)
    config = write_config(tmp_path, "planar.xml")
    assert build_fmu(config, tmp_path / "fmu").stat().st_size > 10_000
    with pytest.raises(ConfigError, match="a MuJoCo plant has none"):
        build_fmu(config, tmp_path / "fmu", plant=True)


def test_a_sweep_of_a_mujoco_config_equals_its_runs(tmp_path):
    """``tarek sweep`` over the MuJoCo plant's integrator: the workers run the library the client
    built (they may not build) and each row equals ``tarek run --set`` of it."""
    import pyarrow.parquet as pq

    from tarek.sweep import sweep

    spec = tmp_path / "sweep.yaml"
    spec.write_text(
        "description: MuJoCo's integrators\nexperiment: ch7_smfc_mujoco\nset: {duration: 0.2}\n"
        "grid:\n  plant.integrator: [RK4, implicitfast]\n"
    )
    summary, out = sweep(spec, tmp_path / "out", workers=2, plots=False, progress=False)
    rows = {row["plant.integrator"]: row for row in pq.read_table(out / "runs.parquet").to_pylist()}
    assert summary["complete"] and {row["status"] for row in rows.values()} == {"ok"}
    for integrator, row in rows.items():
        alone = load_experiment("ch7_smfc_mujoco", ["duration=0.2", f"plant.integrator={integrator}"]).run()
        errors = np.abs(np.rad2deg(alone.q - alone.q_ref)).max(axis=0)
        assert [row["max_abs_position_error_deg[1]"], row["max_abs_position_error_deg[2]"]] == errors.tolist()
    assert rows["RK4"]["max_abs_position_error_deg[1]"] != rows["implicitfast"]["max_abs_position_error_deg[1]"]


def test_the_timestep_and_integrator_are_plant_step_s_and_the_config_s_unless_told(tmp_path):
    """The MJCF says Euler at 2 ms: by default the step is plant_step_s and the integrator the
    model's; plant.integrator names another; keep_model_timestep keeps the 2 ms (which must divide
    the control period: 500 Hz here)."""
    mjcf(tmp_path)
    config = write_config(tmp_path, "", "plant: {engine: mujoco, model: planar.xml}\n")
    default = load_experiment(config).plant
    assert (default.dt, default.integrator, default.model.opt.timestep) == (1e-4, "EULER", 1e-4)
    assert load_experiment(config, ["plant.integrator=implicitfast"]).plant.integrator == "IMPLICITFAST"
    kept = load_experiment(config, ["plant.keep_model_timestep=true", "control_rate_hz=500"])
    assert kept.plant.dt == 0.002 and kept.run().steps == 100


def test_backend_vm_steps_the_vm_pipeline_against_the_bindings(experiment, tmp_path):
    """backend: vm (no C compiler needed): CasADi's virtual machine for the pipeline, MuJoCo's
    bindings for the plant; the same run as the compiled loop to rounding (1e-12 rad)."""
    path = write_config(tmp_path, mjcf(tmp_path).name)
    compiled = load_experiment(path).run()
    vm = load_experiment(path, ["backend=vm"]).run()
    assert vm.backend == "vm" and np.abs(vm.q - compiled.q).max() < 1e-12


@pytest.mark.parametrize("position", [None, 0.3])
def test_a_locked_joint_is_welded_as_in_tarek_plant(tmp_path, position):
    """The tree's middle joint ja2 locked (at its neutral 0, or at 0.3 rad): the MuJoCo plant of
    the URDF (welded by mujoco_model) runs as tarek's reduced plant (1e-9 rad); the same MJCF
    without the lock is refused, naming the joint."""
    from tarek.dynamics.model import RobotModel
    from tarek.simulation.pipeline import Pipeline

    urdf = tree_urdf(tmp_path)
    positions = None if position is None else {"ja2": position}
    robot = RobotModel.load(urdf, locked_joints=["ja2"], locked_positions=positions)
    base = load_experiment(
        "generic_pid", [f"robot={urdf}", "locked_joints=[ja2]", f"duration={DURATION}", f"plant_step_s={STEP}"]
    )
    assert robot.joint_names == ["ja", "jb"]
    pipeline = Pipeline(base.pipeline.controller, base.pipeline.trajectory)
    exp = Experiment(Plant(robot, STEP), pipeline, DURATION)
    plant = MujocoPlant(urdf, robot, STEP, integrator="RK4", locked_joints=["ja2"], locked_positions=positions)
    mujoco, tarek = run_on(exp, plant), exp.run()
    assert mujoco.status == tarek.status == "ok"
    assert np.abs(mujoco.q - tarek.q).max() < 1e-9
    if position is not None:  # the lock's position matters
        unlocked = run_on(exp, Plant(RobotModel.load(urdf, locked_joints=["ja2"]), STEP))
        assert np.abs(unlocked.q - tarek.q).max() > 1e-6
    with pytest.raises(ModelError, match="ja2"):
        MujocoPlant(urdf, robot, STEP)


def test_a_run_with_a_payload_leaves_the_model_as_it_was(experiment, tmp_path):
    """A payload to the end of the run changes the MuJoCo body during it only: the next run of the
    same plant is the same run, on both paths, and the model's body is the MJCF's again."""
    for backend in ("compiled", "python"):
        plant = MujocoPlant(
            mjcf(tmp_path),
            experiment.plant.robot,
            STEP,
            integrator="RK4",
            backend=backend,
            payloads=[PayloadEvent("joint2", 0.7, 0.2)],
        )
        first, second = run_on(experiment, plant), run_on(experiment, plant)
        assert np.array_equal(first.q, second.q)
        assert plant.model.body_mass[2] == 1.2 and np.array_equal(plant.model.body_ipos[2], [0.2, 0, 0])
