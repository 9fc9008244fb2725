"""One identification from a config: excitation, data, estimation, validation, consistent model.

:func:`run_identification` does, in order:

1. loads the robot (the nominal model: the URDF) and its identifiable base parameters;
2. designs the exciting trajectory (:mod:`~tarek.identification.excitation`) — unless the
   data come from a file, which has its own motion;
3. obtains the data: reads the CSV (fitting part, and validation part or file), or
   simulates the arm (:mod:`tarek.simulation.simulate` with the pipeline that :mod:`tarek.simulation.experiment`
   builds from the config's controller) tracking the exciting trajectory, plus a validation
   run on a random Fourier motion within the same limits; measured positions carry seeded
   Gaussian noise (the simulator's), measured torques too (seed sequence [seed, 1]);
4. filters and differentiates them (:mod:`~tarek.identification.data`);
5. estimates OLS and WLS (:mod:`~tarek.identification.estimate`);
6. predicts the validation torques, and with ``physically_consistent.enabled`` computes the
   consistent standard parameters (:mod:`~tarek.identification.consistent`).

It stops with a :class:`~tarek.errors.DataError` saying what to do when the fitting data keep
fewer samples than there are parameters, or when the column-normalized stacked regressor's
condition number is above ``estimation.max_condition_number``. It warns (``warnings`` of the
run and of the report) when a joint's validation torque RMS is worse than the nominal URDF's,
and when the consistent step fails numerically: the failure and its cause are reported and the
least-squares estimate is still the result.

:func:`report` gives what the run found, typed (:mod:`~tarek.identification.report`);
:func:`write_report` writes it as ``identification.json``, with ``identified.urdf``,
``exciting_trajectory.yaml`` and the plots.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from tarek.blocks.trajectories import Difficult, JointTrajectory
from tarek.config import EventSpec, ExperimentConfig, MeasurementSpec, PlantSpec, ProfileSpec
from tarek.config import PayloadSpec as PayloadEvent
from tarek.config.build import per_joint
from tarek.dynamics.base_parameters import BaseParameters, base_parameters
from tarek.dynamics.model import RobotModel
from tarek.dynamics.regressor import JointTerms, trajectory_condition_number
from tarek.errors import ConfigError, DataError, ModelError
from tarek.identification.config import DataSpec, DerivativeSpec, ExcitationSpec, IdentificationConfig
from tarek.identification.consistent import ConsistentEstimate, consistent_estimate
from tarek.identification.data import Recording, Samples, process
from tarek.identification.estimate import Estimate, identify, predict
from tarek.identification.excitation import (
    ExcitationLimits,
    ExcitationResult,
    FourierExcitation,
    limits_from_model,
    optimize_excitation,
    random_excitation,
)
from tarek.identification.logs import LogReport, LogSpec, read_log, recorded_positions
from tarek.identification.report import (
    ConsistentReport,
    DerivativesReport,
    ExcitationReport,
    IdentificationReport,
    RecordedData,
    SimulationSettings,
    SimulationTruth,
    ValidationReport,
)
from tarek.identification.urdf import source_urdf, write_identified_urdf
from tarek.simulation.plant import Plant

__all__ = ["IdentificationRun", "run_identification", "report", "write_report", "simulate_recording"]


@dataclass
class IdentificationRun:
    """Everything an identification computed (arrays SI; see :func:`write_report` for the JSON)."""

    config: IdentificationConfig
    file: Path
    robot: RobotModel
    base: BaseParameters
    names: list[str]
    true: np.ndarray | None
    fit: Samples
    validation: Samples
    ols: Estimate
    estimate: Estimate
    validation_predicted: np.ndarray
    validation_predicted_true: np.ndarray | None
    consistent: ConsistentEstimate | None
    consistent_predicted: np.ndarray | None
    excitation: ExcitationResult | None
    difficult_condition_number: float | None
    limits: ExcitationLimits | None
    source: str
    timings: dict = field(default_factory=dict)
    validation_predicted_nominal: np.ndarray | None = None  # the URDF's own parameters, no friction
    log: LogReport | None = None  # how recorded data were read (None: simulated)
    validation_log: LogReport | None = None
    warnings: list[str] = field(default_factory=list)
    consistent_failure: str | None = None  # why the consistent step failed (it was enabled)


def _limits(c: IdentificationConfig, robot: RobotModel, file: Path) -> ExcitationLimits:
    if c.excitation is None:
        raise ConfigError(f"{file}: excitation: required to design and simulate a run (or give data.file or --data)")
    lim, n, rad = c.excitation.limits, robot.n, np.deg2rad

    def radians(values, key: str) -> np.ndarray | None:
        return None if values is None else rad(per_joint(values, n, f"excitation.limits.{key}", file))

    acceleration = rad(per_joint(lim.acceleration_deg_s2, n, "excitation.limits.acceleration_deg_s2", file))
    try:
        limits = limits_from_model(
            robot,
            acceleration,
            radians(lim.lower_deg, "lower_deg"),
            radians(lim.upper_deg, "upper_deg"),
            radians(lim.velocity_deg_s, "velocity_deg_s"),
            rad(lim.margin_deg),
        )
    except DataError as exc:
        raise ConfigError(f"{file}: excitation.limits: {exc}") from None
    return type(limits)(limits.lower, limits.upper, limits.velocity * lim.velocity_fraction, limits.acceleration)


def simulate_recording(
    c: IdentificationConfig, file: Path, excitation: FourierExcitation, duration: float, seed: int, label: str
) -> tuple[Recording, RobotModel]:
    """Closed-loop run of the true arm tracking ``excitation`` with the config's controller, built
    by :mod:`tarek.simulation.experiment` like any experiment: the plant carries the config's friction and
    payload (a payload event from t = 0), the controller only the nominal model. Returns the
    measured samples (noisy positions and noisy torques at the control rate) and the true arm."""
    from tarek.config.build import build

    s = c.simulation
    events: list[EventSpec] = (
        [] if s.payload is None else [PayloadEvent(type="payload", start_s=0.0, **dict(s.payload))]
    )
    try:
        config = ExperimentConfig(
            description=f"identification {label} run",
            robot=c.robot,
            locked_joints=c.locked_joints,
            gravity=c.gravity,
            duration=duration,
            control_rate_hz=s.control_rate_hz,
            plant_step_s=s.plant_step_s,
            seed=seed,
            trajectory=list[ProfileSpec](excitation.profile_specs()),  # the record; the run tracks the object
            controller=s.controller,
            controller_model=s.controller_model,
            plant=PlantSpec(friction=s.friction),
            measurement=MeasurementSpec(position_noise_deg=s.position_noise_deg),
            events=events,
        )
        experiment = build(config, file, trajectory=excitation.trajectory())
    except ValidationError as exc:
        raise ConfigError(f"{file}: simulation: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(str(exc).replace(f"{file}: ", f"{file}: simulation: ", 1)) from None
    n = experiment.plant_model.n
    position_noise = per_joint(s.position_noise_deg, n, "simulation.position_noise_deg", file)
    torque_noise = per_joint(s.torque_noise_nm, n, "simulation.torque_noise_nm", file)
    if np.any(position_noise < 0) or np.any(torque_noise < 0):
        raise ConfigError(f"{file}: simulation: noise standard deviations must be >= 0")
    result = experiment.run()
    if result.status != "ok":
        raise DataError(
            f"{file}: the simulated {label} run stopped: {result.status}; use gentler limits or other gains"
        )
    # tau_k is held on [t_k, t_k + T): at t_k the arm's acceleration jumps from the value of
    # tau_(k-1) to that of tau_k, and a zero-phase fit of q sees their mean. The torque reading
    # at t_k is taken as that mean (the held torque delayed by half a sample), so that torque
    # and positions refer to the same instants.
    held = result.tau
    tau = np.vstack([held[:1], 0.5 * (held[1:] + held[:-1])])
    rng = np.random.default_rng([seed, 1])
    tau = tau + torque_noise * rng.standard_normal(tau.shape)
    plant = experiment.plant
    if not isinstance(plant, Plant):  # an identification config has no plant.engine
        raise ModelError("identification simulates tarek's own plant, not a MuJoCo plant")
    true_arm, _ = plant.segment(0)  # the plant's model with the payload and friction
    return Recording(result.t, result.q_meas, tau, None, None, f"simulated {label} run"), true_arm


class _Stages:
    """A progress bar over the identification's stages (tqdm, on stderr), or nothing."""

    def __init__(self, names: list[str], enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=len(names), desc="identifying", unit="stage", leave=False)

    def __call__(self, name: str) -> None:
        if self.bar is not None:
            if self.bar.n or self.bar.postfix:
                self.bar.update(1)
            self.bar.set_postfix_str(name)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_identification(
    c: IdentificationConfig, file: Path, data_file: str | Path | None = None, progress: bool = False
) -> IdentificationRun:
    """Run the identification described by ``c`` (see the module docstring); ``progress``: a
    progress bar over its stages."""
    recorded = data_file is not None or c.data.file is not None
    stages = _Stages(
        (["reading the log"] if recorded else ["designing the excitation", "simulating"])
        + ["filtering", "least squares"]
        + (["physically consistent estimate"] if c.physically_consistent.enabled else []),
        progress,
    )
    try:
        return _identification(c, file, data_file, stages)
    finally:
        stages.close()


