"""The inertial parameters an estimator works with, and how they set a robot model.

A :class:`Parametrization` maps an estimated vector ``theta`` (p values) to the base
parameters of :mod:`tarek.dynamics.base_parameters`,

    theta_b = theta_b0 + W (theta - theta0),

and the base parameters to a full standard parameter vector that Pinocchio's
algorithms can use: the dependent standard parameters keep the values of a reference
model, the independent ones absorb the rest (``theta_std[ind] = theta_b - K theta_ref[dep]``),
so that ``B theta_std = theta_b`` exactly and the torques are those of ``theta_b``.

Three kinds:

* :meth:`Parametrization.base` - all base parameters (``W = I``);
* :meth:`Parametrization.planar` - p1..p4 of section 9.4 for a horizontal two-link arm
  (``W = T^-1`` with ``p = T theta_b`` from :func:`~tarek.dynamics.base_parameters.change_of_basis`);
* :meth:`Parametrization.link` - the base parameters led by one link's standard parameters
  (e.g. to estimate a payload on that link), the others fixed.

These three are affine in theta. :class:`LogCholeskyParametrization` is not: theta holds the
log-Cholesky parameters of every body (``pin.LogCholeskyParameters``, Rucker & Wensing 2022),
so that *every* theta is a physically consistent mass distribution and a model set from any
estimate has a positive-definite mass matrix. Both kinds follow the contract
:class:`ThetaParametrization` (``names``, ``units``, ``p``, ``theta0``, ``standard(theta)``,
``jacobian(theta)`` = d theta_std / d theta, ``symbolic_standard``, ``apply``, ``model``,
``of_model``), which is what the filter relies on; a test checks both against it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from tarek.dynamics.base_parameters import BaseParameters, base_parameters, change_of_basis
from tarek.dynamics.closed_form import PlanarArm
from tarek.dynamics.inertia import log_cholesky
from tarek.dynamics.model import RobotModel, parameter_unit
from tarek.errors import ModelError

__all__ = ["ThetaParametrization", "LogCholeskyParametrization", "Parametrization", "PARAMETRIZATIONS"]


class ThetaParametrization(Protocol):
    """What the filter, the pipeline and the summary need of a parametrization theta of a model's
    inertial parameters (:class:`Parametrization`, :class:`LogCholeskyParametrization`)."""

    names: list[str]
    theta0: np.ndarray
    reference: np.ndarray

    @property
    def p(self) -> int:
        """The number of parameters in theta."""

    @property
    def units(self) -> list[str]:
        """The unit of each parameter."""

    def standard(self, theta: np.ndarray) -> np.ndarray:
        """The standard parameters (10 per body) that theta gives."""

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d standard / d theta at theta (10 N x p)."""

    def symbolic_standard(self, theta) -> Any:
        """:meth:`standard` as CasADi expressions of a symbolic theta."""

    def apply(self, robot: RobotModel, theta: np.ndarray) -> None:
        """Set ``robot``'s inertias to those theta gives."""

    def model(self, reference: RobotModel, theta: np.ndarray) -> RobotModel:
        """A copy of ``reference`` with the inertias theta gives."""

    def of_model(self, robot: RobotModel) -> np.ndarray:
        """The theta that describes ``robot`` (e.g. the true plant)."""


