"""What a run's numbers mean for its user, as warnings in ``summary.json`` and on the terminal: a
run beyond the URDF's limits or its actuators' (those warnings start with :data:`LIMITS`), a
filter whose estimates diverge from the truth or whose NIS is far from its expected value, a
trajectory that excites the parameters weakly (with the condition number, and a shipped config
where they converge)."""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from tarek.outputs.summary import Summary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment

__all__ = ["warnings", "NIS_FACTOR", "EXCITING_EXAMPLE", "LIMITS"]

#: how a warning about a limit the run went beyond begins (the terminal counts them)
LIMITS = "limits: "


NIS_FACTOR = 3.0
#: a shipped run that shows the planar arm's parameters converging on an exciting trajectory
EXCITING_EXAMPLE = "ch9_tarek_exciting"


def warnings(result: SimulationResult, experiment: Experiment, summary: Summary) -> list[str]:
    """What a user should know about a run that the status does not say (empty when nothing)."""
    out = []
    pipeline = experiment.pipeline
    out += _rate_warning(experiment, summary)
    out += result.plant_warnings  # what a MuJoCo plant clipped, or why MuJoCo stopped
    if pipeline.torque_limit is not None and result.steps:
        at_limit = np.abs(result.tau) >= pipeline.torque_limit * (1.0 - 1e-12)
        for j in np.flatnonzero(at_limit.any(axis=0)):
            share = at_limit[:, j].mean()
            out.append(
                f"the torque limit {pipeline.torque_limit[j]:g} N m of joint {j + 1} was reached "
                f"({100 * share:.3g} % of the samples, first at t = {result.t[np.argmax(at_limit[:, j])]:.4g} s)"
            )
    if result.steps:
        out += _actuator_warnings(summary, experiment.plant_model.joint_names)
        out += _urdf_limit_warnings(result, experiment)
    surface = summary.surface
    if surface is not None and surface.max_abs_s_after_reaching is not None:
        for k, (s, n) in enumerate(zip(surface.max_abs_s_after_reaching, surface.boundary_layer_n, strict=True)):
            if s > n * (1 + 1e-9):
                out.append(
                    f"|s| of joint {k + 1} left the boundary layer after reaching it (max |s| {s:.3g} rad/s against "
                    f"n = {n:.3g} rad/s): the sliding condition does not hold there"
                )
    filtered = summary.estimator
    nis = None if filtered is None else filtered.filter_nis_mean
    if nis is not None:
        n = experiment.plant_model.n
        if not n / NIS_FACTOR <= nis <= n * NIS_FACTOR:
            where = "far above" if nis < n else "far below"
            out.append(
                f"the filter's mean NIS is {nis:.3g}, expected about {n} (the measured joints) if estimator.R were "
                f"the variance of the measurement noise: estimator.R is {where} what the innovations show"
                + (
                    " (the filter smooths more than the noise needs)"
                    if nis < n
                    else " (or Q1 understates the model's errors)"
                )
            )
    if (
        filtered is not None
        and filtered.base_parameter_relative_error_final > filtered.base_parameter_relative_error_initial
    ):
        initial, final = filtered.base_parameter_relative_error_initial, filtered.base_parameter_relative_error_final
        cond = filtered.base_regressor_condition_number
        text = (
            f"theta_hat ended farther from the truth than it started (base-parameter error {initial:.3g} -> "
            f"{final:.3g}): the trajectory excites the parameters weakly (condition number of the base regressor "
            f"along it: {cond:.3g})"
        )
        example = _exciting_example(experiment)
        if example is not None:
            text += (
                f"; on an exciting trajectory they converge: tarek run {EXCITING_EXAMPLE} (condition number "
                f"{example:.3g})"
            )
        else:
            text += "; an exciting trajectory (tarek identify designs one) lets them converge"
        out.append(text)
    return out


def _actuator_warnings(summary: Summary, joints: list[str]) -> list[str]:
    """The torque sent beyond the plant's actuator limit, and the hard stops hit."""
    limits, out = summary.limits, list[str]()
    if limits is None:
        return out
    if limits.plant_torque_limit_nm is not None:
        rows = zip(
            joints,
            limits.plant_torque_limit_nm,
            limits.torque_over_limit_time_s or [],
            limits.torque_over_limit_fraction or [],
            limits.max_torque_excess_nm or [],
            limits.rms_torque_excess_nm or [],
            strict=True,
        )
        for name, limit, time, share, worst, rms in rows:
            if time > 0:
                out.append(
                    f"{LIMITS}joint {name}'s actuator saturated at {limit:.3g} N m for {time:.4g} s "
                    f"({100 * share:.3g} % of the run): the torque sent exceeded it by up to {worst:.3g} N m "
                    f"(RMS over the run {rms:.3g} N m)"
                )
    if limits.hard_stop_contacts is not None:
        rows_stop = zip(
            joints,
            limits.hard_stop_contacts,
            limits.hard_stop_contact_time_s or [],
            limits.hard_stop_first_contact_s or [],
            strict=True,
        )
        for name, contacts, time, first in rows_stop:
            if contacts:
                out.append(
                    f"{LIMITS}joint {name} hit its hard stop {contacts} time(s), first at t = {first:.4g} s, "
                    f"{time:.4g} s at the limit in all"
                )
    return out