@dataclass
class _Data:
    """The fitting and validation recordings, and where they came from: a simulation (with its
    exciting trajectory and the true parameters) or recorded logs (with how they were read)."""

    fit: Recording
    validation: Recording
    source: str
    true: np.ndarray | None = None
    excitation: ExcitationResult | None = None
    difficult_condition_number: float | None = None
    limits: ExcitationLimits | None = None
    log: LogReport | None = None
    validation_log: LogReport | None = None


def _identification(c: IdentificationConfig, file: Path, data_file, stage: _Stages) -> IdentificationRun:
    timings: dict[str, float] = {}
    start = time.perf_counter()
    files = [Path(data_file)] if data_file is not None else [(file.parent / f).resolve() for f in _as_list(c.data.file)]
    log = _log_spec(c.data, files)
    robot = _load_robot(c, file, log, files)
    fitted = _fitted_joints(c.estimation.fit_joints, robot, file)
    base = base_parameters(robot, joints=None if fitted.all() else np.flatnonzero(fitted).tolist())
    terms = _joint_terms(c)
    names = list(base.names) + terms.names(robot.n)
    try:
        if not files:
            data = _simulated_data(c, file, robot, base, terms, stage, timings)
        else:
            stage("reading the log")
            data = _recorded_data(c.data, log, robot, file, files)
        min_kept = math.ceil(EQUATIONS_PER_PARAMETER * len(names) / int(fitted.sum()))
        fit, val = _filtered(c.data.derivatives, data, stage, min_kept)
        _check_samples(fit, data.fit, len(names), c.data.derivatives)
        ols, estimate = _least_squares(c, robot, base, fit, terms, fitted, stage, timings)
        _check_condition(estimate, c.estimation.max_condition_number)
        predicted, predicted_true, predicted_nominal = _predictions(
            robot, base, names, estimate, data.true, val, terms, fitted
        )
    except DataError as exc:
        raise DataError(f"{file}: {exc}") from None
    warnings = _worse_than_nominal(robot.joint_names, val, predicted, predicted_nominal)
    consistent = consistent_predicted = failure = None
    if c.physically_consistent.enabled:
        try:
            consistent, consistent_predicted = _consistent(c, robot, base, estimate, val, terms, fitted, stage, timings)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError) as exc:
            kind = (
                type(exc).__name__
                if type(exc).__module__ == "builtins"
                else f"{type(exc).__module__}.{type(exc).__name__}"
            )
            failure = f"{kind}: {exc}"
            warnings.append(
                f"the physically consistent estimate failed ({failure}); identified.urdf is not written, the "
                "least-squares estimate is the result (try physically_consistent.regularization: 0.1, or "
                "physically_consistent.enabled: false)"
            )
    timings["total_s"] = time.perf_counter() - start
    return IdentificationRun(
        config=c,
        file=file,
        robot=robot,
        base=base,
        names=names,
        true=data.true,
        fit=fit,
        validation=val,
        ols=ols,
        estimate=estimate,
        validation_predicted=predicted,
        validation_predicted_true=predicted_true,
        consistent=consistent,
        consistent_predicted=consistent_predicted,
        excitation=data.excitation,
        difficult_condition_number=data.difficult_condition_number,
        limits=data.limits,
        source=data.source,
        timings=timings,
        validation_predicted_nominal=predicted_nominal,
        log=data.log,
        validation_log=data.validation_log,
        warnings=warnings,
        consistent_failure=failure,
    )


