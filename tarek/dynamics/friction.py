"""Joint friction: viscous plus Coulomb per joint (eqs. 2.28-2.31 of the dissertation),

    F(v) = viscous * v + coulomb * sign(v),   sign(0) = 0,   (N m; viscous N m s/rad, coulomb N m)

written once for NumPy arrays and CasADi expressions alike (``sign`` is CasADi's for a CasADi
``v``). Pinocchio's algorithms know nothing of it: the inverse dynamics add it
(:func:`add_friction`), the forward dynamics take it off the torque before ABA
(:func:`remove_friction`). Each keeps its own order of operations (``tau + viscous v + coulomb
sign(v)``, ``tau - viscous v - coulomb sign(v)``), so NumPy and generated C round alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["friction_torque", "add_friction", "remove_friction"]


def _sign(v):
    if type(v).__module__.startswith("casadi"):  # SX, MX or DM; casadi is imported only by who uses it
        import casadi as ca

        return ca.sign(v)
    return np.sign(v)


def friction_torque(viscous, coulomb, v) -> Any:
    """F(v) = viscous v + coulomb sign(v)."""
    return viscous * v + coulomb * _sign(v)


def add_friction(tau, viscous, coulomb, v) -> Any:
    """tau + F(v): a rigid-body torque (RNEA's) made the joint torque of an arm with friction."""
    return tau + viscous * v + coulomb * _sign(v)


def remove_friction(tau, viscous, coulomb, v) -> Any:
    """tau - F(v): the torque that accelerates the rigid bodies (ABA's input) of a joint torque."""
    return tau - viscous * v - coulomb * _sign(v)
