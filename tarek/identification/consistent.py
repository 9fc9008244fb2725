"""A physically consistent estimate of all standard parameters that maps onto the base estimate.

Each body's 10 standard parameters are written as a function of its 10 log-Cholesky
parameters xi = (alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3) (Rucker & Wensing 2022;
``pin.LogCholeskyParameters``): the pseudo-inertia ``J = U U^T`` with
``U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]]``
is positive definite for every xi, which is exactly the condition for a mass distribution
to exist: positive mass, positive-definite rotational inertia and the triangle inequalities
of its principal moments. No constraint is needed; scipy's ``least_squares`` minimizes

    || L^T ([B phi(xi); f] - theta_hat) ||^2 + lambda^2 || (phi(xi) - theta_prior) / s ||^2

over xi (and the joint terms f: friction, Stribeck excess and armature >= 0, offsets free),
where ``theta_hat`` is the least-squares estimate with
covariance ``C = (L L^T)^-1``: the first term is, up to a constant, the weighted torque
residual of the data (so the base parameters stay where the data put them, in units of
their standard deviations), the second a weak pull (``lambda``, default 1e-2) towards a
prior (the URDF's parameters; ``s`` is each body's largest |prior| parameter) that fixes the
standard parameters the data cannot see. When the least-squares estimate is itself
consistent with some mass distribution the result reproduces it to within ``lambda^2``
standard deviations; otherwise it is the nearest consistent one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from tarek.dynamics.base_parameters import BaseParameters
from tarek.dynamics.inertia import log_cholesky, physical_checks
from tarek.dynamics.model import RobotModel
from tarek.dynamics.regressor import JointTerms
from tarek.identification.estimate import Estimate

__all__ = ["ConsistentEstimate", "consistent_estimate"]


@dataclass
class ConsistentEstimate:
    """The result of :func:`consistent_estimate`.

    Attributes
    ----------
    standard: all standard parameters (10 per body, Pinocchio order), SI.
    base: their base parameters ``B @ standard`` (p_b,).
    friction: the joint terms (:class:`~tarek.identification.estimate.JointTerms`, kind by kind),
        ``None`` when none were identified.
    values: ``base`` followed by ``friction`` (same layout as the least-squares estimate).
    terms: which joint terms ``friction`` holds.
    deviation_sigma: (values - LS estimate) / LS standard deviation, per parameter.
    checks: :func:`physical_checks` of ``standard``.
    success, message, cost: from ``scipy.optimize.least_squares``.
    """

    standard: np.ndarray
    base: np.ndarray
    friction: np.ndarray | None
    values: np.ndarray
    deviation_sigma: np.ndarray
    checks: list[dict]
    success: bool
    message: str
    cost: float
    terms: JointTerms = JointTerms()

    def term(self, kind: str, n: int) -> np.ndarray | None:
        """One kind of joint term (n,), or ``None`` when it was not identified."""
        if self.friction is None or kind not in self.terms.kinds:
            return None
        k = self.terms.kinds.index(kind)
        return self.friction[k * n : (k + 1) * n]

    @property
    def consistent(self) -> bool:
        return all(c["positive_mass"] and c["positive_definite"] and c["triangle_inequalities"] for c in self.checks)

    def model(self, robot: RobotModel) -> RobotModel:
        """A copy of ``robot`` with these standard parameters (and friction)."""
        out = robot.copy()
        for j, dyn in enumerate(self.standard.reshape(-1, 10), start=1):
            out.model.inertias[j] = pin.Inertia.FromDynamicParameters(dyn)
        viscous, coulomb = self.term("viscous", robot.n), self.term("coulomb", robot.n)
        if viscous is not None and coulomb is not None:
            out = out.with_friction(np.maximum(viscous, 0.0), np.maximum(coulomb, 0.0))
        return out


def consistent_estimate(
    robot: RobotModel,
    base: BaseParameters,
    estimate: Estimate,
    prior: RobotModel | None = None,
    regularization: float = 1e-2,
    max_evaluations: int = 200,
) -> ConsistentEstimate:
    """The physically consistent standard parameters nearest to ``estimate`` (module docstring).

    ``prior`` (default: ``robot``) gives the starting point and the regularization target. Raises
    ``FloatingPointError`` when the optimizer ends at non-finite parameters and
    ``numpy.linalg.LinAlgError`` when the estimate's covariance cannot be inverted."""
    prior = robot if prior is None else prior
    bodies = robot.model.njoints - 1
    p_b = base.count
    theta_prior = prior.standard_parameters()
    scale = np.repeat(np.maximum(np.abs(theta_prior.reshape(bodies, 10)).max(axis=1), 1e-3), 10)
    xi0 = np.concatenate([log_cholesky(theta_prior[10 * b : 10 * b + 10]) for b in range(bodies)])
    terms = estimate.terms
    nonnegative = terms.nonnegative(robot.n)
    f0 = estimate.values[p_b:].copy()
    f0[nonnegative] = np.maximum(f0[nonnegative], 1e-9)
    B = base.projection
    lam = float(regularization)
    top_scale = max(np.abs(estimate.values).max(), 1e-12)

    def whitening(floor: float) -> np.ndarray:
        """L^T with C + floor^2 I = (L L^T)^-1: the LS covariance, its standard deviations floored
        at ``floor`` (noise-free data have std ~1e-17, which would make the problem singular)."""
        C = estimate.covariance + np.diag(np.full(estimate.count, floor**2))
        return np.linalg.cholesky(np.linalg.inv(C)).T

    def split(x):
        return x[: 10 * bodies], x[10 * bodies :]

    def phi(xi):
        params, jac = [], []
        for b in range(bodies):
            lc = pin.LogCholeskyParameters(xi[10 * b : 10 * b + 10])
            params.append(lc.toDynamicParameters())
            jac.append(lc.calculateJacobian())
        return np.concatenate(params), jac

    def residual(x, Lt):
        xi, f = split(x)
        with np.errstate(over="ignore", invalid="ignore"):
            theta, _ = phi(xi)
            values = np.concatenate([B @ theta, f])
            r = np.concatenate([Lt @ (values - estimate.values), lam * (theta - theta_prior) / scale])
        return np.where(
            np.isfinite(r), np.clip(r, -1e100, 1e100), 1e100
        )  # a trial step that overflows exp() is rejected

    def jacobian(x, Lt):
        xi, f = split(x)
        _, jac = phi(xi)
        D = np.zeros((10 * bodies, 10 * bodies))
        for b, Jb in enumerate(jac):
            D[10 * b : 10 * b + 10, 10 * b : 10 * b + 10] = Jb
        top = np.zeros((estimate.count, 10 * bodies + len(f)))
        top[:, : 10 * bodies] = Lt[:, :p_b] @ (B @ D)
        if len(f):
            top[:, 10 * bodies :] = Lt[:, p_b:]
        bottom = np.zeros((10 * bodies, 10 * bodies + len(f)))
        bottom[:, : 10 * bodies] = lam * D / scale[:, None]
        return np.vstack([top, bottom])

    x = np.concatenate([xi0, f0])
    lower = np.concatenate([np.full(10 * bodies, -np.inf), np.where(nonnegative, 0.0, -np.inf)])
    upper = np.full(len(x), np.inf)
    # continuation: loosely weighted data first (a well-scaled problem far from the solution),
    # then down to the actual standard deviations (floored at 1e-8 of the largest parameter)
    smallest_std = np.sqrt(np.diag(estimate.covariance)).min()
    for relative_floor in (1e-2, 1e-4, 1e-6, 1e-8):
        floor = relative_floor * top_scale
        with np.errstate(over="ignore"):  # far trial steps overflow exp(log-Cholesky); trf rejects them
            result = least_squares(
                residual,
                x,
                jac=jacobian,
                bounds=(lower, upper),
                method="trf",
                x_scale="jac",
                max_nfev=max_evaluations,
                xtol=1e-12,
                ftol=1e-12,
                gtol=1e-12,
                args=(whitening(floor),),
            )
        x = result.x
        if floor < smallest_std:
            break
    xi, f = split(result.x)
    with np.errstate(over="ignore", invalid="ignore"):
        theta, _ = phi(xi)
    if not np.isfinite(theta).all():
        raise FloatingPointError(
            f"its optimizer ended at non-finite standard parameters (the log-Cholesky exponentials overflowed; "
            f"scipy: {result.message})"
        )
    masses = theta.reshape(bodies, 10)[:, 0]
    if not np.all(masses > 1e-300):
        body = int(np.flatnonzero(~(masses > 1e-300))[0])
        raise FloatingPointError(
            f"its optimizer drove the mass of body {body + 1} ({robot.model.names[body + 1]}) to "
            f"{masses[body]:.3g} kg, below what a float can divide by (the log-Cholesky exponential "
            "underflowed): the data pull that body's parameters away from any mass distribution"
        )
    base_values = B @ theta
    values = np.concatenate([base_values, f])
    with np.errstate(divide="ignore", invalid="ignore"):
        deviation = (values - estimate.values) / estimate.std
    return ConsistentEstimate(
        theta,
        base_values,
        f.copy() if len(f) else None,
        values,
        deviation,
        physical_checks(theta),
        bool(result.success),
        str(result.message),
        float(result.cost),
        terms,
    )
