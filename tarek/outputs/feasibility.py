"""Whether the reference itself is within the arm's limits (``tarek run CONFIG --check``).

The trajectory is evaluated on a grid over the run (steps of at most 1 ms, at most 20,001
instants) and, per joint, its position, speed and the torque it needs are compared with the
URDF's limits (those the URDF gives: a finite range, a velocity or effort limit > 0). The torque
is the arm's inverse dynamics along the reference, tau = M(q_ref) a_ref + C(q_ref, v_ref) v_ref +
g(q_ref) + friction (RNEA with gravity, on the plant's model: its masses and friction, without
payload events), compared with the plant's actuator limit when it has one, else the URDF's
effort limit. URDFs carry no acceleration limits, so accelerations are not checked. A tracking
controller needs more than this (its feedback on the errors), never less.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tarek.blocks.trajectories import JointTrajectory
from tarek.dynamics.model import RobotModel

__all__ = ["Excess", "reference_excesses", "NO_ACCELERATION_LIMITS", "MAX_SAMPLES"]

#: instants the reference is evaluated at, at most
MAX_SAMPLES = 20_001
#: what ``--check`` says about accelerations
NO_ACCELERATION_LIMITS = "the URDF gives no acceleration limits: the reference's accelerations are not checked"


@dataclass(frozen=True)
class Excess:
    """A reference beyond a limit on one joint: what (``position``, ``speed``, ``torque``), the
    largest value it needs and the limit, in the config's units (deg, deg/s, N m; m, m/s, N for
    a prismatic joint), when (s), and whose limit it is (``URDF`` or ``plant``)."""

    joint: str
    quantity: str
    needed: float
    limit: float
    unit: str
    time_s: float
    source: str = "URDF"

    def __str__(self) -> str:
        return (
            f"the reference needs {self.needed:.4g} {self.unit} of {self.quantity} on joint {self.joint} "
            f"(at t = {self.time_s:.4g} s), above its {self.source} limit {self.limit:.4g} {self.unit}"
        )


def _declared(limit: float) -> bool:
    return bool(np.isfinite(limit) and 0 < limit < 1e10)


def reference_excesses(
    trajectory: JointTrajectory,
    model: RobotModel,
    duration: float,
    torque_limit: np.ndarray | None = None,
) -> list[Excess]:
    """Every joint and quantity where the reference over [0, ``duration``] s needs more than
    ``model``'s URDF limits allow (``torque_limit``: the plant's actuator limit in N m, which
    replaces the URDF's effort limit); the largest excess of each, in joint order (a reference too
    large for floats to hold in the config's units shows as inf)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _excesses(trajectory, model, duration, torque_limit)


def _excesses(
    trajectory: JointTrajectory, model: RobotModel, duration: float, torque_limit: np.ndarray | None
) -> list[Excess]:
    samples = int(min(MAX_SAMPLES, max(2, np.ceil(duration / 1e-3) + 1)))
    t = np.linspace(0.0, duration, samples)
    q, v, a = (np.asarray(x, dtype=float).reshape(samples, model.n) for x in trajectory(t))
    tau = np.array([model.inverse_dynamics(q[k], v[k], a[k]) for k in range(samples)])
    lower, upper = model.position_limits
    velocity, effort = model.velocity_limit, model.effort_limit
    source = "URDF" if torque_limit is None else "plant"
    effort = effort if torque_limit is None else np.asarray(torque_limit, dtype=float)
    out = []
    for j, (name, revolute) in enumerate(zip(model.joint_names, model.revolute, strict=True)):
        scale = 180.0 / np.pi if revolute else 1.0
        units = ("deg", "deg/s", "N m") if revolute else ("m", "m/s", "N")
        low, high = lower[j], upper[j]
        if np.isfinite(low) and np.isfinite(high) and abs(low) < 1e10 and abs(high) < 1e10 and low < high:
            beyond = np.maximum(low - q[:, j], q[:, j] - high)
            k = int(np.argmax(beyond))
            if beyond[k] > 0:
                bound = low if q[k, j] < low else high
                out.append(Excess(name, "position", q[k, j] * scale, bound * scale, units[0], float(t[k])))
        for quantity, values, limit, unit, factor, who in (
            ("speed", v[:, j], velocity[j], units[1], scale, "URDF"),
            ("torque", tau[:, j], effort[j], units[2], 1.0, source),
        ):
            k = int(np.argmax(np.abs(values)))
            if _declared(limit) and abs(values[k]) > limit:
                out.append(Excess(name, quantity, abs(values[k]) * factor, limit * factor, unit, float(t[k]), who))
    return out
