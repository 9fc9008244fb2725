"""Figures of an identification: validation torques (measured vs predicted) and the exciting motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_validation", "plot_excitation"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_validation(run, path: Path) -> Path:
    """One subplot per joint: measured (filtered) torque, predicted by the estimate, by the
    consistent model and by the URDF's own parameters, on the validation data (not fitted)."""
    plt = _pyplot()
    val = run.validation
    n = val.tau.shape[1]
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8, 1.6 + 1.7 * n), squeeze=False)
    for j, (name, revolute) in enumerate(zip(run.robot.joint_names, run.robot.revolute, strict=True)):
        ax = axes[j, 0]
        unit = "N m" if revolute else "N"
        ax.plot(val.t, val.tau[:, j], "-", color="0.3", linewidth=1.2, label="measured")
        ax.set_ylabel(f"{name}\n{'torque' if revolute else 'force'} ({unit})")
        ax.grid(True, alpha=0.3)
        if not np.isfinite(run.validation_predicted[:, j]).any():
            ax.set_title("not fitted (estimation.fit_joints)", fontsize="small", loc="right")
            continue
        ax.plot(val.t, run.validation_predicted[:, j], "--", linewidth=1, label="predicted (LS estimate)")
        if run.consistent_predicted is not None:
            ax.plot(val.t, run.consistent_predicted[:, j], ":", linewidth=1, label="predicted (consistent model)")
        if run.validation_predicted_nominal is not None:
            ax.plot(
                val.t,
                run.validation_predicted_nominal[:, j],
                "-",
                color="C3",
                alpha=0.5,
                linewidth=0.8,
                label="predicted (URDF)",
            )
        rms = np.sqrt(np.mean((val.tau[:, j] - run.validation_predicted[:, j]) ** 2))
        ax.set_title(f"residual RMS {rms:.3g} {unit}", fontsize="small", loc="right")
    shown = next((ax for ax in axes[:, 0] if len(ax.get_lines()) > 1), axes[0, 0])
    shown.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{run.file.stem}: validation torques")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_excitation(run, path: Path) -> Path:
    """Positions, velocities and accelerations per joint (degrees): the exciting trajectory with
    its limits when it was designed, otherwise the fitting data (filtered, decimated)."""
    plt = _pyplot()
    fit, deg = run.fit, np.rad2deg
    n = fit.q.shape[1]
    t, q, v, a = fit.t, fit.q, fit.v, fit.a
    if run.excitation is not None:  # the designed motion itself, densely sampled
        t = np.linspace(0.0, fit.t[-1] + fit.t[0], 2000)
        q, v, a = run.excitation.excitation.trajectory()(t)
    fig, axes = plt.subplots(n, 3, sharex=True, figsize=(12, 1.4 + 1.5 * n), squeeze=False)
    limits = run.limits if run.excitation is not None else None
    for j in range(n):
        for col, (x, label, lim) in enumerate(
            (
                (q, "q (deg)", None if limits is None else (limits.lower[j], limits.upper[j])),
                (v, "v (deg/s)", None if limits is None else (-limits.velocity[j], limits.velocity[j])),
                (a, "a (deg/s²)", None if limits is None else (-limits.acceleration[j], limits.acceleration[j])),
            )
        ):
            ax = axes[j, col]
            ax.plot(t, deg(x[:, j]), linewidth=1)
            if lim is not None:
                for bound in lim:
                    ax.axhline(deg(bound), color="r", linestyle="--", linewidth=0.8)
            ax.set_ylabel(f"joint {j + 1}\n{label}" if col == 0 else label)
            ax.grid(True, alpha=0.3)
    for col in range(3):
        axes[-1, col].set_xlabel("time (s)")
    title = f"{run.file.stem}: fitting motion"
    if run.excitation is not None:
        title += f" (exciting trajectory, cond = {run.excitation.condition_number:.3g})"
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
