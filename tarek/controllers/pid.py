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

import numpy as np

from .. import config
from ..model import RobotModel
from .base import Controller, Design, Tunable

__all__ = ["PIDComputedTorque"]


class PIDComputedTorque(Controller):
    """PID computed torque on ``model`` with per-joint gains (1/s^2, 1/s, 1/s^3)."""

    kind, spec = "pid", config.PIDSpec
    tunables = (
        Tunable("kp", "kp", "1/s2", "proportional gain"),
        Tunable("kd", "kd", "1/s", "derivative gain"),
        Tunable("ki", "ki", "1/s3", "integral gain"),
    )

    @classmethod
    def from_spec(cls, spec, design: Design) -> PIDComputedTorque:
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

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics):
        e = q_ref - q
        integral = x + e * self.dt
        u = a_ref + p["kd"] * (v_ref - v) + p["kp"] * e + p["ki"] * integral
        return inverse_dynamics(q, v, u), integral, {}

    def describe(self) -> dict:
        return {"kp": self.kp.tolist(), "kd": self.kd.tolist(), "ki": self.ki.tolist()}
