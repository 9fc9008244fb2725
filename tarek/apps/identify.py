"""``tarek identify CONFIG.yaml [--data LOG] [--out DIR] [--set KEY=VALUE ...] [--no-plots]``
(the arguments are declared in :mod:`tarek.apps.cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tarek.identification.report import IdentificationReport

__all__ = ["IDENTIFY_FILES", "format_report", "identify_output", "run"]


def format_report(report: IdentificationReport) -> str:
    """A short terminal summary of an identification (what identification.json holds)."""
    import numpy as np

    lines = [
        f"{report.config}: {report.robot}, {len(report.names)} parameters "
        f"({report.method}, {report.fit_samples} samples, one every {report.derivatives.decimate}, "
        f"from {report.source})"
    ]
    if report.excitation is not None:
        x = report.excitation
        lines.append(
            f"exciting trajectory: condition number {x.condition_number:.4g} (random start "
            f"{x.initial_condition_number:.4g}, difficult trajectory "
            f"{x.difficult_trajectory_condition_number:.4g})"
        )
    lines.append(
        f"condition number of the fitting data: {report.condition_number:.4g}"
        + (
            ""
            if report.normalized_condition_number is None
            else f" (column-normalized: {report.normalized_condition_number:.4g})"
        )
    )
    if report.truth is not None:
        rel = [r for r in report.truth.relative_error if r is not None]
        lines.append(
            f"errors: {100 * report.truth.fraction_within_3_std:.1f} % within 3 std; median relative error "
            f"{float(np.median(rel)):.3g}"
        )
    fmt = lambda xs: ", ".join("-" if x is None else f"{x:.4g}" for x in xs)  # noqa: E731
    v = report.validation
    lines.append(f"validation torque RMS (N m): {fmt(v.torque_rms_nm)}")
    if report.truth is not None:
        lines.append(f"  with the true parameters:  {fmt(report.truth.validation_torque_rms_nm)}")
    lines.append(f"  with the URDF's (nominal): {fmt(v.torque_rms_nominal_nm)}")
    lines.append(f"  moving:                    {fmt(v.torque_rms_moving_nm)}")
    lines.append(f"  at rest:                   {fmt(v.torque_rms_at_rest_nm)}")
    if report.recorded is not None:
        d = report.recorded.fit
        lines.append(
            f"data: {d.rows_read} rows read, {d.repeats_dropped} exact repeats dropped, steps "
            f"{1e3 * d.step_min_s:.3g}-{1e3 * d.step_max_s:.3g} ms (median {1e3 * d.step_median_s:.3g}), "
            f"{d.gaps} gaps; {'resampled to' if d.resampled else 'kept at'} {d.rate_hz:.4g} Hz, "
            f"{d.samples} samples from {d.start_s:.4g} to {d.end_s:.4g} s"
            + ("" if d.format == "csv" else f" ({d.format}; time: {d.clock})")
        )
    if report.consistent is not None:
        k = report.consistent
        lines.append(
            f"physically consistent: {k.consistent}; validation torque RMS (N m): {fmt(k.validation_torque_rms_nm)}"
        )
    lines += [f"warning: {w}" for w in report.warnings]
    return "\n".join(lines)


#: the files tarek identify writes into its folder (besides PNG plots): the ones it replaces
IDENTIFY_FILES = ("identification.json", "identified.urdf", "exciting_trajectory.yaml")


def identify_output(name: str) -> bool:
    """Whether ``name`` is a file ``tarek identify`` writes into its folder."""
    return name in IDENTIFY_FILES or name.endswith(".png")


def run(args: argparse.Namespace) -> int:
    from tarek.identification.config import load_identification_config
    from tarek.identification.workflow import run_identification, write_report
    from tarek.outputs.run_folder import RunFolder

    folder = RunFolder(args.out, owns=identify_output) if args.out else None
    config, file = load_identification_config(args.config, args.set)
    # the folder is replaced as a whole: a kill leaves the earlier identification or this one
    with folder or RunFolder(Path("results") / file.stem, owns=identify_output) as folder:
        print(f"identifying {file.name} -> {folder.path}", file=sys.stderr)
        result = run_identification(config, file, args.data, progress=not args.quiet)
        content = write_report(result, folder.staging, plots=not args.no_plots)
        out = folder.commit()
    print(format_report(content))
    written = "identification.json" + (", identified.urdf" if result.consistent is not None else "")
    print(f"wrote {out}/{written}" + ("" if args.no_plots else " and plots"))
    return 0
