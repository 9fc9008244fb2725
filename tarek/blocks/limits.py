"""The torque bound of a generated pipeline step's shells: the largest |tau[i]| a pipeline FMU
(``tarek export-fmu``) or an exported controller (``tarek export-controller``) outputs; a larger
one fails the step."""

from __future__ import annotations

import numpy as np

__all__ = ["TORQUE_BOUND_FACTOR", "torque_bound"]

#: the bound is this many times the joint's effort limit
TORQUE_BOUND_FACTOR = 1000.0


def torque_bound(effort_limit: np.ndarray) -> np.ndarray:
    """A thousand times the joint's effort limit, far beyond any torque the arm could be given,
    so that only a tunable off by orders of magnitude (``G = 1e300``) reaches it; infinite (only
    a non-finite torque fails) for a joint whose URDF declares no limit."""
    effort = np.asarray(effort_limit, dtype=float)
    declared = np.isfinite(effort) & (effort > 0)
    return np.where(declared, TORQUE_BOUND_FACTOR * np.where(declared, effort, 0.0), np.inf)
