"""Continuous-discrete extended Kalman filter of joint states and inertial parameters (chapters VIII-IX).

State ``x = [q, v, theta]`` (n, n, p), input the applied torque ``u``, model (eqs. 9.3-9.6)

    q' = v,   v' = a(q, v, theta, u) = ABA_theta(q, v, u - F(v)),   theta' = sigma(theta) + w2,

with torque noise ``w1`` entering through ``G(x) = [0; M^-1; 0]`` and random-walk
parameters ``w2`` (eq. 9.5); ``Q = diag(Q1, Q2)`` are their spectral densities. The
sigma-modification of section 9.2 keeps theta within a priori bounds: ``sigma_i =
-alpha (theta_i - theta_min_i)`` below, ``-alpha (theta_i - theta_max_i)`` above (the print's
third case reads "theta_i < theta_max"; it must be "theta_i > theta_max"), zero between.

The filter is written as CasADi expressions (:meth:`ExtendedKalmanFilter.symbolic_step`) and runs
as generated code with the rest of the pipeline. The Jacobian F = df/dx (eqs. 9.9-9.12; 9.12 is
F23, not a second F21) comes from the implicit form of the dynamics, ``M(q) a + h(q, v) + F(v) =
u``: ``da/dx = -M^-1 dr/dx`` with r Pinocchio's generated RNEA (plus friction) at the acceleration
ABA gives, differentiated by CasADi in q, v and theta (in theta's columns the regressor times d
standard / d theta, ``Parametrization.symbolic_standard``), and ``M^-1 = da/du`` from CRBA's M
through its Cholesky factor: half the operations of differentiating ABA itself.

Sampled measurements ``z_k = q(t_k) + v_k`` (H = [I 0 0], covariance R): between samples the
mean follows the second-order Taylor step ``x + T f + T^2/2 F f`` (local error O(T^3), 1e-12 rad
per 0.1 ms step on the two-link arm), and the covariance the discretized transition of
``P' = F P + P F^T + G Q G^T`` over the sample period T with F, G frozen at the start,
``Phi = I + F T + (F T)^2 / 2``, ``P- = Phi P Phi^T + G Q G^T T``; the update uses the Joseph
form ``P+ = (I - K H) P- (I - K H)^T + K R K^T``, which keeps P symmetric positive definite.
The first measurement starts the filter at ``x0 = [z0, 0, theta_0]``, ``P0`` (section 9.3.1).

The covariance algebra uses the structure instead of dense N x N products (N = 2n + p):
Phi = [[A, B], [0, D]] with D diagonal (the parameters are constant up to the
sigma-modification), so ``[A B] P`` takes one product with the n x N block ``J = da/dx``
(:class:`_Transition`), the parameter block of ``Phi P Phi^T`` is ``D P D`` and its parameter
rows ``D (P [A B]^T)``, no product; H selects q, so ``W = P- H^T`` is a column slice and ``H P-
H^T`` a block; the Joseph form, expanded as ``P- - K W^T - W K^T + K S K^T`` (the same function
of K, so as insensitive to K's rounding to first order), is ``P- + C + C^T`` with ``C = K (K S
/ 2 - W)^T``: one N x n x N product, and P+ exactly symmetric without a symmetrizing pass.
"""

from __future__ import annotations

from typing import Any, Literal, Protocol

import numpy as np
from pydantic import model_validator

from tarek.blocks.layout import Layout, Signal, Slot, Tunable
from tarek.dynamics.friction import add_friction, remove_friction
from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError
from tarek.estimation.parametrization import ThetaParametrization
from tarek.spec import PerJoint, Strict, config_unit, spec_field

__all__ = ["Estimator", "ExtendedKalmanFilter"]


#: the noise the filter assumes (units and meaning shared by the config spec and the FMU's parameters)
R_NOISE = Tunable("R", "R", "rad2", "EKF measurement noise variance", minimum=0.0, positive=True)
Q1_NOISE = Tunable("Q1", "Q1", "N2.m2.s", "EKF torque noise spectral density", minimum=0.0)


