"""PID computed-torque control (chapter III, eqs. 3.19-3.21).

    e = q_ref - q,   eps_dot = e,
    tau = M_hat(q) (a_ref + Kd e_dot + Kp e + Ki eps) + N_hat(q, v),

with M_hat, N_hat from the controller's own (estimated) model, evaluated in one
call of its inverse dynamics (RNEA plus the model's friction). The integral is
accumulated by the backward rectangle rule: at each sample ``eps += e dt`` before
the torque is computed. With exact model and no disturbance the error obeys
``e''' + Kd e'' + Kp e' + Ki e = 0`` (eq. 3.22), stable when Kd, Kp, Ki > 0 and
Ki < Kd Kp (eq. 3.30).

Anti-windup by clamping (conditional integration), when the torque meets a limit L (the
controller's ``torque_limit_nm``, else the plant's): the step's torque is computed with the
candidate integral ``eps + e dt`` as above, and the integral keeps its old value instead when
that torque is beyond the limit in the direction the error pushes it,

    eps_next = eps            if (tau_i > L_i and e_i > 0) or (tau_i < -L_i and e_i < 0),
    eps_next = eps + e dt     otherwise,

so it does not grow while the actuator cannot follow (per joint: M_hat's diagonal is positive, so
a joint's integral raises its own torque). ``anti_windup: none`` integrates always (the law above
without the condition); without a limit the two are the same law. L is the runtime parameter
``windup_limit`` of the generated code, set from the config with the pipeline's ``torque_limit``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import model_validator

from tarek.control.base import Controller, Design, TorqueLimit, Tunable, torque_limit_field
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
    torque_limit_nm: TorqueLimit = torque_limit_field()
    anti_windup: Literal["clamping", "none"] = spec_field(
        "clamping",
        "",
        "with a torque limit (the controller's or the plant's): clamping stops integrating while the torque "
        "is beyond the limit in the error's direction; none: integrate always",
    )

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
        windup = design.saturation if spec.anti_windup == "clamping" else None
        if spec.gains == "auto":
            region = design.region(AUTO_MARGIN)
            tuned = tune_pid(design.model, region, 1.0 / design.dt, design.position_noise, design.velocity_noise)
            return cls(design.model, dt=design.dt, windup_limit=windup, **tuned.gains)
        gains = {k: design.per_joint(k, getattr(spec, k)) for k in ("kp", "kd", "ki")}
        return cls(design.model, dt=design.dt, windup_limit=windup, **gains)

    def __init__(self, model: RobotModel, kp, kd, ki, dt: float, windup_limit=None):
        """``windup_limit``: the torque limit (N m per joint) of the clamping anti-windup, ``None``
        for none (the integral always integrates)."""
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.kp, self.kd, self.ki = (np.broadcast_to(np.asarray(g, float), (self.n,)).copy() for g in (kp, kd, ki))
        self.windup_limit = (
            None if windup_limit is None else np.broadcast_to(np.asarray(windup_limit, float), (self.n,)).copy()
        )

    def parameters(self) -> dict[str, np.ndarray]:
        """The gains and, with anti-windup, its limit ``windup_limit`` (N m)."""
        values = super().parameters()
        if self.windup_limit is not None:
            values["windup_limit"] = self.windup_limit
        return values

    @property
    def state_size(self) -> int:
        """The running state: the error integral eps (rad s)."""
        return self.n

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        e = q_ref - q
        integral = x + e * self.dt
        u = a_ref + p["kd"] * (v_ref - v) + p["kp"] * e + p["ki"] * integral
        tau = inverse_dynamics(q, v, u)
        if self.windup_limit is not None:  # clamping: NaN compares false and integrates (stays NaN)
            import casadi as ca

            limit = p["windup_limit"]
            pushed_on = ca.logic_or(ca.logic_and(tau > limit, e > 0), ca.logic_and(tau < -limit, e < 0))
            integral = ca.if_else(pushed_on, x, integral)
        return tau, integral, {}

    def describe(self) -> dict:
        out = {"kp": self.kp.tolist(), "kd": self.kd.tolist(), "ki": self.ki.tolist()}
        if self.windup_limit is not None:
            out["anti_windup"] = {"method": "clamping", "limit_nm": self.windup_limit.tolist()}
        return out
