"""The pipeline: everything between a measurement and a torque, in one fixed step order.

``Pipeline.step`` is the unit the simulator runs and the FMU exports:

    measure (given) -> estimate -> reference -> control -> saturate

and the caller holds the torque (zero-order hold) while it advances the plant.
Without an estimator the controller sees the measured positions and velocities.
The running state (controller integrators, later the estimator's mean and
covariance) is one object, :class:`PipelineState`, that can be copied and restored.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from .controllers.base import Controller
from .errors import ModelError
from .trajectories import JointTrajectory

__all__ = ["Pipeline", "PipelineState"]


@dataclass
class PipelineState:
    controller: Any


class Pipeline:
    """Controller (and, when given, estimator) with torque saturation.

    Parameters
    ----------
    controller: the control law.
    trajectory: the desired motion, used when ``step`` is not given a reference.
    torque_limit: symmetric limits per joint (N m) or ``None``.
    """

    def __init__(self, controller: Controller, trajectory: JointTrajectory, torque_limit=None):
        if trajectory.n != controller.n:
            raise ModelError(f"trajectory has {trajectory.n} joints, controller {controller.n}")
        self.controller = controller
        self.trajectory = trajectory
        self.n = controller.n
        self.dt = controller.dt
        self.torque_limit = None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (self.n,)).copy()
        self.state = PipelineState(controller.initial_state())

    @property
    def signal_names(self) -> tuple[str, ...]:
        return self.controller.signal_names

    @property
    def signals(self) -> dict[str, np.ndarray]:
        return getattr(self.controller, "signals", {})

    def reset(self) -> None:
        self.state = PipelineState(self.controller.initial_state())

    def get_state(self) -> PipelineState:
        """A deep copy of the running state."""
        return copy.deepcopy(self.state)

    def set_state(self, state: PipelineState) -> None:
        """Restore a state from :meth:`get_state` (copied, so it can be restored again)."""
        self.state = copy.deepcopy(state)

    def step(self, t: float, q_meas: np.ndarray, v_meas: np.ndarray, reference=None) -> np.ndarray:
        """One control sample at time ``t`` (s): the torque to hold until the next sample.

        ``reference`` is ``(q_ref, v_ref, a_ref)``; when ``None`` the pipeline's own
        trajectory is evaluated at ``t``.
        """
        q, v = q_meas, v_meas  # estimate: identity until an estimator is configured
        q_ref, v_ref, a_ref = self.trajectory(t) if reference is None else reference
        tau = self.controller.torque(self.state.controller, q, v, q_ref, v_ref, a_ref)
        return tau if self.torque_limit is None else np.clip(tau, -self.torque_limit, self.torque_limit)