class EKFSpec(Strict):
    """Extended Kalman filter of joint states and inertial parameters (chapters VIII-IX);
    the controller then runs on its estimates (TAREK)."""

    type: Literal["ekf"]
    parameters: Literal["base", "planar", "link", "consistent"] = spec_field(
        "base",
        "",
        "what theta is: all base parameters, p1..p4 of section 9.4 (horizontal two-link arm), one link's, "
        "or every body's 10 log-Cholesky parameters (any estimate is a physically consistent mass distribution)",
    )
    link: str | None = spec_field(
        None,
        "",
        "the link (name or 1-based index) for parameters: link, or for consistent "
        "to estimate only that link's log-Cholesky parameters (null: every link's)",
    )
    initial_estimate: list[float] | None = spec_field(
        None, "", "theta_0 in the parametrization's units; null: the controller model's"
    )
    R: PerJoint = spec_field(1e-4, config_unit(R_NOISE.unit), "measurement noise variance (section 9.3.2)")
    Q1: PerJoint = spec_field(0.01, config_unit(Q1_NOISE.unit), "torque noise spectral density (model confidence)")
    Q2: PerJoint = spec_field(0.0025, "theta^2/s", "parameter random-walk spectral density")
    P0_q: PerJoint = spec_field(1e-4, "rad^2", "initial variance of q (section 9.3.1)")
    P0_v: PerJoint = spec_field(1e-4, "rad^2/s^2", "initial variance of v (start at rest)")
    P0_theta: PerJoint = spec_field(1e-4, "theta^2", "initial variance of theta")
    theta_min: list[float] | None = spec_field(
        None, "", "a priori lower bounds of theta (sigma-modification, section 9.2)"
    )
    theta_max: list[float] | None = spec_field(None, "", "a priori upper bounds of theta")
    alpha: float = spec_field(0.0, "1/s", "gain of the sigma-modification (0: off)", ge=0)

    @model_validator(mode="after")
    def _checks(self):
        if self.parameters == "link" and self.link is None:
            raise ValueError("parameters: link needs link: <link name or index>")
        for key in ("R", "Q1", "Q2", "P0_q", "P0_v", "P0_theta"):
            if any(x < 0 for x in getattr(self, key)):
                raise ValueError(f"{key} must be >= 0")
        if any(x <= 0 for x in self.R):
            raise ValueError("R must be > 0")
        return self


class Estimator(Protocol):
    """What the pipeline needs of a state and parameter estimator (:class:`ExtendedKalmanFilter`):
    its period, sizes, runtime parameters, parametrization, model and one symbolic step."""

    dt: float
    p: int
    model: RobotModel
    param: ThetaParametrization
    theta0: np.ndarray

    @property
    def state_size(self) -> int:
        """Length of the flat running state (mean and covariance)."""

    @property
    def state_layout(self) -> Layout:
        """The flat running state's slots: started, mean [q, v, theta], covariance, nis (an
        exported controller's reinit restarts the mean and covariance in place)."""

    @property
    def signal_layout(self) -> Layout:
        """What it records every step, in order (its part of the pipeline's record)."""

    @property
    def fmu_signals(self) -> tuple[str, ...]:
        """The signals of :attr:`signal_layout` a pipeline FMU exports, in its order."""

    @property
    def tunables(self) -> tuple[Tunable, ...]:
        """Its FMU parameters (a subset of :meth:`parameters`) with units."""

    @property
    def parameter_names(self) -> list[str]:
        """theta's names (the parametrization's)."""

    @property
    def symbol_type(self) -> Any:
        """``casadi.SX`` or ``casadi.MX``: the graph its step is built in."""

    def parameters(self) -> dict[str, np.ndarray]:
        """The runtime parameters of :meth:`symbolic_step`: name -> values."""

    def symbolic_step(
        self, P: dict, state, z, u, dynamics, standard, viscous, coulomb
    ) -> tuple[Any, Any, Any, Any, Any]:
        """(state_next, q_hat, v_hat, theta_hat, nis) as CasADi expressions."""


#: the filter's signals: q_hat and v_hat (n each), theta_hat (p), nis (1)
SIGNALS = (
    Signal("q_hat", "rad", "estimated joint position"),
    Signal("v_hat", "rad/s", "estimated joint velocity"),
    Signal("theta_hat", "1", "estimated inertial parameter"),
    Signal("nis", "1", "normalized innovation squared"),
)