#: the default decimation keeps at least this many equations (samples x fitted joints) per parameter
EQUATIONS_PER_PARAMETER = 10


def _check_samples(fit: Samples, raw: Recording, parameters: int, der: DerivativeSpec) -> None:
    """Stop when the fitting data keep fewer samples than there are parameters."""
    if fit.count >= parameters:
        return
    raise DataError(
        f"{fit.count} samples are kept for {parameters} parameters (the fitting part's {len(raw.t)} samples, "
        f"{raw.t[-1] - raw.t[0]:.3g} s, filtered over {der.window_s:g} s and decimated by {fit.decimate}): too few. "
        "Record a longer or more exciting log (`tarek identify` with an excitation: section and no data "
        "designs an exciting trajectory within your limits and writes it as exciting_trajectory.yaml: run that on "
        "the arm), or keep more samples: a smaller data.derivatives.decimate (1: every sample) or window_s"
    )


def _check_condition(estimate: Estimate, limit: float) -> None:
    """Stop when the column-normalized stacked regressor is worse conditioned than ``limit``."""
    if not estimate.normalized_condition_number > limit:
        return
    raise DataError(
        f"the log does not excite every parameter: the column-normalized stacked regressor's condition number is "
        f"{estimate.normalized_condition_number:.3g}, above estimation.max_condition_number = {limit:g} (a 1 % "
        "torque error could move the least excited combination of parameters, here of "
        f"{', '.join(estimate.least_excited_parameters)}, by more than that many %). Record "
        "a more exciting log: `tarek identify` with an excitation: section and no data designs one within your "
        "limits (exciting_trajectory.yaml: run it on the arm and log it); a longer log of the same motion, or a "
        "smaller data.derivatives.decimate, helps little"
    )