def _rate_warning(experiment: Experiment, summary: Summary) -> list[str]:
    """A control rate below the sliding law's required rate, with what else would fix it per joint:
    a wider layer n or a gentler slope lambda (:func:`tarek.control.tuning.rate_fixes`), or ``tarek tune``."""
    from tarek.control.tuning import LayerRates, rate_fixes

    controller: Any = experiment.pipeline.controller  # a sliding law: lam, n_layer
    rate = experiment.control_rate_hz
    required = summary.controller_parameters.get("required_rate_hz")
    if not required or rate >= max(required):
        return []
    text = (
        f"the control rate {rate:g} Hz is below the rate the {controller.kind.upper()} needs, "
        f"{max(required):.3g} 1/s (controller_parameters.required_rate_hz): the sampled loop can leave the "
        f"boundary layer and the torque rises; raise control_rate_hz to {max(required):.3g} Hz"
    )
    wider, gentler = rate_fixes(LayerRates.of(controller), controller.lam, controller.n_layer, rate)
    names = experiment.controller_model.joint_names
    slow = [j for j in range(len(names)) if required[j] > rate]
    text += ", or widen the layer: " + ", ".join(
        f"{names[j]} n >= {wider[j]:.3g} rad/s (now {controller.n_layer[j]:.3g})" for j in slow
    )
    gentle = [j for j in slow if gentler[j] == gentler[j]]
    if gentle:
        text += ", or lower the slope: " + ", ".join(
            f"{names[j]} lambda <= {gentler[j]:.3g} 1/s (now {controller.lam[j]:.3g})" for j in gentle
        )
    if len(gentle) < len(slow):
        text += " (no lambda is enough on " + ", ".join(names[j] for j in slow if j not in gentle) + ")"
    where = f" {experiment.file}" if experiment.file is not None else ""
    return [f"{text}; or let tarek tune{where} propose lambda and n per joint"]


def _urdf_limit_warnings(result: SimulationResult, experiment: Experiment) -> list[str]:
    """A torque, speed or position beyond the URDF's own limits (those it gives: finite, > 0); a
    torque only where the plant's actuators do not saturate at or below the URDF's limit (there
    :func:`_actuator_warnings` says how much), a position only without hard stops."""
    plant, arm = experiment.plant, experiment.plant_model
    model, out = arm.model, []
    saturated = np.zeros(arm.n) if plant.torque_limit is None else plant.torque_limit
    # per joint rows, contiguous (the run's columns are strided views: reductions on them are slow)
    tau, v, q_rows = (np.ascontiguousarray(x.T) for x in (result.tau, result.v, result.q))
    checks = (
        ("torque", np.maximum(tau.max(axis=1), -tau.min(axis=1)), model.effortLimit, ("N m", "N")),
        ("speed", np.maximum(v.max(axis=1), -v.min(axis=1)), model.velocityLimit, ("rad/s", "m/s")),
    )
    for j, (name, revolute) in enumerate(zip(arm.joint_names, arm.revolute, strict=True)):
        for what, reached, limits, units in checks:
            limit, unit = float(limits[j]), units[0 if revolute else 1]
            if what == "torque" and plant.torque_limit is not None and saturated[j] <= limit:
                continue
            if np.isfinite(limit) and 0 < limit < reached[j]:
                hint = (
                    " (the plant applies it; plant.torque_limit_nm: urdf saturates it there)"
                    if what == "torque"
                    else ""
                )
                out.append(
                    f"{LIMITS}joint {name}'s {what} reached {reached[j]:.3g} {unit}, above its URDF limit "
                    f"{limit:.3g} {unit}{hint}"
                )
        low, high = float(model.lowerPositionLimit[j]), float(model.upperPositionLimit[j])
        q = q_rows[j]
        if plant.stopped[j]:
            continue
        if np.isfinite(low) and np.isfinite(high) and low < high and (q.min() < low or q.max() > high):
            unit = "rad" if revolute else "m"
            out.append(
                f"{LIMITS}joint {name} left its URDF position range [{low:.4g}, {high:.4g}] {unit} "
                f"(reached {q.min():.4g} to {q.max():.4g} {unit}; plant.joint_limits: stop holds it there)"
            )
    return out


def _exciting_example(experiment: Experiment) -> float | None:
    """The condition number of :data:`EXCITING_EXAMPLE`'s trajectory if it is about the same arm
    (the same kinematics and gravity: the same structure hash, whatever file or object it came from)."""
    from tarek.codegen.dynamics import structure

    return _exciting_condition_number(structure(experiment.plant_model.model)[1])


@lru_cache(maxsize=8)
def _exciting_condition_number(arm: str) -> float | None:
    """:func:`_exciting_example` for the arm of structure hash ``arm`` (computed once per arm and
    process: it depends on the kinematics and gravity only, and a sweep summarizes thousands of runs)."""
    from tarek.codegen.dynamics import structure
    from tarek.config import load_config
    from tarek.config.build import build_trajectory, load_robot
    from tarek.dynamics.base_parameters import base_parameters
    from tarek.dynamics.regressor import trajectory_condition_number
    from tarek.errors import ConfigError

    try:
        config, file = load_config(EXCITING_EXAMPLE)
    except ConfigError:
        return None
    robot = load_robot(config, file)
    if structure(robot.model)[1] != arm:
        return None
    trajectory = build_trajectory(config.trajectory, robot.n, file)
    return trajectory_condition_number(robot, base_parameters(robot), trajectory, config.duration)