@dataclass
class Parametrization:
    """``theta`` (p) <-> base parameters (n_b) <-> standard parameters of ``reference``."""

    names: list[str]
    base: BaseParameters
    W: np.ndarray  # n_b x p
    theta0: np.ndarray  # p, the value at the reference
    reference: np.ndarray  # standard parameters of the reference model (10 N)
    units: list[str] = field(default_factory=list)  # one per theta; default: those of the base parameters named

    @property
    def p(self) -> int:
        return len(self.names)

    # ------------------------------------------------------------ construction
    @classmethod
    def base_parameters(cls, robot: RobotModel) -> Parametrization:
        base = base_parameters(robot)
        theta = robot.standard_parameters()
        return cls(list(base.names), base, np.eye(base.count), base.from_standard(theta), theta)

    @classmethod
    def planar(cls, robot: RobotModel) -> Parametrization:
        """p1..p4 of section 9.4 (kg m^2); the robot must be a horizontal two-link arm."""
        base = base_parameters(robot)
        if robot.n != 2 or base.count != 4:
            raise ModelError(
                f"the p1..p4 parametrization needs a horizontal two-link arm with 4 base parameters; "
                f"{robot.name} has {robot.n} joints and {base.count} base parameters"
            )
        T = change_of_basis(robot, base, PlanarArm.regressor)
        theta = robot.standard_parameters()
        return cls(
            ["p1", "p2", "p3", "p4"], base, np.linalg.inv(T), T @ base.from_standard(theta), theta, ["kg m^2"] * 4
        )

    @classmethod
    def link(cls, robot: RobotModel, link: str | int) -> Parametrization:
        """The base parameters whose leading standard parameter belongs to ``link``."""
        base = base_parameters(robot)
        j = robot.joint_id(link)
        chosen = [i for i, name in enumerate(base.names) if name.endswith(f"_{j}")]
        if not chosen:
            raise ModelError(
                f"link {link!r} leads no base parameter of {robot.name}; base parameters: {', '.join(base.names)}"
            )
        W = np.eye(base.count)[:, chosen]
        theta = robot.standard_parameters()
        return cls([base.names[i] for i in chosen], base, W, base.from_standard(theta)[chosen], theta)

    # ------------------------------------------------------------ maps
    def to_base(self, theta: np.ndarray) -> np.ndarray:
        return self.base.from_standard(self.reference) + self.W @ (np.asarray(theta, float) - self.theta0)

    def of_model(self, robot: RobotModel) -> np.ndarray:
        """The value of ``theta`` that describes ``robot`` (e.g. the true plant), by least squares
        when ``theta`` covers only part of the base parameters."""
        delta = self.base.from_standard(robot.standard_parameters()) - self.base.from_standard(self.reference)
        return self.theta0 + np.linalg.lstsq(self.W, delta, rcond=None)[0]

    def __post_init__(self):
        if not self.units:
            self.units = [parameter_unit(name) for name in self.names]
        dependent = np.setdiff1d(np.arange(self.reference.size), self.base.independent)
        # standard = fixed + S (W theta): the affine map from theta to the standard parameters
        fixed = self.reference.copy()
        base_ref = self.base.from_standard(self.reference)
        fixed[self.base.independent] = (
            base_ref - self.W @ self.theta0 - self.base.projection[:, dependent] @ self.reference[dependent]
        )
        self._fixed = fixed
        self.linear = np.zeros((self.reference.size, self.p))  # d theta_std / d theta
        self.linear[self.base.independent] = self.W

    def standard(self, theta: np.ndarray) -> np.ndarray:
        """Standard parameters (10 N) with base parameters ``to_base(theta)``."""
        return self._fixed + self.linear @ np.asarray(theta, float)

    def apply(self, robot: RobotModel, theta: np.ndarray) -> None:
        """Set ``robot``'s link inertias so that its base parameters are ``to_base(theta)``."""
        inertias = robot.model.inertias
        from_parameters = pin.Inertia.FromDynamicParameters
        for j, body in enumerate((self._fixed + self.linear @ theta).reshape(-1, 10), start=1):
            inertias[j] = from_parameters(body)

    def model(self, reference: RobotModel, theta: np.ndarray) -> RobotModel:
        """A copy of ``reference`` set to ``theta``."""
        out = reference.copy()
        self.apply(out, theta)
        return out

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d theta_std / d theta (10 N x p), constant."""
        return self.linear

    def symbolic_standard(self, theta) -> Any:
        """:meth:`standard` on a CasADi expression (the compiled pipeline)."""
        import casadi as ca

        linear = ca.sparsify(ca.DM(self.linear))  # mostly zeros: only the nonzeros become operations
        return ca.DM(self._fixed) + ca.mtimes(linear, theta)


#: The log-Cholesky parameters of one body, in Pinocchio's order.
LOG_CHOLESKY_NAMES = ("alpha", "d1", "d2", "d3", "s12", "s23", "s13", "t1", "t2", "t3")
#: m = exp(2 alpha) kg; the Cholesky factor's diagonal is exp(d) m, its other entries s, t in m
LOG_CHOLESKY_UNITS = ("ln sqrt(kg)", "ln m", "ln m", "ln m", "m", "m", "m", "m", "m", "m")


@dataclass
class LogCholeskyParametrization:
    """``theta`` = the 10 log-Cholesky parameters of each estimated body: all N bodies (10 N
    values), or one link's (e.g. a payload); the other bodies keep the reference's inertias.

    More states than base parameters: the non-identifiable combinations stay where the
    initial estimate put them (the filter's covariance grows along them only by Q2)."""

    names: list[str]
    theta0: np.ndarray
    bodies: list[int]  # the estimated bodies (1-based joint indices), in theta's order
    reference: np.ndarray  # standard parameters of the reference model (10 N)

    @classmethod
    def of(cls, robot: RobotModel, link: str | int | None = None) -> LogCholeskyParametrization:
        """Every body of ``robot``, or only ``link``'s; initial estimate: ``robot``'s inertias."""
        bodies = list(range(1, robot.model.njoints)) if link is None else [robot.joint_id(link)]
        names = [f"{k}_{j}" for j in bodies for k in LOG_CHOLESKY_NAMES]
        reference = robot.standard_parameters()
        return cls(names, cls._of_standard(reference, bodies), bodies, reference)

    @staticmethod
    def _of_standard(standard: np.ndarray, bodies: list[int]) -> np.ndarray:
        per_body = np.asarray(standard, float).reshape(-1, 10)
        return np.concatenate([log_cholesky(per_body[j - 1]) for j in bodies])

    @property
    def p(self) -> int:
        return len(self.names)

    @property
    def units(self) -> list[str]:
        return list(LOG_CHOLESKY_UNITS) * len(self.bodies)

    def _bodies(self, theta):
        return [pin.LogCholeskyParameters(body) for body in np.asarray(theta, float).reshape(-1, 10)]

    def standard(self, theta: np.ndarray) -> np.ndarray:
        out = self.reference.copy()
        for j, body in zip(self.bodies, self._bodies(theta), strict=True):
            out[10 * (j - 1) : 10 * j] = body.toDynamicParameters()
        return out

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d theta_std / d theta (10 N x p): one 10 x 10 block (Pinocchio's) per estimated body."""
        out = np.zeros((self.reference.size, self.p))
        for i, (j, body) in enumerate(zip(self.bodies, self._bodies(theta), strict=True)):
            out[10 * (j - 1) : 10 * j, 10 * i : 10 * i + 10] = body.calculateJacobian()
        return out

    def symbolic_standard(self, theta) -> Any:
        """:meth:`standard` on a CasADi expression: each body's pseudo-inertia ``J = U U^T`` with
        ``U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]]``
        gives m = J_33, m c = J_{0:3,3} and I = tr(S) I_3 - S with S = J_{0:3,0:3}
        (Pinocchio's ``LogCholeskyParameters.toDynamicParameters``; tested against it)."""
        import casadi as ca

        rows = [ca.DM(self.reference[10 * (j - 1) : 10 * j]) for j in range(1, self.reference.size // 10 + 1)]
        for i, j in enumerate(self.bodies):
            a, d1, d2, d3, s12, s23, s13, t1, t2, t3 = (theta[10 * i + k] for k in range(10))
            U = ca.exp(a) * ca.vertcat(
                ca.horzcat(ca.exp(d1), s12, s13, t1),
                ca.horzcat(0, ca.exp(d2), s23, t2),
                ca.horzcat(0, 0, ca.exp(d3), t3),
                ca.horzcat(0, 0, 0, 1),
            )
            J = ca.mtimes(U, U.T)
            S = J[:3, :3]
            trace = S[0, 0] + S[1, 1] + S[2, 2]
            rows[j - 1] = ca.vertcat(
                J[3, 3],
                J[0, 3],
                J[1, 3],
                J[2, 3],
                trace - S[0, 0],
                -S[0, 1],
                trace - S[1, 1],
                -S[0, 2],
                -S[1, 2],
                trace - S[2, 2],
            )
        return ca.vertcat(*rows)

    def apply(self, robot: RobotModel, theta: np.ndarray) -> None:
        """Set the estimated bodies' inertias (the others must be the reference's)."""
        inertias = robot.model.inertias
        for j, body in zip(self.bodies, self._bodies(theta), strict=True):
            inertias[j] = body.toInertia()

    def model(self, reference: RobotModel, theta: np.ndarray) -> RobotModel:
        out = reference.copy()
        self.apply(out, theta)
        return out

    def of_model(self, robot: RobotModel) -> np.ndarray:
        return self._of_standard(robot.standard_parameters(), self.bodies)


#: Every parametrization by its config name (``estimator.parameters``): (robot, link or None) -> it.
PARAMETRIZATIONS: dict[str, Callable[..., ThetaParametrization]] = {
    "base": lambda robot, link: Parametrization.base_parameters(robot),
    "planar": lambda robot, link: Parametrization.planar(robot),
    "link": lambda robot, link: Parametrization.link(robot, link),
    "consistent": lambda robot, link: LogCholeskyParametrization.of(robot, link),
}
