"""A run's PNG plots (matplotlib, Agg): positions, errors, torques, sliding surfaces, the filter's
errors and parameter estimates."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tarek.simulation.result import SimulationResult

__all__ = ["write_plots", "PLOT_LIMIT"]

#: the largest magnitude a figure shows: beyond it (a diverged run's 1e308 or inf) matplotlib cannot
#: compute an axis (ValueError: arange: cannot compute length), and no physical quantity is there
PLOT_LIMIT = 1e100


def _plottable(values) -> np.ndarray:
    """``values`` with what no axis can show (not finite, or beyond :data:`PLOT_LIMIT`) left out (nan)."""
    values = np.asarray(values, dtype=float)
    return np.where(np.abs(values) <= PLOT_LIMIT, values, np.nan)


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

    # a diverged run's values overflow in degrees or differences: beyond PLOT_LIMIT, left out below
    with np.errstate(over="ignore", invalid="ignore"):
        deg = np.rad2deg
        figures = {
            "positions.png": ("position (deg)", [("desired", deg(result.q_ref), "--"), ("actual", deg(result.q), "-")]),
            "velocities.png": (
                "velocity (deg/s)",
                [("desired", deg(result.v_ref), "--"), ("actual", deg(result.v), "-")],
            ),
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
                ax.plot(result.t, _plottable(values[:, j]), style, label=label, linewidth=1)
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
        ax.semilogy(parameter_error[0], _plottable(parameter_error[1]), linewidth=1)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("relative error (1)")
        ax.grid(True, which="both", alpha=0.3)
        fig.suptitle(f"{title}: base parameters of theta_hat, |theta_b - theta_b,true| / |theta_b,true|")
        save(fig, "parameter_error.png")
    return written
