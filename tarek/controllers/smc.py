"""Sliding mode control with boundary layer (Chen et al., section 4.2, eq. 4.55).

    e = q - q_ref,  s = Lambda e + e_dot,
    tau = M_hat (a_ref - Lambda e_dot) + N_hat - Q sat(s / n) - P s,

with M_hat (a_ref - Lambda e_dot) + N_hat evaluated in one call of the estimated
model's inverse dynamics. P and Q come from :func:`tarek.controllers.bounds.smc_gains`.
Inside the boundary layer the surface obeys approximately
``M s' = -(Q/n + P) s + (model error)``: a first-order filter whose rate
``(Q_i/n_i + P_i) (M^-1)_ii`` sets the control rate the sampled loop needs
(``rate * T`` well below 2; see ``required_rate_hz``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import config
from ..model import RobotModel
from .base import SLIDING_SURFACE, Controller, Design, Tunable
from .bounds import smc_gains, smc_required_rate

__all__ = ["SlidingModeController", "saturation"]


def saturation(x):
    """sat(x) = x clipped to [-1, 1], elementwise on a CasADi expression (NaN stays NaN)."""
    return ca.if_else(x >= 1.0, 1.0, ca.if_else(x <= -1.0, -1.0, x))


class SlidingModeController(Controller):
    """SMC with boundary layer on ``model``; per-joint ``lam`` (1/s), ``n`` (rad/s), ``P`` (N m s/rad), ``Q`` (N m)."""

    kind, spec = "smc", config.SMCSpec
    signals = (SLIDING_SURFACE,)
    sliding_surface = "s"
    tunables = (
        Tunable("lambda", "lam", "1/s", "sliding surface slope lambda"),
        Tunable("n", "n_layer", "rad/s", "boundary layer half-width n"),
        Tunable("P", "P", "N.m.s/rad", "proportional gain P (eq. 4.49)"),
        Tunable("Q", "Q", "N.m", "switching gain Q (eq. 4.51)"),
    )

    @classmethod
    def from_spec(cls, spec, design: Design) -> SlidingModeController:
        """P and Q computed from the bounds (:func:`~tarek.controllers.bounds.smc_gains`)."""
        lam, n_layer = design.per_joint("lambda", spec.lam), design.per_joint("n", spec.n)
        region = design.region(spec.bounds.velocity_margin)
        gains = smc_gains(
            design.model, design.uncertainty(spec.bounds), region, lam, n_layer, design.per_joint("k", spec.k)
        )
        rate = smc_required_rate(design.model, region, gains, n_layer)
        details = {"bounds": gains.as_dict(), "required_rate_hz": rate.tolist()}
        return cls(design.model, lam, n_layer, gains.P, gains.Q, design.dt, details)

    def __init__(self, model: RobotModel, lam, n_layer, P, Q, dt: float, details: dict | None = None):
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.lam, self.n_layer, self.P, self.Q = (
            np.broadcast_to(np.asarray(x, float), (self.n,)).copy() for x in (lam, n_layer, P, Q)
        )
        self._details = details or {}

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics):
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
