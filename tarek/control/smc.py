"""Sliding mode control with boundary layer (Chen et al., section 4.2, eq. 4.55).

    e = q - q_ref,  s = Lambda e + e_dot,
    tau = M_hat (a_ref - Lambda e_dot) + N_hat - Q sat(s / n) - P s,

with M_hat (a_ref - Lambda e_dot) + N_hat evaluated in one call of the estimated
model's inverse dynamics. P and Q come from :func:`tarek.control.bounds.smc_gains`.
Inside the boundary layer the surface obeys approximately
``M s' = -(Q/n + P) s + (model error)``: a first-order filter whose rate
``(Q_i/n_i + P_i) (M^-1)_ii`` sets the control rate the sampled loop needs
(``rate * T`` well below 2; see ``required_rate_hz``).
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import ConfigDict, Field, model_validator

from tarek.control.base import SLIDING_SURFACE, Controller, Design, TorqueLimit, Tunable, torque_limit_field
from tarek.control.bounds import BoundsSpec, Region, Uncertainty, smc_gains, smc_required_rate, stored_gains
from tarek.control.tuning import AutoGainsSpec, auto_sliding
from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError
from tarek.spec import PerJoint, config_unit, spec_field

__all__ = ["SlidingModeController", "saturation"]


def saturation(x) -> Any:
    """sat(x) = x clipped to [-1, 1], elementwise on a CasADi expression (NaN stays NaN)."""
    return ca.if_else(x >= 1.0, 1.0, ca.if_else(x <= -1.0, -1.0, x))


#: the surface and its layer (units and meaning shared by the config spec and the FMU's parameters)
LAMBDA = Tunable("lambda", "lam", "1/s", "sliding surface slope lambda", minimum=0.0, positive=True)
LAYER = Tunable("n", "n_layer", "rad/s", "boundary layer half-width n", minimum=0.0, positive=True)


class SlidingSpec(AutoGainsSpec):
    """What the sliding laws (SMC, SMFC) share: the surface, its layer, the bounds and the limit."""

    model_config = ConfigDict(extra="forbid", validate_default=True, populate_by_name=True, allow_inf_nan=False)

    lam: PerJoint | None = Field(
        None,
        alias="lambda",
        description="slope of the sliding surface s = lambda e + e_dot (Table 7.3); required unless gains: auto",
        json_schema_extra={"unit": config_unit(LAMBDA.unit)},
    )
    n: PerJoint | None = spec_field(
        None, config_unit(LAYER.unit), "boundary layer half-width of s (Table 7.3); required unless gains: auto"
    )
    bounds: BoundsSpec = spec_field(BoundsSpec(), "", "the uncertainty the gains are computed for")
    torque_limit_nm: TorqueLimit = torque_limit_field()

    @model_validator(mode="after")
    def _positive(self):
        self._gain_keys(("lam", "n"))
        if any(x <= 0 for x in self.lam or []) or any(x <= 0 for x in self.n or []):
            raise ValueError("lambda and n must be > 0")
        return self


class SMCSpec(SlidingSpec):
    """Sliding mode control with boundary layer, eq. (4.55); P and Q computed from the bounds."""

    type: Literal["smc"]
    k: PerJoint = spec_field(
        ..., "N m s/rad", "attractiveness k of the sliding surfaces (Table 7.3), enters P (eq. 4.49)"
    )


class SlidingModeController(Controller):
    """SMC with boundary layer on ``model``; per-joint ``lam`` (1/s), ``n`` (rad/s), ``P`` (N m s/rad), ``Q`` (N m)."""

    kind, spec = "smc", SMCSpec
    signals = (SLIDING_SURFACE,)
    sliding_surface = "s"
    tunables = (
        LAMBDA,
        LAYER,
        Tunable("P", "P", "N.m.s/rad", "proportional gain P (eq. 4.49)", minimum=0.0),
        Tunable("Q", "Q", "N.m", "switching gain Q (eq. 4.51)", minimum=0.0),
    )

    @classmethod
    def from_spec(cls, spec, design: Design) -> SlidingModeController:
        """P and Q computed from the bounds (:func:`~tarek.control.bounds.smc_gains`); lambda and n
        given, or (``gains: auto``) the tuning rules' (:func:`~tarek.control.tuning.auto_sliding`)."""
        uncertainty, region = design.uncertainty(spec.bounds), design.region(spec.bounds.velocity_margin)
        k = design.per_joint("k", spec.k)

        def at(lam, n_layer, k=k):
            return cls.designed(design.model, lam, n_layer, dt=design.dt, uncertainty=uncertainty, region=region, k=k)

        if spec.gains == "auto":
            lam, n_layer, extra = auto_sliding(at, design)
            return at(lam, n_layer, extra.get("k", k))
        return at(design.per_joint("lambda", spec.lam), design.per_joint("n", spec.n))

    @classmethod
    def designed(
        cls,
        model: RobotModel,
        lam,
        n_layer,
        *,
        dt: float,
        uncertainty: Uncertainty | None = None,
        region: Region | None = None,
        k=1.0,
        gains: tuple | None = None,
    ) -> SlidingModeController:
        """The SMC on ``model`` with slope ``lam`` (1/s) and layers ``n_layer`` (rad/s), sampled every
        ``dt`` s: ``gains = (P, Q)`` given (N m s/rad, N m), or computed for ``uncertainty`` over the
        operating ``region`` with reaching margin ``k`` (N m s/rad) (:func:`~tarek.control.bounds.smc_gains`),
        with the control rate they need (``required_rate_hz``), as
        :meth:`SlidingModeFuzzyController.designed <tarek.control.smfc.SlidingModeFuzzyController.designed>`."""
        lam = np.broadcast_to(np.asarray(lam, float), (model.n,)).copy()
        n_layer = np.broadcast_to(np.asarray(n_layer, float), (model.n,)).copy()
        if gains is not None:
            P, Q = gains
            return cls(model, lam, n_layer, P, Q, dt, {"gains": "given"})
        if uncertainty is None or region is None:
            raise ModelError("give the gains (P, Q), or the uncertainty and region to compute them")
        k = np.broadcast_to(np.asarray(k, float), (model.n,)).copy()
        computed = stored_gains(smc_gains, model, uncertainty, region, lam, n_layer, k)
        rate = smc_required_rate(model, region, computed, n_layer)
        details = {"gains": "computed", "bounds": computed.as_dict(), "required_rate_hz": rate.tolist()}
        return cls(model, lam, n_layer, computed.P, computed.Q, dt, details)

    def __init__(self, model: RobotModel, lam, n_layer, P, Q, dt: float, details: dict | None = None):
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.lam, self.n_layer, self.P, self.Q = (
            np.broadcast_to(np.asarray(x, float), (self.n,)).copy() for x in (lam, n_layer, P, Q)
        )
        self._details = details or {}

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        lam = p["lambda"]
        de = v - v_ref
        s = lam * (q - q_ref) + de
        switching = p["Q"] * saturation(s / p["n"]) + p["P"] * s
        return inverse_dynamics(q, v, a_ref - lam * de) - switching, x, {"s": s}

    def describe(self) -> dict:
        return {
            "lambda": self.lam.tolist(),
            "n": self.n_layer.tolist(),
            "P": self.P.tolist(),
            "Q": self.Q.tolist(),
            **self._details,
        }