def _worse_than_nominal(joints: list[str], val: Samples, predicted: np.ndarray, nominal: np.ndarray) -> list[str]:
    """A warning when some joints' validation torque RMS is worse than the nominal URDF's."""
    worse = [
        f"{joints[j]} ({ours:.3g} against {urdf:.3g} N m)"
        for j, (ours, urdf) in enumerate(zip(_rms(val.tau - predicted), _rms(val.tau - nominal), strict=True))
        if ours is not None and urdf is not None and ours > urdf
    ]
    if not worse:
        return []
    return [
        f"the estimate predicts the validation torques worse than the nominal URDF on {', '.join(worse)}: the log "
        "does not determine these joints' parameters better than the URDF does (record a longer or more exciting "
        "log; `tarek identify` with an excitation: section designs one)"
    ]


def _load_robot(c: IdentificationConfig, file: Path, log: LogSpec, files: list[Path]) -> RobotModel:
    """The nominal model (the URDF), its locked joints frozen where the config (or the log: ``recorded``) says."""
    try:
        recorded = [j for j, value in c.locked_positions.items() if value == "recorded"]
        positions = {j: v for j, v in c.locked_positions.items() if v != "recorded"}
        if recorded:
            if not files:
                raise ConfigError(f"{file}: locked_positions: recorded needs recorded data (data.file or --data)")
            positions.update(recorded_positions(log, recorded))
        return RobotModel.load(
            c.robot,
            locked_joints=c.locked_joints,
            gravity=c.gravity,
            base_dir=file.parent,
            joints=c.joints,
            locked_positions=positions,
        )
    except ModelError as exc:
        raise ConfigError(f"{file}: robot: {exc}") from None
    except DataError as exc:
        raise DataError(f"{file}: {exc}") from None


def _simulated_data(
    c: IdentificationConfig,
    file: Path,
    robot: RobotModel,
    base: BaseParameters,
    terms: JointTerms,
    stage: _Stages,
    timings: dict[str, float],
) -> _Data:
    """Design the exciting trajectory, simulate the fitting run along it and a validation run
    along a random motion within the same limits, and take the simulated arm's parameters as the truth."""
    stage("designing the excitation")
    ex = c.excitation
    limits = _limits(c, robot, file)
    assert ex is not None
    center = (
        None if ex.center_deg is None else np.deg2rad(per_joint(ex.center_deg, robot.n, "excitation.center_deg", file))
    )
    t0 = time.perf_counter()
    excitation = _excitation(ex, robot, base, limits, center, terms)
    timings["excitation_s"] = time.perf_counter() - t0
    stage("simulating")
    difficult = trajectory_condition_number(
        robot, base, JointTrajectory([Difficult()] * robot.n), 2 * np.pi, ex.samples, terms
    )
    t0 = time.perf_counter()
    s, v = c.simulation, c.validation
    duration = s.duration_s or ex.periods / ex.frequency_hz
    fit_rec, true_model = simulate_recording(c, file, excitation.excitation, duration, s.seed, "fitting")
    true = base.from_standard(true_model.standard_parameters())
    true = np.concatenate([true, _true_terms(terms, true_model)])
    val_motion = random_excitation(
        robot.n, limits, ex.harmonics, v.frequency_hz or ex.frequency_hz, v.seed, center, v.fill, ex.start_at_rest
    )
    val_rec, _ = simulate_recording(c, file, val_motion, v.duration_s, s.seed + v.seed + 1, "validation")
    timings["simulation_s"] = time.perf_counter() - t0
    return _Data(fit_rec, val_rec, "simulation", true, excitation, difficult, limits)


