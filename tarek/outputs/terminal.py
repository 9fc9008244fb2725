"""A run's summary as the terminal shows it: a table per joint and the warnings."""

from __future__ import annotations

from collections.abc import Sequence

from tarek.outputs.summary import Summary
from tarek.outputs.warnings import LIMITS

__all__ = ["format_summary"]


def format_summary(summary: Summary) -> str:
    """A short table for the terminal."""
    rows: list[tuple[str, Sequence[float | None]]] = [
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
    response = summary.step_response
    if response is not None:
        rows += [
            ("step rise time 10-90 % (s)", response.step_rise_time_s),
            ("step overshoot (%)", response.step_overshoot_percent),
            ("step settling time 2 % (s)", response.step_settling_time_s),
            ("step steady-state error (deg)", response.step_steady_state_error_deg),
        ]
    width = max(len(label) for label, _ in rows)
    on = "" if summary.plant_engine == "pinocchio" else f" on {summary.plant_engine.replace('mujoco', 'MuJoCo', 1)}"
    lines = [
        f"{summary.config}: {summary.robot}{on}, {summary.controller}, {summary.duration_s:.4g} s at "
        f"{summary.control_rate_hz:g} Hz (plant step {summary.plant_step_s:g} s), status: {summary.message}"
    ]
    lines.append(" " * width + "".join(f"{j[:12]:>13}" for j in summary.joints))
    for label, values in rows:
        lines.append(f"{label:<{width}}" + "".join(f"{'-' if x is None else format(x, '.4g'):>13}" for x in values))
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
    beyond = sum(w.startswith(LIMITS) for w in summary.warnings)
    if beyond:
        lines.append(
            ("status ok, but " if summary.ok else "")
            + f"beyond limits: {beyond} 'limits:' warning(s) above say where the run went beyond its arm's URDF "
            "limits or its actuators' (docs/limits.md)"
        )
    return "\n".join(lines)
