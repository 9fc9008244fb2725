"""The inertial parameters of one rigid body: its log-Cholesky parameters and physical checks.

A body's 10 dynamic parameters (Pinocchio's order: m, m c, the rotational inertia about the
joint frame) describe a physical mass distribution exactly when its pseudo-inertia
``J = [[Sigma, h], [h^T, m]]`` is positive definite. The log-Cholesky parameters
xi = (alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3) (Rucker & Wensing 2022;
``pin.LogCholeskyParameters``) write ``J = U U^T`` with
``U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]]``, so
that every xi is physical. Used by the estimator's log-Cholesky parametrization
(:mod:`tarek.estimation.parametrization`) and by the consistent identification
(:mod:`tarek.identification.consistent`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["log_cholesky", "physical_checks"]


def log_cholesky(dynamic: np.ndarray, floor: float = 1e-6) -> np.ndarray:
    """Log-Cholesky parameters of one body's 10 dynamic parameters (Pinocchio order), exact
    when its pseudo-inertia is definite by a margin (smallest eigenvalue >= floor / 4).

    A (nearly) singular one (a point mass, a massless body) is first made definite by adding
    ``floor`` kg m^2 of isotropic rotational inertia, tenfold more until it is (and 1e-3 kg to a
    zero mass)."""
    dynamic = np.asarray(dynamic, dtype=float).copy()
    if dynamic[0] <= 0:
        dynamic[:] = 0.0
        dynamic[0] = 1e-3
    J = pin.PseudoInertia.FromDynamicParameters(dynamic).toMatrix()
    for added in [0.0] + [floor * 10**k for k in range(30)]:
        J[:3, :3] += 0.5 * added * np.eye(3)  # Sigma + added/2 I  <=>  rotational inertia + added I
        if np.linalg.eigvalsh(J).min() >= 0.25 * floor:
            break
    P = np.eye(4)[::-1]
    U = P @ np.linalg.cholesky(P @ J @ P) @ P
    e = U[3, 3]
    Un = U / e
    return np.array([np.log(e), *np.log(np.diag(Un)[:3]), Un[0, 1], Un[1, 2], Un[0, 2], *Un[:3, 3]])


def physical_checks(standard: np.ndarray, tol: float = 1e-9) -> list[dict]:
    """Per body: mass (kg), principal moments about the centre of mass (kg m^2, ascending),
    and whether mass > 0, moments > 0 and the triangle inequalities I1 + I2 >= I3 hold (both to
    ``tol`` of the largest moment: a body at the edge, like a point mass or a rod, meets them
    with equality)."""
    out = []
    for j, dyn in enumerate(np.asarray(standard, dtype=float).reshape(-1, 10), start=1):
        inertia = pin.Inertia.FromDynamicParameters(dyn)
        moments = np.linalg.eigvalsh(inertia.inertia)
        scale = max(abs(moments).max(), 1e-300)
        out.append(
            {
                "body": j,
                "mass_kg": float(inertia.mass),
                "com_m": [float(x) for x in inertia.lever],
                "principal_moments_kg_m2": [float(x) for x in moments],
                "positive_mass": bool(inertia.mass > 0),
                "positive_definite": bool(moments[0] > -tol * scale),  # log-Cholesky: > 0 up to rounding
                "triangle_inequalities": bool(moments[0] + moments[1] >= moments[2] - tol * scale),
            }
        )
    return out