class ExtendedKalmanFilter:
    """EKF over ``model`` (its own copy: the structure, gravity and friction the filter assumes;
    its inertias follow theta).

    Parameters (per-joint / per-parameter vectors or scalars): ``Q1`` torque noise density
    (N^2 m^2 s), ``Q2`` parameter random-walk density (unit of theta squared per s), ``R``
    measurement variance (rad^2), ``P0`` initial variances of q, v, theta, ``theta_min``,
    ``theta_max`` and ``alpha`` (1/s) of the sigma-modification (``None``: no bounds).
    """

    def __init__(
        self,
        model: RobotModel,
        parametrization: ThetaParametrization,
        theta0,
        dt: float,
        Q1,
        Q2,
        R,
        P0_q,
        P0_v,
        P0_theta,
        theta_min=None,
        theta_max=None,
        alpha: float = 0.0,
    ):
        self.model = model.copy()
        self.param = parametrization
        self.n, self.p = model.n, parametrization.p
        self.dt = float(dt)
        n, p = self.n, self.p

        def vec(x, size, name):
            out = np.broadcast_to(np.asarray(x, float), (size,)).copy()
            if np.any(out < 0) or not np.all(np.isfinite(out)):
                raise ModelError(f"EKF {name} must be finite and >= 0")
            return out

        self.theta0 = np.asarray(theta0, float)
        if self.theta0.shape != (p,):
            raise ModelError(
                f"EKF initial estimate needs {p} values ({', '.join(parametrization.names)}), got {self.theta0.size}"
            )
        self.Q1, self.Q2, self.R = vec(Q1, n, "Q1"), vec(Q2, p, "Q2"), vec(R, n, "R")
        if np.any(self.R <= 0):
            raise ModelError("EKF R must be > 0 (position measurement variance)")
        self.P0 = np.concatenate(
            [vec(P0_q, n, "P0 (q)"), vec(P0_v, n, "P0 (v)"), vec(P0_theta, p, "P0 (theta)")]
        )  # diagonal
        self.theta_min = None if theta_min is None else np.broadcast_to(np.asarray(theta_min, float), (p,)).copy()
        self.theta_max = None if theta_max is None else np.broadcast_to(np.asarray(theta_max, float), (p,)).copy()
        if self.theta_min is not None and self.theta_max is not None and np.any(self.theta_min >= self.theta_max):
            raise ModelError("EKF theta_min must be below theta_max")
        self.alpha = float(alpha)
        with np.errstate(over="ignore", invalid="ignore"):  # refused below if it overflows
            standard = self.param.standard(self.theta0)
        if not np.all(np.isfinite(standard)):
            raise ModelError(
                f"EKF initial estimate {self.theta0.tolist()} gives link inertias that are not finite numbers"
            )
        self.param.apply(self.model, self.theta0)

    # ------------------------------------------------------------ compiled form
    @property
    def state_layout(self) -> Layout:
        """The flat running state of :meth:`symbolic_step`: started flag, mean [q, v, theta],
        covariance (column-major), the last NIS."""
        N = 2 * self.n + self.p
        return Layout(
            "ekf_state",
            [
                Slot("started", 1, "1", "nonzero once the first measurement arrived"),
                Slot("mean", N, "1", "state estimate [q_hat, v_hat, theta_hat]"),
                Slot("covariance", N * N, "1", "state covariance P, column-major"),
                Slot("nis", 1, "1", "normalized innovation squared of the last update"),
            ],
        )

    @property
    def state_size(self) -> int:
        return self.state_layout.size

    @property
    def signal_layout(self) -> Layout:
        return Layout(
            "ekf_signals",
            [
                Slot(SIGNALS[0].name, self.n, SIGNALS[0].unit, SIGNALS[0].description),
                Slot(SIGNALS[1].name, self.n, SIGNALS[1].unit, SIGNALS[1].description),
                Slot(SIGNALS[2].name, self.p, SIGNALS[2].unit, SIGNALS[2].description),
                Slot(SIGNALS[3].name, 1, SIGNALS[3].unit, SIGNALS[3].description),
            ],
        )

    #: nis is not an output of the FMUs (their value references are a contract)
    fmu_signals = ("q_hat", "v_hat", "theta_hat")

    @property
    def parameter_names(self) -> list[str]:
        return list(self.param.names)

    @property
    def tunables(self) -> tuple[Tunable, ...]:
        labels = tuple(self.param.names)
        return (
            R_NOISE,
            Q1_NOISE,
            Tunable("Q2", "Q2", "1", "EKF parameter random-walk spectral density", labels=labels, minimum=0.0),
            Tunable("theta_0", "theta0", "1", "EKF initial parameter estimate", "fixed", labels),
        )

    def parameters(self) -> dict[str, np.ndarray]:
        """Runtime parameters of :meth:`symbolic_step` (noise, prior, bounds)."""
        values = {
            "R": self.R,
            "Q1": self.Q1,
            "Q2": self.Q2,
            "P0": self.P0,
            "theta_0": self.theta0,
            "alpha": np.array([self.alpha]),
        }
        if self.theta_min is not None:
            values["theta_min"] = self.theta_min
        if self.theta_max is not None:
            values["theta_max"] = self.theta_max
        return values

    def symbolic_sigma(self, P: dict, theta) -> Any:
        """sigma(theta) of the sigma-modification as a CasADi expression (its derivative by AD)."""
        import casadi as ca

        out = 0 * theta
        if self.theta_max is not None:
            out = ca.if_else(theta > P["theta_max"], -P["alpha"] * (theta - P["theta_max"]), out)
        if self.theta_min is not None:
            out = ca.if_else(theta < P["theta_min"], -P["alpha"] * (theta - P["theta_min"]), out)
        return out

    #: Above this many filter states the matrix algebra is a graph of matrix operations (CasADi MX,
    #: loops in the generated C) instead of unrolled scalars (SX), whose code and compile time grow
    #: with the cube of the state count.
    MATRIX_GRAPH_FROM = 20

    @property
    def symbol_type(self) -> Any:
        import casadi as ca

        return ca.MX if 2 * self.n + self.p >= self.MATRIX_GRAPH_FROM else ca.SX

    def linearization_function(self, dynamics, standard) -> Any:
        """``linearize(x, u, viscous, coulomb, bounds) -> (f, F, Minv)`` in CasADi scalars:
        f = [v, a, sigma] with ``a = aba_pi(q, v, u - viscous v - coulomb sign(v), standard(theta))``,
        F = df/dx and M^-1 = da/du, ``bounds`` = (alpha, theta_min, theta_max) as given
        (``dynamics``: the arm's :class:`~tarek.codegen.dynamics.Dynamics`).

        da/dx is not ABA's derivative: ``M(q) a + h(q, v) + F(v) = u`` holds along the dynamics, so
        ``da/dx = -M^-1 dr/dx`` with ``r(x) = rnea(q, v, a, standard(theta)) + F(v)`` at the fixed
        a (in theta's columns the regressor times d standard / d theta), M from CRBA and M^-1
        through its Cholesky factor, signed (finite, as ABA is, when a diverging theta_hat makes M
        indefinite; the same bits while M is positive definite)."""
        import casadi as ca

        n, p = self.n, self.p
        x, u = ca.SX.sym("x", 2 * n + p), ca.SX.sym("u", n)
        viscous, coulomb = ca.SX.sym("viscous", n), ca.SX.sym("coulomb", n)
        alpha, low, high = ca.SX.sym("alpha"), ca.SX.sym("theta_min", p), ca.SX.sym("theta_max", p)
        q, v, theta = x[:n], x[n : 2 * n], x[2 * n :]
        pi = standard(theta)
        a = dynamics.aba_pi(q, v, remove_friction(u, viscous, coulomb, v), pi)
        a_fixed = ca.SX.sym("a", n)  # r's acceleration, held while differentiating in x
        r = add_friction(dynamics.rnea_pi(q, v, a_fixed, pi), viscous, coulomb, v)
        dr = ca.substitute(ca.jacobian(r, x), a_fixed, a)
        Minv = _spd_inverse_function(n, signed=True)(dynamics.crba_pi(q, pi))
        sigma = self.symbolic_sigma({"alpha": alpha, "theta_min": low, "theta_max": high}, theta)
        f = ca.vertcat(v, a, sigma)
        F = ca.vertcat(
            ca.horzcat(ca.SX(n, n), ca.SX.eye(n), ca.SX(n, p)),
            -ca.mtimes(Minv, dr),
            ca.horzcat(ca.SX(p, 2 * n), ca.jacobian(sigma, theta)),
        )
        return ca.Function("linearize", [x, u, viscous, coulomb, alpha, low, high], [f, F, Minv])

    def symbolic_step(
        self, P: dict, state, z, u, dynamics, standard, viscous, coulomb
    ) -> tuple[Any, Any, Any, Any, Any]:
        """One filter step on CasADi expressions: ``(state_next, q_hat, v_hat, theta_hat, nis)``.

        ``state``: the flat vector of :attr:`state_size` (first value 0 before the first
        measurement: then the filter starts at [z, 0, theta_0], diag(P0), section 9.3.1);
        ``dynamics``: the model's generated :class:`~tarek.codegen.dynamics.Dynamics` (ABA, RNEA,
        CRBA with the inertial parameters ``pi = standard(theta)``). Otherwise the predict and
        update of the module docstring, with F and M^-1 of :meth:`linearization_function`.
        """
        import casadi as ca

        n, p, T = self.n, self.p, self.dt
        N = 2 * n + p
        slots = self.state_layout.slices
        started, x = state[slots["started"].start], state[slots["mean"]]
        Pm = ca.reshape(state[slots["covariance"]], N, N)
        unset = ca.DM.zeros(p)
        f, F, Minv = self.linearization_function(dynamics, standard)(
            x, u, viscous, coulomb, P["alpha"], P.get("theta_min", unset), P.get("theta_max", unset)
        )
        # predict: mean x + T f + T^2/2 F f, covariance Phi P Phi^T + G Q G^T T (see _transition)
        x_pred = x + T * f + (0.5 * T * T) * ca.mtimes(F, f)
        transition = _Transition(F, n, T, dense=self.symbol_type is ca.MX)
        Y = transition.dynamic_columns(Pm)  # P [A B]^T, N x 2n
        GQG = ca.mtimes(ca.mtimes(Minv, ca.diag(P["Q1"] * T)), Minv.T)
        P_xx = transition.dynamic_columns(Y.T) + ca.diagcat(ca.DM.zeros(n, n), GQG)  # [A B] P [A B]^T + ...
        P_xx = 0.5 * (P_xx + P_xx.T)  # then P_pred, and P + C + C^T below, are exactly symmetric
        P_tx, P_tt = transition.parameter_blocks(Y[2 * n :, :], Pm[2 * n :, 2 * n :])
        # P_pred written over a copy of P block by block, in P's column order (a blockcat of the
        # blocks is the transpose of a horzcat of transposes): [A B] P [A B]^T and the theta
        # rows into the first 2n columns, their transpose into the first 2n rows of the rest
        copy = type(Pm)
        first = copy(Y)
        first[: 2 * n, :] = P_xx
        P_pred = copy(Pm)
        if transition.D is None:  # P_tx = Y's theta rows, P_tt unchanged but for Q2 T on its diagonal
            theta_diagonal = [(2 * n + i) * (N + 1) for i in range(p)]
            P_pred[theta_diagonal] = P_pred[theta_diagonal] + P["Q2"] * T
        else:
            first[2 * n :, :] = P_tx
            P_pred[2 * n :, 2 * n :] = P_tt + ca.diag(P["Q2"] * T)
        P_pred[:, : 2 * n] = first
        P_pred[: 2 * n, 2 * n :] = P_tx.T
        # update with z = q + noise, H = [I 0 0]: H P^T a column slice, H P H^T a block; the Joseph
        # form P - K W^T - W K^T + K S K^T (W = P H^T) as P + C + C^T with C = K (K S / 2 - W)^T
        S = P_pred[:n, :n] + ca.diag(P["R"])
        S_inv = _spd_inverse_function(n)(S)
        W = P_pred[:, :n]
        K = ca.mtimes(W, S_inv)
        innovation = z - x_pred[:n]
        x_new = x_pred + ca.mtimes(K, innovation)
        C = ca.mtimes(K, (0.5 * ca.mtimes(K, S) - W).T)
        P_new = P_pred + (C + C.T)
        nis = ca.mtimes(ca.mtimes(innovation.T, S_inv), innovation)
        x0 = ca.vertcat(z, ca.DM.zeros(n), P["theta_0"])
        x_out = ca.if_else(started, x_new, x0)
        # P_new where started, else diag(P0): one pass over P_new and one over the diagonal
        P_out = ca.if_else(started, P_new, 0.0)
        diagonal = [i * (N + 1) for i in range(N)]
        P_out[diagonal] = P_out[diagonal] + ca.if_else(started, 0.0, P["P0"])
        nis_out = ca.if_else(started, nis, 0.0)
        state_next = ca.vertcat(1.0, x_out, ca.reshape(P_out, N * N, 1), nis_out)  # the order of state_layout
        return state_next, x_out[:n], x_out[n : 2 * n], x_out[2 * n :], nis_out


