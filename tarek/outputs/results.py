"""What a run leaves behind: ``summary.json``, the time series, ``config.yaml`` and PNG plots.

Errors are actual minus desired (``q - q_ref``), reported in degrees; the time series
(``timeseries.csv``, or ``timeseries.parquet`` with ``output.format: parquet``) is SI (s, rad,
rad/s, N m) with one column per joint named ``signal[i]`` (1-based), one row per control sample
or per ``output.record_rate_hz``. The summary and the plots use every control sample.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from tarek.errors import StorageError
from tarek.outputs.summary import EstimatorSummary, Summary, SurfaceSummary
from tarek.simulation.result import SimulationResult

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment

__all__ = [
    "summarize",
    "write_timeseries",
    "read_timeseries",
    "record_every",
    "write_plots",
    "write_outputs",
    "format_summary",
    "parameter_error",
    "warnings",
    "TIMESERIES",
]


def summarize(result: SimulationResult, experiment: Experiment) -> Summary:
    """The summary of a run (lists have one value per joint)."""
    # per joint rows (n, steps), contiguous: reductions along a run are then fast (a sweep summarizes
    # thousands of runs)
    e = np.rad2deg(_by_joint(result.q - result.q_ref))
    de = np.rad2deg(_by_joint(result.v - result.v_ref))
    empty = result.steps == 0
    summary = Summary(
        config=experiment.file.name if experiment.file is not None else experiment.name,
        robot=experiment.robot,
        joints=experiment.plant_model.joint_names,
        controller=experiment.pipeline.controller.kind,
        controller_parameters=experiment.pipeline.controller.describe(),
        duration_s=float(result.t[-1] + experiment.pipeline.dt) if not empty else 0.0,
        control_rate_hz=experiment.control_rate_hz,
        plant_step_s=experiment.plant.h,
        max_abs_position_error_deg=_per_joint(_max_abs(e), empty),
        rms_position_error_deg=_per_joint(np.sqrt(np.mean(e**2, axis=1)), empty),
        max_abs_velocity_error_deg_s=_per_joint(_max_abs(de), empty),
        max_abs_torque_nm=_per_joint(_max_abs(_by_joint(result.tau)), empty),
        steps=result.steps,
        wall_time_s=result.wall_time_s,
        backend=result.backend,
        build_time_s=result.build_time_s,
        run_status=result.run_status,
        message=result.status,
        surface=_surface_summary(result, experiment.pipeline.controller),
        estimator=_estimator_summary(result, experiment),
    )
    summary.warnings = warnings(result, experiment, summary)
    return summary


#: NIS means outside [n / NIS_FACTOR, n NIS_FACTOR] (n measured joints) are warned about
NIS_FACTOR = 3.0
#: a shipped run that shows the planar arm's parameters converging on an exciting trajectory
EXCITING_EXAMPLE = "ch9_tarek_exciting"


def warnings(result: SimulationResult, experiment: Experiment, summary: Summary) -> list[str]:
    """What a user should know about a run that the status does not say (empty when nothing)."""
    out = []
    pipeline, rate = experiment.pipeline, experiment.control_rate_hz
    required = summary.controller_parameters.get("required_rate_hz")
    if required and rate < max(required):
        out.append(
            f"the control rate {rate:g} Hz is below the rate the {pipeline.controller.kind.upper()} needs, "
            f"{max(required):.3g} 1/s (controller_parameters.required_rate_hz): the sampled loop can leave the "
            "boundary layer and the torque rises; raise control_rate_hz"
        )
    if pipeline.torque_limit is not None and result.steps:
        at_limit = np.abs(result.tau) >= pipeline.torque_limit * (1.0 - 1e-12)
        for j in np.flatnonzero(at_limit.any(axis=0)):
            share = at_limit[:, j].mean()
            out.append(
                f"the torque limit {pipeline.torque_limit[j]:g} N m of joint {j + 1} was reached "
                f"({100 * share:.3g} % of the samples, first at t = {result.t[np.argmax(at_limit[:, j])]:.4g} s)"
            )
    if result.steps:
        out += _urdf_limit_warnings(result, experiment.plant_model)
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


def _urdf_limit_warnings(result: SimulationResult, arm) -> list[str]:
    """A torque, speed or position beyond the URDF's own limits (those it gives: finite, > 0)."""
    model, out = arm.model, []
    checks = (
        ("torque", np.abs(result.tau).max(axis=0), model.effortLimit, ("N m", "N")),
        ("speed", np.abs(result.v).max(axis=0), model.velocityLimit, ("rad/s", "m/s")),
    )
    for j, (name, revolute) in enumerate(zip(arm.joint_names, arm.revolute, strict=True)):
        for what, reached, limits, units in checks:
            limit, unit = float(limits[j]), units[0 if revolute else 1]
            if np.isfinite(limit) and 0 < limit < reached[j]:
                out.append(
                    f"joint {name}'s {what} reached {reached[j]:.3g} {unit}, above its URDF limit {limit:.3g} {unit}"
                )
        low, high = float(model.lowerPositionLimit[j]), float(model.upperPositionLimit[j])
        q = result.q[:, j]
        if np.isfinite(low) and np.isfinite(high) and low < high and (q.min() < low or q.max() > high):
            unit = "rad" if revolute else "m"
            out.append(
                f"joint {name} left its URDF position range [{low:.4g}, {high:.4g}] {unit} "
                f"(reached {q.min():.4g} to {q.max():.4g} {unit})"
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
    from tarek.dynamics.base_parameters import base_parameters
    from tarek.dynamics.regressor import trajectory_condition_number
    from tarek.errors import ConfigError
    from tarek.simulation.experiment import build_trajectory, load_robot

    try:
        config, file = load_config(EXCITING_EXAMPLE)
    except ConfigError:
        return None
    robot = load_robot(config, file)
    if structure(robot.model)[1] != arm:
        return None
    trajectory = build_trajectory(config.trajectory, robot.n, file)
    return trajectory_condition_number(robot, base_parameters(robot), trajectory, config.duration)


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

    def worst(x):
        return [float(v) for v in np.abs(x).max(axis=0)] if len(x) else None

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


TIMESERIES = {"csv": "timeseries.csv", "parquet": "timeseries.parquet"}


def write_timeseries(result: SimulationResult, folder: Path, format: str = "csv", every: int = 1) -> Path:
    """Every ``every``-th row of the run's time series as CSV (shortest round-trip numbers) or
    Parquet, by pyarrow's writers; returns the file."""
    table = result.table(every)
    path = folder / TIMESERIES[format]
    if format == "csv":
        import pyarrow.csv as pcsv

        pcsv.write_csv(table, path, pcsv.WriteOptions(quoting_style="none", quoting_header="none", batch_size=65536))
    else:
        import pyarrow.parquet as pq

        pq.write_table(table, path)
    return path


def read_timeseries(path: Path) -> dict[str, np.ndarray]:
    """Columns of a time series file (CSV or Parquet, by its suffix) by header name."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        return {name: column.to_numpy() for name, column in zip(table.column_names, table.columns, strict=True)}
    with open(path) as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(header)}


def record_every(config) -> int:
    """Control samples per row of the time series (``output.record_rate_hz``)."""
    rate = config.output.record_rate_hz
    return 1 if rate is None else max(1, int(round(config.control_rate_hz / rate)))


def format_summary(summary: Summary) -> str:
    """A short table for the terminal."""
    rows = [
        ("max |q - q_ref| (deg)", summary.max_abs_position_error_deg),
        ("rms  q - q_ref  (deg)", summary.rms_position_error_deg),
        ("max |v - v_ref| (deg/s)", summary.max_abs_velocity_error_deg_s),
        ("max |tau| (N m)", summary.max_abs_torque_nm),
    ]
    filtered, surface = summary.estimator, summary.surface
    if filtered is not None and filtered.max_abs_filter_position_error_after_1s_deg is not None:  # a run past 1 s
        rows += [
            ("max |q_hat - q| after 1 s (deg)", filtered.max_abs_filter_position_error_after_1s_deg),
            ("max |v_hat - v| after 1 s (deg/s)", filtered.max_abs_filter_velocity_error_after_1s_deg_s or []),
        ]
    width = max(len(label) for label, _ in rows)
    lines = [
        f"{summary.config}: {summary.robot}, {summary.controller}, {summary.duration_s:.4g} s at "
        f"{summary.control_rate_hz:g} Hz (plant step {summary.plant_step_s:g} s), status: {summary.message}"
    ]
    lines.append(" " * width + "".join(f"{j[:12]:>13}" for j in summary.joints))
    for label, values in rows:
        lines.append(f"{label:<{width}}" + "".join(f"{x:>13.4g}" for x in values))
    parameters = summary.controller_parameters
    for key, label in (
        ("P", "P (N m s/rad)"),
        ("Q", "Q (N m)"),
        ("K_Fz_max", "K_Fz|max (rad/s^2)"),
        ("required_rate_hz", "required rate (1/s)"),
    ):
        if key in parameters:
            lines.append(f"{label:<{width}}" + "".join(f"{x:>13.4g}" for x in parameters[key]))
    if surface is not None and surface.max_abs_s_after_reaching is not None:
        lines.append(
            f"{'max |s| after reaching':<{width}}" + "".join(f"{x:>13.4g}" for x in surface.max_abs_s_after_reaching)
        )
    if filtered is not None:
        lines.append(
            f"base parameters of theta_hat: relative error {filtered.base_parameter_relative_error_initial:.3g} "
            f"-> {filtered.base_parameter_relative_error_final:.3g}"
        )
    built = f", built in {summary.build_time_s:.3g} s" if summary.build_time_s else ""
    lines.append(f"wall time {summary.wall_time_s:.3g} s ({summary.backend}{built})")
    lines += [f"warning: {w}" for w in summary.warnings]
    return "\n".join(lines)


def write_plots(
    result: SimulationResult,
    folder: Path,
    title: str,
    theta_true: Sequence[float] | None = None,
    theta_names: Sequence[str] | None = None,
    parameter_error: tuple[np.ndarray, np.ndarray] | None = None,
    theta_units: Sequence[str] | None = None,
) -> list[Path]:
    """Figures like 7.1-7.17 (one subplot per joint) and, with an estimator, 9.3-9.4, the
    parameter estimates against ``theta_true`` (up to 12 parameters; the CSV has them all) and,
    given as ``(t, error)``, the relative base-parameter error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    deg = np.rad2deg
    figures = {
        "positions.png": ("position (deg)", [("desired", deg(result.q_ref), "--"), ("actual", deg(result.q), "-")]),
        "velocities.png": ("velocity (deg/s)", [("desired", deg(result.v_ref), "--"), ("actual", deg(result.v), "-")]),
        "position_errors.png": ("q - q_ref (deg)", [("error", deg(result.q - result.q_ref), "-")]),
        "velocity_errors.png": ("v - v_ref (deg/s)", [("error", deg(result.v - result.v_ref), "-")]),
        "torques.png": ("torque (N m)", [("tau", result.tau, "-")]),
    }
    if "s" in result.signals:
        figures["sliding_surfaces.png"] = ("s (rad/s)", [("s", result.signals["s"], "-")])
    if "q_hat" in result.signals:
        figures["filter_position_errors.png"] = (
            "q_hat - q (deg)",
            [("filter error", deg(result.signals["q_hat"] - result.q), "-")],
        )
        figures["filter_velocity_errors.png"] = (
            "v_hat - v (deg/s)",
            [("filter error", deg(result.signals["v_hat"] - result.v), "-")],
        )
        theta = result.signals["theta_hat"]
        if theta.shape[1] <= 12:
            truth = np.broadcast_to(
                np.asarray(theta_true if theta_true is not None else np.full(theta.shape[1], np.nan)), theta.shape
            )
            figures["parameters.png"] = ("theta", [("estimate", theta, "-"), ("true", truth, "--")])
    units = list(theta_units) if theta_units else ["1"] * result.signals.get("theta_hat", np.zeros((0, 0))).shape[1]

    def save(fig, filename):
        fig.tight_layout()
        path = folder / filename
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    written: list[Path] = []
    for filename, (ylabel, curves) in figures.items():
        rows = curves[0][1].shape[1]
        fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(8, 1.6 + 1.7 * rows), squeeze=False)
        for j in range(rows):
            ax = axes[j, 0]
            for label, values, style in curves:
                ax.plot(result.t, values[:, j], style, label=label, linewidth=1)
            if filename == "parameters.png":
                name = theta_names[j] if theta_names else f"theta[{j + 1}]"
                ax.set_ylabel(f"{name}\n({units[j]})")
            else:
                ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
            ax.grid(True, alpha=0.3)
        if len(curves) > 1:
            axes[0, 0].legend(loc="best", fontsize="small")
        axes[-1, 0].set_xlabel("time (s)")
        fig.suptitle(f"{title}: {ylabel.split(' (')[0]}")
        save(fig, filename)
    if parameter_error is not None:
        fig, ax = plt.subplots(figsize=(8, 3.2))
        ax.semilogy(*parameter_error, linewidth=1)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("relative error (1)")
        ax.grid(True, which="both", alpha=0.3)
        fig.suptitle(f"{title}: base parameters of theta_hat, |theta_b - theta_b,true| / |theta_b,true|")
        save(fig, "parameter_error.png")
    return written


