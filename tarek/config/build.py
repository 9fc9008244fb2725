"""A config made objects: :func:`load_experiment` and :func:`build` turn an experiment config into
an :class:`~tarek.simulation.experiment.Experiment`. This is the only place that turns config
values (degrees, per-joint lists) into the objects of :mod:`tarek.dynamics.model`,
:mod:`tarek.blocks.trajectories`, :mod:`tarek.control`, :mod:`tarek.estimation`,
:mod:`tarek.simulation.pipeline` and :mod:`tarek.simulation.plant`. Checks that need the robot
(list lengths, link names) raise :class:`~tarek.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tarek.blocks import trajectories as tr
from tarek.config import ExperimentConfig, load_config
from tarek.control import CONTROLLERS, Design
from tarek.dynamics.model import RobotModel
from tarek.errors import ConfigError, ModelError
from tarek.estimation import PARAMETRIZATIONS, ExtendedKalmanFilter
from tarek.simulation.experiment import Experiment
from tarek.simulation.mujoco_plant import MujocoPlant
from tarek.simulation.pipeline import Pipeline
from tarek.simulation.plant import DisturbanceEvent, PayloadEvent, Plant
from tarek.spec import check_plant_step

__all__ = [
    "build",
    "build_pipeline",
    "build_trajectory",
    "link_key",
    "load_experiment",
    "load_robot",
    "per_joint",
    "pipeline_key",
    "PLANT_KEYS",
    "torque_limit",
]


def load_experiment(path: str | Path, overrides: Sequence[str] = ()) -> Experiment:
    """Load a config file (with ``extends:`` and ``--set`` overrides) and build it."""
    config, file = load_config(path, overrides)
    return build(config, file)


def experiment_of(config: str | Path | Experiment, overrides: Sequence[str] = ()) -> Experiment:
    """``config`` as an experiment: an :class:`Experiment` as it is (``overrides`` then an error: they
    apply to a file), a config file or name loaded with ``overrides`` (:func:`load_experiment`)."""
    if isinstance(config, Experiment):
        if overrides:
            raise ConfigError("overrides apply to a config file, not to an experiment made from objects")
        return config
    return load_experiment(config, list(overrides))


def build(
    config: ExperimentConfig,
    file: Path,
    robot: RobotModel | None = None,
    pipeline: tuple[Pipeline, RobotModel] | None = None,
    trajectory: tr.JointTrajectory | None = None,
) -> Experiment:
    """The experiment of ``config`` (read from ``file``; relative paths are relative to it).

    ``robot`` is the URDF's model when the caller has it already (else it is loaded), and
    ``pipeline`` the result of :func:`build_pipeline` for the same config (a sweep reuses one for
    every run whose :func:`pipeline_key` is the same), ``trajectory`` the motion to track when the
    caller has it as an object (then the config's ``trajectory:`` only records it)."""
    c = config
    urdf = load_robot(c, file) if robot is None else robot
    n = urdf.n
    plant_model = _with_friction(_changed(urdf, c.plant, "plant", file), c.plant.friction, "plant.friction", file)
    payloads, disturbances = _events(c, plant_model, file)  # before the gain design and its notice
    built, controller_model = build_pipeline(c, file, urdf, trajectory) if pipeline is None else pipeline
    plant: Plant | MujocoPlant
    if c.plant.engine == "mujoco":
        plant = _mujoco_plant(c, file, urdf, payloads, disturbances)
    else:
        plant = Plant(
            plant_model,
            c.plant_step_s,
            payloads,
            disturbances,
            backend=c.backend,
            torque_limit=torque_limit(c.plant.torque_limit_nm, urdf, "plant.torque_limit_nm", file),
            hard_stops=c.plant.joint_limits == "stop",
        )
    if plant.n != n:
        raise ConfigError(f"{file}: the plant has {plant.n} joints, the pipeline {n}")
    if controller_model is not built.controller.model:
        raise ModelError("the pipeline's controller is not designed on the controller model")  # a bug, not a config
    q0 = (
        None
        if c.plant.initial_q_deg is None
        else per_joint(c.plant.initial_q_deg, n, "plant.initial_q_deg", file, False)
    )
    v0 = (
        None
        if c.plant.initial_v_deg_s is None
        else per_joint(c.plant.initial_v_deg_s, n, "plant.initial_v_deg_s", file, broadcast=False)
    )
    return Experiment(
        plant,
        built,
        c.duration,
        q0=None if q0 is None else np.deg2rad(q0),
        v0=None if v0 is None else np.deg2rad(v0),
        position_noise=np.deg2rad(
            per_joint(c.measurement.position_noise_deg, n, "measurement.position_noise_deg", file)
        ),
        velocity_noise=np.deg2rad(
            per_joint(c.measurement.velocity_noise_deg_s, n, "measurement.velocity_noise_deg_s", file)
        ),
        seed=c.seed,
        max_position_error=np.deg2rad(c.divergence.max_position_error_deg),
        name=file.stem,
        config=c,
        file=file,
    )


def _mujoco_plant(c: ExperimentConfig, file: Path, robot: RobotModel, payloads, disturbances) -> MujocoPlant:
    """The MuJoCo plant of ``plant: {engine: mujoco, model: ...}`` (its path relative like ``robot:``);
    what only the Pinocchio plant has is refused, naming the key and what MuJoCo has instead."""
    from tarek.dynamics.mujoco_model import resolve_model_path

    spec = c.plant
    refused = {
        "joint_limits: stop": (spec.joint_limits == "stop", "give the MuJoCo model's joints range and limited"),
        "friction": (
            any(spec.friction.viscous) or any(spec.friction.coulomb),
            "give the MuJoCo model's joints damping and frictionloss",
        ),
        "link_masses_kg": (bool(spec.link_masses_kg), "change the masses in the MuJoCo model"),
        "mass_scale": (spec.mass_scale != 1.0, "change the masses in the MuJoCo model"),
    }
    for key, (given, instead) in refused.items():
        if given:
            raise ConfigError(f"{file}: plant.{key} is not for plant.engine: mujoco: {instead}")
    try:
        path = resolve_model_path(str(spec.model), file.parent)
        plant = MujocoPlant(
            path,
            robot,
            None if spec.keep_model_timestep else c.plant_step_s,
            payloads,
            disturbances,
            integrator=spec.integrator,
            keep_timestep=spec.keep_model_timestep,
            torque_limit=torque_limit(spec.torque_limit_nm, robot, "plant.torque_limit_nm", file),
            locked_joints=c.locked_joints,
            armature=spec.armature,
            damping=spec.damping,
        )
    except ModelError as exc:
        raise ConfigError(f"{file}: plant.model: {exc}") from None
    if spec.keep_model_timestep:
        try:
            check_plant_step(c.control_rate_hz, plant.dt, "the model's timestep")
        except ValueError as exc:
            raise ConfigError(f"{file}: plant.keep_model_timestep: {exc}") from None
    return plant


def load_robot(config: ExperimentConfig, file: Path) -> RobotModel:
    """The robot as its URDF (or example-robot-data name) describes it, with locked joints and gravity."""
    try:
        robot = RobotModel.load(config.robot, locked_joints=config.locked_joints, base_dir=file.parent)
    except ModelError as exc:
        raise ConfigError(f"{file}: robot: {exc}") from None
    if config.gravity is not None:
        try:
            robot = robot.with_gravity(config.gravity)
        except ModelError as exc:
            raise ConfigError(f"{file}: {exc}") from None
    return robot


#: what only the plant's side of a run or its outputs depend on (the pipeline does not), but for
#: ``plant.torque_limit_nm``: the limit a PID's anti-windup clamps at when it has none of its own
PLANT_KEYS = ("description", "plant", "plant_step_s", "seed", "measurement", "events", "divergence", "output")


def pipeline_key(config: ExperimentConfig) -> str:
    """Equal for two configs whose pipelines are the same (everything but :data:`PLANT_KEYS`, with
    the plant's torque limit)."""
    import json

    values = config.model_dump(mode="json", exclude=set(PLANT_KEYS))
    values["plant.torque_limit_nm"] = config.plant.torque_limit_nm
    if getattr(config.controller, "gains", None) == "auto":
        values["measurement"] = config.measurement.model_dump(mode="json")  # the noise sets the gains
    return json.dumps(values, sort_keys=True)


def build_pipeline(
    config: ExperimentConfig, file: Path, robot: RobotModel, trajectory: tr.JointTrajectory | None = None
) -> tuple[Pipeline, RobotModel]:
    """The pipeline of ``config`` on the URDF's model ``robot``, and the controller's model
    (``trajectory``: the motion as an object instead of the config's ``trajectory:``)."""
    c, n = config, robot.n
    controller_model = _controller_model(robot, c, file)
    trajectory = build_trajectory(c.trajectory, n, file, robot) if trajectory is None else trajectory
    _finite_motion(trajectory, c.duration, file)
    dt = 1.0 / c.control_rate_hz
    estimator = None
    if c.estimator is not None:
        estimator = _estimator(c.estimator, controller_model, dt, file)
        controller_model = estimator.model  # the filter's model, at theta_0: the controller's gains are designed on it
    limit = torque_limit(c.controller.torque_limit_nm, robot, "controller.torque_limit_nm", file)
    plant_limit = torque_limit(c.plant.torque_limit_nm, robot, "plant.torque_limit_nm", file)
    saturation = limit if limit is not None else plant_limit  # what the controller's output meets
    noise = (
        np.deg2rad(per_joint(c.measurement.position_noise_deg, n, "measurement.position_noise_deg", file)),
        np.deg2rad(per_joint(c.measurement.velocity_noise_deg_s, n, "measurement.velocity_noise_deg_s", file)),
    )
    controller = _controller(c.controller, controller_model, dt, n, file, trajectory, c.duration, saturation, noise)
    pipeline = Pipeline(controller, trajectory, limit, estimator, c.backend)
    return pipeline, controller_model


def torque_limit(value, robot: RobotModel, key: str, file: Path) -> np.ndarray | None:
    """A ``torque_limit_nm`` of a config (:data:`tarek.control.base.TorqueLimit`) as N m per joint:
    numbers as given, ``urdf`` the URDF's effort limits by joint name (a ConfigError naming a
    joint whose URDF declares none), ``None`` as is."""
    if value is None:
        return None
    if value != "urdf":
        return per_joint(value, robot.n, key, file)
    effort = robot.effort_limit
    missing = [name for name, e in zip(robot.joint_names, effort, strict=True) if not (np.isfinite(e) and e > 0)]
    if missing:
        raise ConfigError(
            f"{file}: {key}: urdf: the URDF declares no effort limit (0 or none) for joint(s) {', '.join(missing)}; "
            "give the limits in N m instead (one number for all joints or one per joint)"
        )
    return effort


def _finite_motion(trajectory: tr.JointTrajectory, duration: float, file: Path, samples: int = 2001) -> None:
    """A ConfigError unless the reference positions, speeds and accelerations are finite numbers
    over the run (sampled at ``samples`` instants): a huge amplitude or frequency overflows them,
    and neither a gain design nor the controller has numbers to work with."""
    with np.errstate(over="ignore", invalid="ignore"):
        q, v, a = trajectory(np.linspace(0.0, duration, samples))
    for what, values, unit in (("positions", q, "deg"), ("speeds", v, "deg/s"), ("accelerations", a, "deg/s^2")):
        bad = ~np.isfinite(values)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ConfigError(
                f"{file}: trajectory: its {what} are not finite numbers (joint {j + 1} at t = "
                f"{i * duration / (samples - 1):.4g} s: {np.rad2deg(values[i, j])} {unit}): "
                "an amplitude, frequency or duration is too large"
            )


def _estimator(spec, reference: RobotModel, dt: float, file: Path) -> ExtendedKalmanFilter:
    """The EKF on the controller's model: theta_0 is the initial estimate (section 9.3.1)."""
    key = "estimator"
    try:
        param = PARAMETRIZATIONS[spec.parameters](reference, None if spec.link is None else link_key(spec.link))
    except ModelError as exc:
        raise ConfigError(f"{file}: {key}.parameters: {exc}") from None
    p, n = param.p, reference.n

    def per_param(values, name):
        return None if values is None else per_joint(values, p, f"{key}.{name}", file)

    theta0 = param.theta0 if spec.initial_estimate is None else per_param(spec.initial_estimate, "initial_estimate")
    try:
        return ExtendedKalmanFilter(
            reference,
            param,
            theta0,
            dt,
            Q1=per_joint(spec.Q1, n, f"{key}.Q1", file),
            Q2=per_param(spec.Q2, "Q2"),
            R=per_joint(spec.R, n, f"{key}.R", file),
            P0_q=per_joint(spec.P0_q, n, f"{key}.P0_q", file),
            P0_v=per_joint(spec.P0_v, n, f"{key}.P0_v", file),
            P0_theta=per_param(spec.P0_theta, "P0_theta"),
            theta_min=per_param(spec.theta_min, "theta_min"),
            theta_max=per_param(spec.theta_max, "theta_max"),
            alpha=spec.alpha,
        )
    except ModelError as exc:
        raise ConfigError(f"{file}: {key}: {exc}") from None


def per_joint(values: list[float], n: int, key: str, file: Path, broadcast: bool = True) -> np.ndarray:
    """A config's per-joint numbers at ``key`` of ``file``: one for all joints (when ``broadcast``)
    or one per joint, as an array of ``n``; a ConfigError naming the key otherwise."""
    if len(values) == 1 and broadcast:
        return np.full(n, float(values[0]))
    if len(values) != n:
        allowed = f"one number for all joints or a list of {n}" if broadcast else f"a list of {n} numbers"
        raise ConfigError(f"{file}: {key}: {len(values)} values given, the robot has {n} joints; allowed: {allowed}")
    return np.asarray(values, dtype=float)


def _with_friction(robot: RobotModel, spec, key: str, file: Path) -> RobotModel:
    viscous = per_joint(spec.viscous, robot.n, f"{key}.viscous", file)
    coulomb = per_joint(spec.coulomb, robot.n, f"{key}.coulomb", file)
    if np.any(viscous < 0) or np.any(coulomb < 0):
        raise ConfigError(f"{file}: {key}: friction coefficients must be >= 0")
    return robot.with_friction(viscous, coulomb)


def _changed(robot: RobotModel, spec, key: str, file: Path) -> RobotModel:
    """``robot`` with the link masses and mass scale of a plant or controller-model spec."""
    try:
        return robot.with_link_masses(_link_keys(spec.link_masses_kg)).with_mass_scale(spec.mass_scale)
    except ModelError as exc:
        raise ConfigError(f"{file}: {key}: {exc}") from None


def _controller_model(robot: RobotModel, c: ExperimentConfig, file: Path) -> RobotModel:
    model = _changed(robot, c.controller_model, "controller_model", file)
    return _with_friction(model, c.controller_model.friction, "controller_model.friction", file)


def _profile(spec, key: str, file: Path, robot: RobotModel | None, joints: Sequence[int]) -> tr.Profile:
    """The profile of ``spec`` for ``joints`` (0-based) of ``robot``: trapezoidal waypoints cruise
    within the lowest URDF velocity limit of those joints (none without a robot or a limit)."""
    limits = [np.inf] * len(joints) if robot is None else [robot.velocity_limit[j] for j in joints]
    limits = [limit if limit > 0 else np.inf for limit in limits]  # 0: the URDF gives none
    binding = int(np.argmin(limits))
    try:
        if isinstance(spec, tr.WaypointsSpec):
            return tr.Waypoints.from_spec(spec, float(limits[binding]))
        return tr.PROFILES[spec.type].from_spec(spec)
    except ModelError as exc:  # numbers the schema lets through but the profile cannot use
        whose = (
            f" (the velocity limit is joint {robot.joint_names[joints[binding]]}'s in the URDF)"
            if isinstance(spec, tr.WaypointsSpec) and robot is not None and spec.max_velocity_deg_s is None
            else ""
        )
        raise ConfigError(f"{file}: {key}: {exc}{whose}") from None


def build_trajectory(specs, n: int, file: Path, robot: RobotModel | None = None) -> tr.JointTrajectory:
    """The trajectory of a config's ``trajectory:`` entries (one profile for every joint, or one
    per joint) for ``n`` joints of ``robot`` (its URDF's velocity limits bound trapezoidal waypoints);
    errors name ``file``."""
    if len(specs) == 1:
        offsets = np.deg2rad(per_joint(specs[0].offset_deg, n, "trajectory.offset_deg", file))
        return tr.JointTrajectory([_profile(specs[0], "trajectory", file, robot, range(n))] * n, offsets)
    if len(specs) != n:
        raise ConfigError(
            f"{file}: trajectory: {len(specs)} profiles given, the robot has {n} joints; allowed: one profile "
            f"for all joints or a list of {n}"
        )
    offsets = []
    for i, spec in enumerate(specs):
        if len(spec.offset_deg) != 1:
            raise ConfigError(
                f"{file}: trajectory.{i}.offset_deg: a per-joint profile takes one offset, got {len(spec.offset_deg)}"
            )
        offsets.append(np.deg2rad(spec.offset_deg[0]))
    return tr.JointTrajectory([_profile(s, f"trajectory.{i}", file, robot, [i]) for i, s in enumerate(specs)], offsets)


def _controller(
    spec,
    model: RobotModel,
    dt: float,
    n: int,
    file: Path,
    trajectory: tr.JointTrajectory,
    duration: float,
    saturation: np.ndarray | None,
    noise: tuple = (0.0, 0.0),
):
    def controller_values(key: str, values) -> np.ndarray:
        return per_joint(values, n, f"controller.{key}", file)

    try:
        return CONTROLLERS[spec.type].from_spec(
            spec,
            Design(
                model,
                dt,
                controller_values,
                link_key,
                trajectory,
                duration,
                saturation,
                position_noise=noise[0],
                velocity_noise=noise[1],
            ),
        )
    except ModelError as exc:
        raise ConfigError(f"{file}: controller.bounds: {exc}") from None


def link_key(key: str | int) -> str | int:
    """A link given in a config: a name, or a 1-based joint index (YAML keys are strings)."""
    return int(key) if isinstance(key, str) and key.isdigit() else key


def _link_keys(mapping: dict) -> dict:
    return {link_key(k): v for k, v in mapping.items()}


def _events(c: ExperimentConfig, robot: RobotModel, file: Path):
    payloads, disturbances = [], []
    for i, e in enumerate(c.events):
        key = f"events.{i}"
        if e.end_s is not None and e.end_s <= e.start_s:
            raise ConfigError(f"{file}: {key}.end_s: must be after start_s = {e.start_s} s, got {e.end_s}")
        if e.type == "payload":
            link = link_key(e.link)
            if e.position_m is not None and len(e.position_m) != 3:
                raise ConfigError(f"{file}: {key}.position_m: give x, y, z (3 numbers in m), got {e.position_m}")
            position = None if e.position_m is None else (e.position_m[0], e.position_m[1], e.position_m[2])
            try:
                robot.with_payload(link, e.mass_kg, position)
            except ModelError as exc:
                raise ConfigError(f"{file}: {key}: {exc}") from None
            payloads.append(PayloadEvent(link, e.mass_kg, e.start_s, e.end_s, position))
        else:
            torque = per_joint(e.torque_nm, robot.n, f"{key}.torque_nm", file)
            disturbances.append(DisturbanceEvent(tuple(torque), e.start_s, e.end_s))
    return payloads, disturbances