class _Transition:
    """The blocks of Phi = I + F T + (F T)^2 / 2 = [[A, B], [0, D]] applied to a matrix without
    forming Phi. F's rows are [0 I 0] (q), J = [F_q F_v F_theta] = da/dx (v) and [0 0 Sigma]
    (theta: the sigma-modification's diagonal slope, often structurally zero), so F X = [X_v;
    J X; Sigma X_theta] and [A B] X = [X_q + T X_v + T^2/2 J X; X_v + T J X + T^2/2 J F X] with
    J F X = F_q X_v + F_v J X + F_theta Sigma X_theta: one product with the n x N block J and
    n x n ones, instead of a dense 2n x N one; D = 1 + T Sigma + (T Sigma)^2 / 2 is diagonal.
    Applied from the right (X [A B]^T, the transpose) so that the long dimension of X is the
    inner loop of the generated products."""

    def __init__(self, F, n: int, T: float, dense: bool):
        import casadi as ca

        if F[2 * n :, : 2 * n].nnz() or F[:n, :].nnz() != n:
            raise ModelError("the EKF's transition needs F = [[0, I, 0], [J], [0, 0, Sigma]]")
        self.n, self.T = n, T
        J = ca.densify(F[n : 2 * n, :]) if dense else F[n : 2 * n, :]  # MX: dense products are plain loops
        self.J_T = J.T
        self.F_q_T, self.F_v_T, self.F_t_T = J[:, :n].T, J[:, n : 2 * n].T, J[:, 2 * n :].T
        self.sigma = F[2 * n :, 2 * n :]
        s = ca.diag(self.sigma)
        self.D = None if self.sigma.nnz() == 0 else 1 + T * s * (1 + 0.5 * T * s)

    def dynamic_columns(self, X):
        """X [A B]^T (c x 2n) for X of N columns."""
        import casadi as ca

        n, T = self.n, self.T
        X_q, X_v, X_t = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        XJ = ca.mtimes(X, self.J_T)
        XJF = ca.mtimes(X_v, self.F_q_T) + ca.mtimes(XJ, self.F_v_T)
        if self.D is not None:
            XJF = XJF + ca.mtimes(ca.mtimes(X_t, self.sigma), self.F_t_T)
        return ca.horzcat(X_q + T * X_v + (0.5 * T * T) * XJ, X_v + T * XJ + (0.5 * T * T) * XJF)

    def parameter_blocks(self, Y_t, P_tt):
        """(Phi P Phi^T)'s rows of theta, from Y_t = (P [A B]^T)'s rows of theta and P's theta
        block: D Y_t and D P_tt D (no product: theta's rows of Phi are D's diagonal), the latter as
        P_tt times the symmetric D D^T so that it stays exactly symmetric."""
        import casadi as ca

        if self.D is None:
            return Y_t, P_tt
        return ca.mtimes(ca.diag(self.D), Y_t), P_tt * ca.mtimes(self.D, self.D.T)