def write_outputs(
    result: SimulationResult, experiment: Experiment, folder: Path, plots: bool = True, named: Path | None = None
) -> Summary:
    """Write summary.json, the time series, config.yaml (the resolved config) and plots into ``folder``
    (a StorageError if the folder cannot be written, e.g. on a full disk; it names ``named``, the
    run's folder, when ``folder`` is the temporary one it is written into)."""
    try:
        return _write_outputs(result, experiment, folder, plots)
    except OSError as exc:
        raise StorageError.of(f"writing the outputs into {named or folder}", exc) from None


def _write_outputs(result: SimulationResult, experiment: Experiment, folder: Path, plots: bool) -> Summary:
    folder.mkdir(parents=True, exist_ok=True)
    summary = summarize(result, experiment)
    (folder / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    for stale in TIMESERIES.values():  # a rerun in another format leaves one time series
        (folder / stale).unlink(missing_ok=True)
    c = experiment.config
    if c is None:  # made from objects: every sample as CSV, and no config to write back
        write_timeseries(result, folder)
    else:
        write_timeseries(result, folder, c.output.format, record_every(c))
        (folder / "config.yaml").write_text(yaml.safe_dump(c.model_dump(mode="json"), sort_keys=False))
    if plots and result.steps > 1:
        error = parameter_error(result, experiment) if experiment.pipeline.estimator is not None else None
        filtered = summary.estimator
        write_plots(
            result,
            folder,
            experiment.name,
            None if filtered is None else filtered.theta_true,
            None if filtered is None else filtered.theta_names,
            error,
            None if filtered is None else filtered.theta_units,
        )
    return summary