def _excitation(
    ex: ExcitationSpec,
    robot: RobotModel,
    base: BaseParameters,
    limits: ExcitationLimits,
    center: np.ndarray | None,
    terms: JointTerms,
) -> ExcitationResult:
    """The exciting trajectory: optimized for the condition number, or a random one (``optimize: false``)."""
    if ex.optimize:
        return optimize_excitation(
            robot,
            base,
            limits,
            ex.harmonics,
            ex.frequency_hz,
            ex.samples,
            center,
            terms,
            ex.seed,
            ex.max_iterations,
            ex.restarts,
            ex.start_at_rest,
        )
    t0 = time.perf_counter()
    motion = random_excitation(
        robot.n, limits, ex.harmonics, ex.frequency_hz, ex.seed, center, start_at_rest=ex.start_at_rest
    )
    cond = trajectory_condition_number(robot, base, motion.trajectory(), motion.period, ex.samples, terms)
    return ExcitationResult(motion, cond, cond, 0, 1, time.perf_counter() - t0, "not optimized")


def _recorded_data(d: DataSpec, log: LogSpec, robot: RobotModel, file: Path, files: list[Path]) -> _Data:
    """The fitting and validation recordings read from the ``data:`` section's logs."""
    fit_rec, val_rec, fit_log, val_log = _read_recorded(d, log, robot, file)
    return _Data(fit_rec, val_rec, ", ".join(str(f) for f in files), log=fit_log, validation_log=val_log)