def _spd_inverse_function(n: int, signed: bool = False):
    """S^-1 of a symmetric n x n matrix through its Cholesky factor, as a CasADi scalar function.

    Plain (``signed=False``): not finite when S is not positive definite. ``signed=True``: the
    factorization S = L diag(s) L^T with s_j = sign of the j-th pivot and L_jj = sqrt(|pivot|), so
    the inverse stays finite for a symmetric indefinite S whose leading minors are non-zero (where
    ABA, a factorization of the same kind, is finite too): the EKF's M(theta_hat) when a diverging
    parameter estimate leaves the physical region. For a positive-definite S every s_j is 1.0 and
    multiplying by it is exact: the same bits as the plain factorization."""
    import casadi as ca

    S = ca.SX.sym("S", n, n)
    L = [[ca.SX(0)] * n for _ in range(n)]
    sign = [ca.SX(1)] * n  # plain: every sign the constant 1, which CasADi multiplies away
    for j in range(n):
        d = S[j, j] - sum((L[j][k] * L[j][k] * sign[k] for k in range(j)), ca.SX(0))
        if signed:
            sign[j] = ca.if_else(d > 0, 1.0, -1.0)
            d = ca.fabs(d)
        L[j][j] = ca.sqrt(d)
        pivot = L[j][j] * sign[j]
        for i in range(j + 1, n):
            dot = sum((L[i][k] * L[j][k] * sign[k] for k in range(j)), ca.SX(0))
            L[i][j] = (S[i, j] - dot) / pivot
    Linv = [[ca.SX(0)] * n for _ in range(n)]
    for j in range(n):
        Linv[j][j] = 1.0 / L[j][j]
        for i in range(j + 1, n):
            Linv[i][j] = -sum((L[i][k] * Linv[k][j] for k in range(j, i)), ca.SX(0)) / L[i][i]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(n):
            out[i, j] = sum((Linv[k][i] * Linv[k][j] * sign[k] for k in range(max(i, j), n)), ca.SX(0))
    return ca.Function("spd_inverse", [S], [out])
