"""PID computed-torque control (chapter III, eqs. 3.19-3.21).

    e = q_ref - q,   eps_dot = e,
    tau = M_hat(q) (a_ref + Kd e_dot + Kp e + Ki eps) + N_hat(q, v),

with M_hat, N_hat from the controller's own (estimated) model, evaluated in one
call of its inverse dynamics (RNEA plus the model's friction). The integral is
accumulated by the backward rectangle rule: at each sample ``eps += e dt`` before
the torque is computed. With exact model and no disturbance the error obeys
``e''' + Kd e'' + Kp e' + Ki e = 0`` (eq. 3.22), stable when Kd, Kp, Ki > 0 and
Ki < Kd Kp (eq. 3.30).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import model_validator

from tarek.control.base import Controller, Design, Tunable
from tarek.control.tuning import AUTO_MARGIN, AutoGainsSpec, tune_pid
from tarek.dynamics.model import RobotModel
from tarek.spec import PerJoint, config_unit, spec_field

__all__ = ["PIDComputedTorque"]


#: the gains (their units and meaning shared by the config spec and the FMU's parameters)
KP = Tunable("kp", "kp", "1/s2", "proportional gain", minimum=0.0)
KD = Tunable("kd", "kd", "1/s", "derivative gain", minimum=0.0)
KI = Tunable("ki", "ki", "1/s3", "integral gain", minimum=0.0)


class PIDSpec(AutoGainsSpec):
    """PID computed torque, eq. (3.21)."""

    type: Literal["pid"]
    kp: PerJoint | None = spec_field(
        None, config_unit(KP.unit), "proportional gain (Table 7.2 k_p); required unless gains: auto"
    )
    kd: PerJoint | None = spec_field(
        None, config_unit(KD.unit), "derivative gain (Table 7.2 k_d, k_v of eq. 3.21); required unless gains: auto"
    )
    ki: PerJoint = spec_field(0.0, config_unit(KI.unit), "integral gain (Table 7.2 k_i)")
    torque_limit_nm: PerJoint | None = spec_field(None, "N m", "symmetric torque saturation; null: none")

    @model_validator(mode="after")
    def _limits_positive(self):
        if self.torque_limit_nm is not None and any(t <= 0 for t in self.torque_limit_nm):
            raise ValueError("torque_limit_nm must be > 0")
        return self

    @model_validator(mode="after")
    def _gains_positive(self):
        self._gain_keys(("kp", "kd", "ki"))
        for name in ("kp", "kd", "ki"):
            values = getattr(self, name) or []
            if any(g < 0 for g in values):
                raise ValueError(f"{name} must be >= 0")
        return self


class PIDComputedTorque(Controller):
    """PID computed torque on ``model`` with per-joint gains (1/s^2, 1/s, 1/s^3)."""

    kind, spec = "pid", PIDSpec
    tunables = (
        KP,
        KD,
        KI,
    )

    @classmethod
    def from_spec(cls, spec, design: Design) -> PIDComputedTorque:
        if spec.gains == "auto":
            region = design.region(AUTO_MARGIN)
            tuned = tune_pid(design.model, region, 1.0 / design.dt, design.position_noise, design.velocity_noise)
            return cls(design.model, dt=design.dt, **tuned.gains)
        gains = {k: design.per_joint(k, getattr(spec, k)) for k in ("kp", "kd", "ki")}
        return cls(design.model, dt=design.dt, **gains)

    def __init__(self, model: RobotModel, kp, kd, ki, dt: float):
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.kp, self.kd, self.ki = (np.broadcast_to(np.asarray(g, float), (self.n,)).copy() for g in (kp, kd, ki))

    @property
    def state_size(self) -> int:
        """The running state: the error integral eps (rad s)."""
        return self.n

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        e = q_ref - q
        integral = x + e * self.dt
        u = a_ref + p["kd"] * (v_ref - v) + p["kp"] * e + p["ki"] * integral
        return inverse_dynamics(q, v, u), integral, {}

    def describe(self) -> dict:
        return {"kp": self.kp.tolist(), "kd": self.kd.tolist(), "ki": self.ki.tolist()}
