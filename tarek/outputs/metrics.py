"""The metrics of a run, per joint: position and velocity errors (actual minus desired, in degrees),
torques, the sliding surfaces against their boundary layers, the filter's errors, the torque
beyond the actuators' limits and the contacts with hard stops; :func:`summarize` makes the run's
:class:`~tarek.outputs.summary.Summary` of them, with its warnings."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tarek.outputs.step_response import step_response_summary
from tarek.outputs.summary import EstimatorSummary, LimitsSummary, Summary, SurfaceSummary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment
from tarek.outputs.warnings import warnings

__all__ = ["summarize", "parameter_error", "hard_stop_contacts"]


def summarize(result: SimulationResult, experiment: Experiment) -> Summary:
    """The summary of a run (lists have one value per joint)."""
    # per joint rows (n, steps), contiguous: reductions along a run are then fast (a sweep summarizes
    # thousands of runs). The rows of a compiled run are strided views of one block: transposed
    # first, the arithmetic and the reductions run on contiguous memory (10x faster)
    e = np.rad2deg(_by_joint(result.q) - _by_joint(result.q_ref))
    de = np.rad2deg(_by_joint(result.v) - _by_joint(result.v_ref))
    empty = result.steps == 0
    summary = Summary(
        config=experiment.file.name if experiment.file is not None else experiment.name,
        robot=experiment.robot,
        joints=experiment.plant_model.joint_names,
        controller=experiment.pipeline.controller.kind,
        controller_parameters=experiment.pipeline.controller.describe(),
        duration_s=float(result.t[-1] + experiment.pipeline.dt) if not empty else 0.0,
        control_rate_hz=experiment.control_rate_hz,
        plant_step_s=experiment.plant.dt,
        max_abs_position_error_deg=_per_joint(_max_abs(e), empty),
        rms_position_error_deg=_per_joint(np.sqrt(np.mean(e**2, axis=1)), empty),
        max_abs_velocity_error_deg_s=_per_joint(_max_abs(de), empty),
        max_abs_torque_nm=_per_joint(_max_abs(_by_joint(result.tau)), empty),
        steps=result.steps,
        wall_time_s=result.wall_time_s,
        backend=result.backend,
        plant_engine=experiment.plant.engine,
        build_time_s=result.build_time_s,
        run_status=result.run_status,
        message=result.status,
        surface=_surface_summary(result, experiment.pipeline.controller),
        estimator=_estimator_summary(result, experiment),
        step_response=step_response_summary(result, experiment),
        limits=_limits_summary(result, experiment),
    )
    summary.warnings = warnings(result, experiment, summary)
    return summary


#: NIS means outside [n / NIS_FACTOR, n NIS_FACTOR] (n measured joints) are warned about
def _estimator_summary(result: SimulationResult, experiment: Experiment) -> EstimatorSummary | None:
    """Filter errors (estimate minus true), parameters and the normalized innovation squared
    (None where the run has none: a co-simulation, the NIS not being an output of the FMUs)."""
    ekf = experiment.pipeline.estimator
    if ekf is None or result.steps == 0:
        return None
    deg = np.rad2deg
    q_hat, v_hat, theta_hat = (result.signals[name] for name in ("q_hat", "v_hat", "theta_hat"))
    eq = deg(q_hat - result.q)
    ev = deg(v_hat - result.v)
    late = result.t >= 1.0
    # no innovation at the first sample (initialization); none at all in a co-simulation (not an FMU output)
    nis = result.signals["nis"][1:, 0] if "nis" in result.signals else np.zeros(0)

    def worst(x):  # max |x| per joint, reduced along contiguous per-joint rows (as the run's metrics are)
        return [float(v) for v in _max_abs(_by_joint(x))] if len(x) else None

    return EstimatorSummary(
        theta_names=list(ekf.parameter_names),
        theta_units=list(ekf.param.units),
        theta_true=[float(v) for v in experiment.theta_true()],
        theta_initial=[float(v) for v in ekf.theta0],
        theta_hat_final=[float(v) for v in theta_hat[-1]],
        max_abs_filter_position_error_deg=worst(eq),
        max_abs_filter_velocity_error_deg_s=worst(ev),
        max_abs_filter_position_error_after_1s_deg=worst(eq[late]),
        max_abs_filter_velocity_error_after_1s_deg_s=worst(ev[late]),
        filter_nis_mean=float(nis.mean()) if nis.size else None,
        base_parameter_relative_error_initial=experiment.base_parameter_error(ekf.theta0),
        base_parameter_relative_error_final=experiment.base_parameter_error(theta_hat[-1]),
        base_regressor_condition_number=experiment.excitation(
            experiment.pipeline.trajectory, float(result.t[-1]) + experiment.pipeline.dt
        ),
    )


def parameter_error(
    result: SimulationResult, experiment: Experiment, points: int = 500
) -> tuple[np.ndarray, np.ndarray]:
    """Times and the relative base-parameter error of theta_hat at up to ``points`` of them."""
    rows = np.unique(np.linspace(0, result.steps - 1, min(points, result.steps)).astype(int))
    theta = result.signals["theta_hat"]
    return result.t[rows], np.array([experiment.base_parameter_error(theta[k]) for k in rows])


def _surface_summary(result: SimulationResult, controller) -> SurfaceSummary | None:
    """For sliding controllers: when every |s_i| <= n_i first held, and the largest |s_i| after."""
    if controller.sliding_surface is None or result.steps == 0:
        return None
    s, layer = _by_joint(result.signals[controller.sliding_surface]), controller.parameters()["n"]
    outside = np.zeros(result.steps, dtype=bool)
    for s_i, n_i in zip(s, layer, strict=True):
        outside |= np.abs(s_i) > n_i
    layer_n = [float(x) for x in layer]
    if outside.all():
        return SurfaceSummary(None, None, layer_n)
    k = int(np.argmin(outside))
    return SurfaceSummary(float(result.t[k]), [float(x) for x in _max_abs(s[:, k:])], layer_n)


def _limits_summary(result: SimulationResult, experiment: Experiment) -> LimitsSummary | None:
    """The torque beyond the plant's actuator limit, the time at the controller's limit and the
    hard-stop contacts (:class:`~tarek.outputs.summary.LimitsSummary`); ``None`` for a run without limits."""
    plant, pipeline = experiment.plant, experiment.pipeline
    if plant.torque_limit is None and pipeline.torque_limit is None and not plant.hard_stops:
        return None
    limits = LimitsSummary()
    T, steps = pipeline.dt, result.steps
    tau = np.abs(_by_joint(result.tau))
    if plant.torque_limit is not None:
        excess = np.maximum(tau - plant.torque_limit[:, None], 0.0)  # NaN where tau is
        over = (excess > 0).sum(axis=1)
        limits.plant_torque_limit_nm = [float(x) for x in plant.torque_limit]
        limits.torque_over_limit_time_s = [float(k * T) for k in over]
        limits.torque_over_limit_fraction = [float(k / steps) if steps else 0.0 for k in over]
        limits.max_torque_excess_nm = [float(x) for x in excess.max(axis=1)] if steps else [0.0] * plant.n
        limits.rms_torque_excess_nm = (
            [float(x) for x in np.sqrt(np.mean(excess**2, axis=1))] if steps else [0.0] * plant.n
        )
    if pipeline.torque_limit is not None:
        at_limit = (tau >= pipeline.torque_limit[:, None] * (1.0 - 1e-12)).sum(axis=1)
        limits.controller_saturation_time_s = [float(k * T) for k in at_limit]
    if plant.hard_stops:
        contacts, times, first = hard_stop_contacts(result.t, result.q, plant)
        limits.hard_stop_contacts, limits.hard_stop_contact_time_s = contacts, [k * T for k in times]
        limits.hard_stop_first_contact_s = first
    return limits


def hard_stop_contacts(t: np.ndarray, q: np.ndarray, plant) -> tuple[list[int], list[int], list[float | None]]:
    """Per joint: the contacts with a hard stop at the samples ``q`` (steps, n) taken at ``t`` (a
    contact: a run of samples exactly at a position limit, where the stop puts a joint), the
    samples at a limit and the first contact's time (``None``: none). A contact shorter than the
    sampling period between two samples is not seen."""
    lower, upper = plant.robot.position_limits
    contacts, samples, first = [], [], []
    for j in range(plant.n):
        at = (q[:, j] == lower[j]) | (q[:, j] == upper[j]) if plant.stopped[j] else np.zeros(len(q), dtype=bool)
        starts = np.flatnonzero(at & ~np.concatenate(([False], at[:-1])))
        contacts.append(int(starts.size))
        samples.append(int(at.sum()))
        first.append(float(t[starts[0]]) if starts.size else None)
    return contacts, samples, first


def _by_joint(x: np.ndarray) -> np.ndarray:
    """(steps, n) -> contiguous (n, steps)."""
    return np.ascontiguousarray(np.asarray(x).T)


def _max_abs(x: np.ndarray) -> np.ndarray:
    """max |x| of each row (NaN if a row has one, as np.abs(x).max would)."""
    if x.shape[1] == 0:
        return np.full(x.shape[0], np.nan)
    return np.maximum(x.max(axis=1), -x.min(axis=1))


def _per_joint(values, empty: bool) -> list:
    return [] if empty else [float(x) for x in values]
