"""``tarek tune CONFIG``: the gains :mod:`tarek.control.tuning`'s rules propose for a config's
controller, as a per-joint table, and (``-o``) the config with those gains, runnable by ``tarek run``."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from tarek.control.tuning import Tuning, propose
from tarek.errors import ConfigError, ModelError

if TYPE_CHECKING:
    from tarek.simulation.experiment import Experiment

__all__ = ["tune", "format_tuning", "tuned_config"]

#: significant digits of the written gains (n rounded up, lambda down: the rules' bounds still hold)
DIGITS = 6


def tune(config, file: Path, bandwidth_hz=None, damping: float = 1.0) -> tuple[Tuning, Experiment]:
    """The tuning of the experiment of ``config`` (read from ``file``) and the experiment."""
    from tarek.config.build import build

    experiment = build(config, file)
    try:
        tuning = propose(
            experiment.pipeline.controller,
            experiment.pipeline.trajectory,
            experiment.duration,
            experiment.control_rate_hz,
            experiment.position_noise,
            experiment.velocity_noise,
            bandwidth_hz=bandwidth_hz,
            damping=damping,
        )
    except ModelError as exc:
        raise ConfigError(f"{file}: controller: {exc}") from None
    return tuning, experiment


#: each proposed gain's label (config key -> label with its unit)
_LABELS = {
    "pid": {"kp": "kp (1/s^2)", "kd": "kd (1/s)", "ki": "ki (1/s^3)"},
    "pd_gravity": {"kp": "kp (N m/rad)", "kd": "kd (N m s/rad)"},
    "smc": {"lambda": "lambda (1/s)", "n": "n (rad/s)", "k": "k (N m s/rad)"},
    "smfc": {"lambda": "lambda (1/s)", "n": "n (rad/s)"},
}


def format_tuning(tuning: Tuning, joints, rate_hz: float) -> str:
    """The per-joint table of a tuning for the terminal."""
    rows: list[tuple[str, list[str]]] = []
    for key, values in tuning.gains.items():
        rows.append((_LABELS[tuning.kind][key], [f"{x:.4g}" for x in values]))
    if tuning.bandwidth_hz is not None:
        rows.append(("bandwidth (Hz)", [f"{x:.4g}" for x in tuning.bandwidth_hz]))
    if tuning.error_bound is not None:
        rows.append(("error bound n/lambda (deg)", [f"{x:.4g}" for x in np.rad2deg(tuning.error_bound)]))
    if tuning.required_rate_hz is not None:
        rows.append(("required rate (1/s)", [f"{x:.4g}" for x in tuning.required_rate_hz]))
    if tuning.current_required_rate_hz is not None:
        rows.append(("  with the config's gains", [f"{x:.4g}" for x in tuning.current_required_rate_hz]))
    width = max(len(label) for label, _ in rows)
    lines = [f"{tuning.kind} gains for {rate_hz:g} Hz control:"]
    lines.append(" " * width + "".join(f"{j[:12]:>13}" for j in joints))
    lines += [f"{label:<{width}}" + "".join(f"{x:>13}" for x in values) for label, values in rows]
    lines += [f"limited by {reason}" for reason in _reasons(tuning, joints)]
    return "\n".join(lines + [f"note: {note}" for note in tuning.notes])


def _reasons(tuning: Tuning, joints) -> list[str]:
    """What limited the choice, once per reason: ``(<joints>): <reason>`` (``every joint`` if all)."""
    out = []
    for reason in dict.fromkeys(tuning.limited_by):
        which = [j for j, r in zip(joints, tuning.limited_by, strict=True) if r == reason]
        out.append(f"({'every joint' if len(which) == len(joints) else ', '.join(which)}): {reason}")
    return out


def _rounded(x: float, up: bool | None) -> float:
    """``x`` to :data:`DIGITS` significant digits, rounded up, down or to nearest (None)."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    scale = 10.0 ** (math.floor(math.log10(abs(x))) - DIGITS + 1)
    rounding: Callable[[float], int] = math.ceil if up else math.floor if up is False else round
    step = rounding(x / scale)
    return float(f"{step * scale:.{DIGITS}g}")


def tuned_config(config, file: Path, tuning: Tuning) -> str:
    """The YAML text of ``config`` (everything as it was resolved, the defaults left out) with the
    controller's gains replaced by ``tuning``'s, and a relative robot path made absolute if it is
    the config folder's file (so that the written config runs from anywhere)."""
    data = config.model_dump(mode="json", by_alias=True, exclude_defaults=True)
    controller = data["controller"]
    for key, values in tuning.gains.items():
        up = True if key == "n" else False if key == "lambda" else None
        controller[key] = [_rounded(float(x), up) for x in values]
    controller.pop("gains", None)  # the gains are now written out
    robot = Path(config.robot)
    if not robot.is_absolute() and (file.parent / robot).is_file():
        data["robot"] = str((file.parent / robot).resolve())
    rate = f"{config.control_rate_hz:g} Hz"
    data["description"] = f"tuned by tarek tune for {rate}: {config.description}".rstrip(": ")
    joints = [f"joint {j + 1}" for j in range(len(tuning.limited_by))]
    header = [
        f"# {file.name} with the gains `tarek tune` proposes ({tuning.kind}, {rate} control; docs/tuning.md).",
        *(f"# limited by {reason}" for reason in _reasons(tuning, joints)),
    ]
    return "\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
