"""Independent-joint PD with gravity compensation (Takegaki and Arimoto 1981; the industrial
baseline): each joint a PD on its own error, plus the controller model's gravity and friction,

    e = q_ref - q,
    tau = Kp e + Kd e_dot + g_hat(q) + F_hat(v),

with Kp (N m/rad) and Kd (N m s/rad) per joint: no inertia, no Coriolis, no feed-forward
acceleration. g_hat(q) is the controller model's inverse dynamics at rest, ID(q, 0, 0) (its
friction is zero there: sign(0) = 0), and F_hat(v) its friction, ``(ID(q, v, 0) - ID(q, -v, 0)) / 2``
(the Coriolis and centrifugal torques are even in v and cancel, the friction is odd and stays).

At a constant set point the closed loop comes to rest where ``Kp e = g(q) - g_hat(q)``: with exact
gravity the error is zero, with a gravity error it is that error divided by Kp (to first order).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import model_validator

from tarek.control.base import Controller, Design, TorqueLimit, Tunable, torque_limit_field
from tarek.control.tuning import AUTO_MARGIN, AutoGainsSpec, tune_pd_gravity
from tarek.dynamics.model import RobotModel
from tarek.spec import PerJoint, config_unit, spec_field

__all__ = ["PDGravity"]


#: the gains (their units and meaning shared by the config spec and the FMU's parameters)
KP = Tunable("kp", "kp", "N.m/rad", "proportional gain (stiffness)", minimum=0.0)
KD = Tunable("kd", "kd", "N.m.s/rad", "derivative gain (damping)", minimum=0.0)


class PDGravitySpec(AutoGainsSpec):
    """Independent-joint PD with gravity compensation: tau = Kp e + Kd e_dot + g_hat(q) + F_hat(v)."""

    type: Literal["pd_gravity"]
    kp: PerJoint | None = spec_field(
        None, config_unit(KP.unit), "proportional gain per joint (a joint stiffness); required unless gains: auto"
    )
    kd: PerJoint | None = spec_field(
        None, config_unit(KD.unit), "derivative gain per joint (a joint damping); required unless gains: auto"
    )
    torque_limit_nm: TorqueLimit = torque_limit_field()

    @model_validator(mode="after")
    def _gains_positive(self):
        self._gain_keys(("kp", "kd"))
        for name in ("kp", "kd"):
            if any(g < 0 for g in getattr(self, name) or []):
                raise ValueError(f"{name} must be >= 0")
        return self


class PDGravity(Controller):
    """PD with gravity compensation on ``model`` with per-joint gains (N m/rad, N m s/rad)."""

    kind, spec = "pd_gravity", PDGravitySpec
    tunables = (KP, KD)

    @classmethod
    def from_spec(cls, spec, design: Design) -> PDGravity:
        if spec.gains == "auto":
            region = design.region(AUTO_MARGIN)
            rate = 1.0 / design.dt
            tuned = tune_pd_gravity(design.model, region, rate, design.position_noise, design.velocity_noise)
            return cls(design.model, tuned.gains["kp"], tuned.gains["kd"], dt=design.dt)
        return cls(design.model, design.per_joint("kp", spec.kp), design.per_joint("kd", spec.kd), dt=design.dt)

    def __init__(self, model: RobotModel, kp, kd, dt: float):
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.kp, self.kd = (np.broadcast_to(np.asarray(g, float), (self.n,)).copy() for g in (kp, kd))

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        zero = 0 * v
        gravity = inverse_dynamics(q, zero, zero)
        friction = 0.5 * (inverse_dynamics(q, v, zero) - inverse_dynamics(q, -v, zero))
        return p["kp"] * (q_ref - q) + p["kd"] * (v_ref - v) + gravity + friction, x, {}

    def describe(self) -> dict:
        return {"kp": self.kp.tolist(), "kd": self.kd.tolist()}