def _filtered(der: DerivativeSpec, data: _Data, stage: _Stages, min_kept: int) -> tuple[Samples, Samples]:
    """The fitting and validation samples, filtered and differentiated (``data.derivatives``); the
    default decimation keeps at least ``min_kept`` fitting samples."""
    settings: dict[str, Any] = dict(
        method=der.method,
        window_s=der.window_s,
        polyorder=der.polyorder,
        cutoff_hz=der.cutoff_hz,
        order=der.order,
        decimate=der.decimate,
    )
    stage("filtering")
    fit = process(data.fit, **settings, min_kept=min_kept)
    # validation samples need not be independent: keep about 20 per filter window for the plots
    val = process(data.validation, **{**settings, "decimate": max(1, fit.decimate // 20)})
    return fit, val


def _least_squares(
    c: IdentificationConfig,
    robot: RobotModel,
    base: BaseParameters,
    fit: Samples,
    terms: JointTerms,
    fitted: np.ndarray,
    stage: _Stages,
    timings: dict[str, float],
) -> tuple[Estimate, Estimate]:
    """The OLS estimate, and the one reported: WLS (``estimation.weighted``) or the OLS."""
    t0 = time.perf_counter()
    stage("least squares")
    min_speed = np.deg2rad(c.estimation.friction_min_speed_deg_s)
    ols = identify(robot, base, fit, terms, weighted=False, min_speed=min_speed, fitted=fitted)
    estimate = (
        identify(robot, base, fit, terms, weighted=True, min_speed=min_speed, fitted=fitted)
        if c.estimation.weighted
        else ols
    )
    timings["estimation_s"] = time.perf_counter() - t0
    return ols, estimate


def _predictions(
    robot: RobotModel,
    base: BaseParameters,
    names: list[str],
    estimate: Estimate,
    true: np.ndarray | None,
    val: Samples,
    terms: JointTerms,
    fitted: np.ndarray,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The validation torques predicted with the estimate, the true parameters (simulation) and
    the URDF's own (no joint terms); NaN for the joints not fitted."""
    predicted = predict(robot, base, estimate.values, val.q, val.v, val.a, terms)
    predicted_true = None if true is None else predict(robot, base, true, val.q, val.v, val.a, terms)
    nominal = np.concatenate([base.from_standard(robot.standard_parameters()), np.zeros(len(names) - base.count)])
    predicted_nominal = predict(robot, base, nominal, val.q, val.v, val.a, terms)
    # the base set of the fitted joints' rows says nothing of the other joints' torques
    for predicted_torque in (predicted, predicted_true, predicted_nominal):
        if predicted_torque is not None:
            predicted_torque[:, ~fitted] = np.nan
    return predicted, predicted_true, predicted_nominal


def _consistent(
    c: IdentificationConfig,
    robot: RobotModel,
    base: BaseParameters,
    estimate: Estimate,
    val: Samples,
    terms: JointTerms,
    fitted: np.ndarray,
    stage: _Stages,
    timings: dict[str, float],
) -> tuple[ConsistentEstimate, np.ndarray]:
    """The physically consistent estimate and the validation torques it predicts."""
    stage("physically consistent estimate")
    t0 = time.perf_counter()
    prior = robot.with_mass_scale(c.physically_consistent.prior_mass_scale)
    consistent = consistent_estimate(robot, base, estimate, prior, c.physically_consistent.regularization)
    predicted = predict(robot, base, consistent.values, val.q, val.v, val.a, terms)
    predicted[:, ~fitted] = np.nan
    timings["consistent_s"] = time.perf_counter() - t0
    return consistent, predicted


def _fitted_joints(names: list[str] | None, robot: RobotModel, file: Path) -> np.ndarray:
    """Which joints' torques are fitted (``estimation.fit_joints``; default all)."""
    fitted = np.ones(robot.n, dtype=bool)
    if names is not None:
        unknown = [j for j in names if j not in robot.joint_names]
        if unknown or not names:
            raise ConfigError(
                f"{file}: estimation.fit_joints: {', '.join(map(repr, unknown)) or 'none given'}; "
                f"the model's joints: {', '.join(robot.joint_names)}"
            )
        fitted = np.array([j in names for j in robot.joint_names])
    return fitted


def _joint_terms(c: IdentificationConfig) -> JointTerms:
    e = c.estimation
    return JointTerms(
        friction=e.friction,
        coulomb=e.coulomb,
        coulomb_speed=float(np.deg2rad(e.coulomb_speed_deg_s)),
        stribeck=e.stribeck,
        stribeck_speed=float(np.deg2rad(e.stribeck_speed_deg_s)),
        offsets=e.offsets,
        armature=e.armature,
    )


def _true_terms(terms: JointTerms, arm: RobotModel) -> np.ndarray:
    """The simulated arm's joint terms: its friction (sign law), no Stribeck, offset or armature."""
    known = {"viscous": arm.viscous, "coulomb": arm.coulomb}
    return np.concatenate([known.get(kind, np.zeros(arm.n)) for kind in terms.kinds]) if terms.kinds else np.zeros(0)


def _friction(consistent: ConsistentEstimate, n: int) -> np.ndarray | None:
    """Viscous then Coulomb friction (2 n) of the consistent model, for the URDF's ``<dynamics>``."""
    viscous, coulomb = consistent.term("viscous", n), consistent.term("coulomb", n)
    return None if viscous is None or coulomb is None else np.concatenate([viscous, coulomb])


def _as_list(value) -> list:
    return [] if value is None else [value] if isinstance(value, str) else list(value)


def _log_spec(d, files: list[Path]) -> LogSpec:
    """The log layout of a ``data:`` section (files resolved; --data replaces data.file)."""
    return LogSpec(
        files=tuple(files),
        time_column=d.time_column,
        position=d.position_column,
        torque=d.torque_column,
        velocity=d.velocity_column,
        acceleration=d.acceleration_column,
        resample_hz=d.resample_hz,
        rows=None if d.rows is None else (d.rows[0], d.rows[1]),
        window_s=None if d.window_s is None else (d.window_s[0], d.window_s[1]),
        torque_gain=None if d.torque_gain == [1.0] else np.asarray(d.torque_gain, float),
        transmission=None if d.transmission is None else np.asarray(d.transmission, float),
        format=d.format,
        topic=d.topic,
    )


def _read_recorded(d, log: LogSpec, robot: RobotModel, file: Path):
    """Fitting and validation recordings of the ``data:`` section, and how each was read."""
    n = robot.n
    if log.torque_gain is not None and log.torque_gain.size not in (1, n):
        raise ConfigError(f"{file}: data.torque_gain: {log.torque_gain.size} values, the robot has {n} joints")
    joints, revolute = robot.joint_names, robot.revolute
    fit_rec, fit_log = read_log(log, joints, revolute)
    val_log = None
    if d.validation_file is not None:
        other = replace(log, files=(file.parent / d.validation_file,), rows=None, window_s=None)
        val_rec, val_log = read_log(other, joints, revolute)
    elif d.validation_window_s is not None:
        a, b = d.validation_window_s
        if a < fit_log.end_s and b > fit_log.start_s:
            raise ConfigError(
                f"{file}: data.validation_window_s [{a:g}, {b:g}] s overlaps the fitting data "
                f"[{fit_log.start_s:.6g}, {fit_log.end_s:.6g}] s (data.window_s, data.rows)"
            )
        val_rec, val_log = read_log(replace(log, rows=None, window_s=(a, b)), joints, revolute)
    else:
        fit_rec, val_rec = fit_rec.split(d.validation_fraction)
    return fit_rec, val_rec, fit_log, val_log


def _floats(x) -> list | None:
    if x is None:
        return None
    return [float(v) if np.isfinite(v) else None for v in np.asarray(x, dtype=float)]


def _rms(x: np.ndarray) -> list[float | None]:
    """RMS per joint (None for a joint without numbers: not fitted)."""
    return [float(v) if np.isfinite(v) else None for v in np.sqrt(np.mean(x**2, axis=0))]


def _rms_masked(x: np.ndarray, mask: np.ndarray | None) -> list[float | None]:
    """RMS per joint of the samples not masked (None if all are)."""
    keep = np.ones(x.shape, dtype=bool) if mask is None else ~mask
    keep &= np.isfinite(x)
    return [float(np.sqrt(np.mean(x[keep[:, j], j] ** 2))) if keep[:, j].any() else None for j in range(x.shape[1])]


def report(run: IdentificationRun) -> IdentificationReport:
    """What the run found, typed; its ``to_dict()`` is the content of ``identification.json``."""
    e, c = run.estimate, run.config
    return IdentificationReport(
        config=run.file.name,
        description=c.description,
        robot=c.robot,
        joints=run.robot.joint_names,
        source=run.source,
        names=run.names,
        expressions=list(run.base.expressions) + run.names[run.base.count :],
        estimate=_values(e.values),
        std=_values(e.std),
        relative_std=_values(e.relative_std),
        method="wls" if e.weighted else "ols",
        ols_estimate=_values(run.ols.values),
        ols_relative_std=_values(run.ols.relative_std),
        condition_number=float(e.condition_number),
        fit_samples=int(run.fit.count),
        fit_equations=int(e.rows),
        fit_torque_rms_nm=_values(e.residual_rms),
        sigma_joint_nm=_values(e.sigma_joint),
        validation=_validation_report(run),
        derivatives=DerivativesReport(
            method=run.fit.method,
            decimate=run.fit.decimate,
            settings=c.data.derivatives.model_dump(mode="json", exclude={"method", "decimate"}),
        ),
        timings_s={k: round(v, 3) for k, v in run.timings.items()},
        excitation=None if run.excitation is None else _excitation_report(run, run.excitation),
        truth=None if run.true is None else _truth(run, run.true),
        recorded=None if run.log is None else RecordedData(run.log, run.validation_log),
        consistent=None if run.consistent is None else _consistent_report(run, run.consistent),
        normalized_condition_number=float(e.normalized_condition_number),
        warnings=tuple(run.warnings),
        consistent_failed=run.consistent_failure,
    )


def _values(x) -> list[float | None]:
    """``_floats`` of an array that is there."""
    values = _floats(x)
    assert values is not None
    return values


def _validation_report(run: IdentificationRun) -> ValidationReport:
    val, predicted = run.validation, run.validation_predicted
    resting = np.abs(val.v) < np.deg2rad(run.config.estimation.rest_speed_deg_s)
    assert run.validation_predicted_nominal is not None
    return ValidationReport(
        samples=int(val.count),
        torque_rms_nm=_rms(val.tau - predicted),
        torque_rms_nominal_nm=_rms(val.tau - run.validation_predicted_nominal),
        torque_rms_moving_nm=_rms_masked(val.tau - predicted, resting),
        torque_rms_at_rest_nm=_rms_masked(val.tau - predicted, ~resting),
        rest_share=[float(x) for x in resting.mean(axis=0)],
        torque_rms_away_from_reversals_nm=_rms_masked(val.tau - predicted, val.near_reversal),
        torque_rms_measured_nm=_rms(val.tau),
    )


def _truth(run: IdentificationRun, true: np.ndarray) -> SimulationTruth:
    e, s = run.estimate, run.config.simulation
    error = e.values - true
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.abs(error) / e.std
        relative = np.abs(error) / np.abs(true)
    assert run.validation_predicted_true is not None
    return SimulationTruth(
        true=_values(true),
        error=_values(error),
        relative_error=_values(relative),
        error_over_std=_values(z),
        fraction_within_3_std=float(np.mean(z <= 3)),
        validation_torque_rms_nm=_rms(run.validation.tau - run.validation_predicted_true),
        simulation=SimulationSettings(
            position_noise_deg=s.position_noise_deg,
            torque_noise_nm=s.torque_noise_nm,
            seed=s.seed,
            payload=None if s.payload is None else s.payload.model_dump(mode="json"),
            controller=s.controller.type,
        ),
    )


def _excitation_report(run: IdentificationRun, x: ExcitationResult) -> ExcitationReport:
    peaks = x.excitation.peaks()
    deg = np.rad2deg
    return ExcitationReport(
        condition_number=float(x.condition_number),
        initial_condition_number=float(x.initial_condition_number),
        difficult_trajectory_condition_number=run.difficult_condition_number,
        iterations=x.iterations,
        evaluations=x.evaluations,
        optimizer=x.message,
        frequency_hz=float(x.excitation.frequency),
        harmonics=x.excitation.harmonics,
        limits=None if run.limits is None else run.limits.as_dict(),
        q_min_deg=deg(peaks["q_min"]).tolist(),
        q_max_deg=deg(peaks["q_max"]).tolist(),
        v_max_deg_s=deg(peaks["v_max"]).tolist(),
        a_max_deg_s2=deg(peaks["a_max"]).tolist(),
        trajectory=[spec.model_dump(mode="json") for spec in x.excitation.profile_specs()],
    )


def _consistent_report(run: IdentificationRun, k: ConsistentEstimate) -> ConsistentReport:
    assert run.consistent_predicted is not None
    return ConsistentReport(
        urdf="identified.urdf",
        estimate=_values(k.values),
        deviation_over_std=_values(k.deviation_sigma),
        consistent=k.consistent,
        optimizer=k.message,
        validation_torque_rms_nm=_rms(run.validation.tau - run.consistent_predicted),
        bodies=k.checks,
        standard_parameter_names=run.robot.standard_parameter_names(),
        standard_parameters=_values(k.standard),
        error=None if run.true is None else _values(k.values - run.true),
    )


def write_report(run: IdentificationRun, out: Path, plots: bool = True) -> IdentificationReport:
    """Write identification.json (:meth:`IdentificationReport.to_dict`), identified.urdf
    (consistent estimate), exciting_trajectory.yaml (the designed motion as experiment-config
    ``trajectory:`` entries) and the plots into ``out``; returns the report."""
    out.mkdir(parents=True, exist_ok=True)
    typed = report(run)
    if run.consistent is not None:
        c = run.config
        write_identified_urdf(
            source_urdf(c.robot, run.file.parent),
            run.robot,
            run.consistent.standard,
            out / "identified.urdf",
            _friction(run.consistent, run.robot.n),
            comment=f"identified by tarek identify {run.file.name} from {run.source}; "
            + (
                f"load with joints {list(c.joints)}"
                if c.joints is not None
                else f"load with locked_joints {list(c.locked_joints)}"
            ),
            armature=run.consistent.term("armature", run.robot.n),
        )
    if run.excitation is not None:
        (out / "exciting_trajectory.yaml").write_text(
            "# the exciting trajectory as `trajectory:` of an experiment config (starts at rest)\n"
            + yaml.safe_dump(
                {"trajectory": [spec.model_dump(mode="json") for spec in run.excitation.excitation.profile_specs()]},
                sort_keys=False,
            )
        )
    if plots:
        from tarek.identification.plots import plot_excitation, plot_validation

        plot_validation(run, out / "validation_torques.png")
        plot_excitation(run, out / "excitation.png")
    (out / "identification.json").write_text(json.dumps(typed.to_dict(), indent=2) + "\n")
    return typed
