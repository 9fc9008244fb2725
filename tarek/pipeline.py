"""The pipeline: everything between a measurement and a torque, in one fixed step order.

``Pipeline.step`` is the unit the simulator runs and the FMU exports:

    measure (given) -> estimate -> reference -> control -> saturate

and the caller holds the torque (zero-order hold) while it advances the plant.
Without an estimator the controller sees the measured positions and velocities; with
one it sees the estimates, and its model is set from the estimated parameters at
every step. The running state (controller integrators, the estimator's mean and
covariance, the held torque) is one object, :class:`PipelineState`, that can be
copied and restored.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from .controllers.base import Controller
from .errors import ModelError
from .trajectories import JointTrajectory

__all__ = ["Pipeline", "PipelineState", "ESTIMATOR_SIGNALS"]

#: Extra signals of a pipeline with an estimator (theta_hat has p values, nis one).
ESTIMATOR_SIGNALS = ("q_hat", "v_hat", "theta_hat", "nis")


@dataclass
class PipelineState:
    """The whole running state: controller state, estimator state (EKF mean and covariance,
    ``None`` before the first measurement) and the torque held since the last step."""

    controller: Any
    estimator: Any = None
    last_tau: np.ndarray | None = None


class Pipeline:
    """Controller (and, when given, estimator) with torque saturation.

    Parameters
    ----------
    controller: the control law.
    trajectory: the desired motion, used when ``step`` is not given a reference.
    torque_limit: symmetric limits per joint (N m) or ``None``.
    estimator: an :class:`~tarek.estimation.ExtendedKalmanFilter`; the controller then sees its
        estimates q_hat, v_hat, and its model is rebuilt from theta_hat at every step (TAREK,
        eq. 9.14 and Figure 9.1). The measured velocity is not used.
    """

    def __init__(self, controller: Controller, trajectory: JointTrajectory, torque_limit=None, estimator=None):
        if trajectory.n != controller.n:
            raise ModelError(f"trajectory has {trajectory.n} joints, controller {controller.n}")
        self.controller = controller
        self.trajectory = trajectory
        self.n = controller.n
        self.dt = controller.dt
        self.torque_limit = None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (self.n,)).copy()
        self.estimator = estimator
        if estimator is not None:
            if estimator.dt != self.dt:
                raise ModelError(f"estimator period {estimator.dt} s differs from the control period {self.dt} s")
            estimator.warm_up()  # compile/load its kernels here, not in the first step (an FMU's first doStep)
        # the controller's own dict of its signals (filled by its torque()), or a new one
        self.signals: dict[str, np.ndarray] = controller.signals if controller.signal_names else {}
        self.reset()

    @property
    def signal_names(self) -> tuple[str, ...]:
        names = self.controller.signal_names
        return names + ESTIMATOR_SIGNALS if self.estimator is not None else names

    # ------------------------------------------------------------------ compiled form
    @property
    def signal_widths(self) -> dict[str, int]:
        """Values per recorded signal (n per joint signal; theta_hat p, nis 1)."""
        widths = {name: self.n for name in self.signal_names}
        if self.estimator is not None:
            widths.update(theta_hat=self.estimator.p, nis=1)
        return widths

    @property
    def state_size(self) -> int:
        """The flat running state of :meth:`symbolic_function`: the estimator's (with an estimator:
        its state and the held torque) then the controller's."""
        extra = 0 if self.estimator is None else self.estimator.state_size + self.n
        return extra + self.controller.state_size

    def initial_state_vector(self) -> np.ndarray:
        extra = 0 if self.estimator is None else self.estimator.state_size + self.n
        return np.concatenate([np.zeros(extra), self.controller.initial_state_vector()])

    def parameter_layout(self):
        """The runtime parameters of :meth:`symbolic_function`: the controller's gains, the
        estimator's noise, prior and bounds, the controller model's inertial parameters
        ``pi_hat`` (10 per body; with an estimator they follow from theta_hat instead) and
        friction, the trajectory's numbers and the torque limit."""
        from .codegen.parameters import ParameterLayout

        model = self.controller.model
        values = dict(self.controller.parameters())
        if self.estimator is None:
            values["pi_hat"] = model.standard_parameters()
        else:
            values.update(self.estimator.parameters())
        values.update(viscous_hat=model.viscous, coulomb_hat=model.coulomb, trajectory=self.trajectory.parameters())
        if self.torque_limit is not None:
            values["torque_limit"] = self.torque_limit
        return ParameterLayout(values)

    def symbolic_function(self, layout):
        """``control(t, q_meas, v_meas, x, p) -> (tau, x_next, record)`` as a CasADi Function:
        estimate, reference, control law and saturation of one step (the order of :meth:`step`);
        ``record`` is q_ref, v_ref, tau and the signals (``signal_names`` order)."""
        import casadi as ca

        from .codegen.dynamics import Dynamics

        n, c, ekf = self.n, self.controller, self.estimator
        dyn = Dynamics.of(c.model)
        sym = c.symbol_type if ekf is None or ekf.symbol_type is ca.SX else ca.MX
        t, q_meas, v_meas = sym.sym("t"), sym.sym("q_meas", n), sym.sym("v_meas", n)
        x, p = sym.sym("x", self.state_size), sym.sym("p", layout.size)
        P = layout.symbols(p)
        q_ref, v_ref, a_ref = self.trajectory.symbolic(t, P["trajectory"])
        viscous, coulomb = P["viscous_hat"], P["coulomb_hat"]
        signals: dict = {}
        if ekf is None:
            q, v, pi, x_c, head = q_meas, v_meas, P["pi_hat"], x, []
        else:
            E = ekf.state_size
            x_e, q, v, theta, nis = ekf.symbolic_step(P, x[:E], q_meas, x[E : E + n], dyn.aba_pi,
                                                      ekf.param.symbolic_standard, viscous, coulomb)
            pi, x_c = ekf.param.symbolic_standard(theta), x[E + n :]
            signals.update(q_hat=q, v_hat=v, theta_hat=theta, nis=nis)

        def inverse_dynamics(q, v, a):
            return dyn.rnea_pi(q, v, a, pi) + viscous * v + coulomb * ca.sign(v)

        tau, x_c_next, law_signals = c.symbolic(P, x_c, q, v, q_ref, v_ref, a_ref, inverse_dynamics)
        signals.update(law_signals)
        if self.torque_limit is not None:  # np.clip: NaN stays NaN
            limit = P["torque_limit"]
            tau = ca.if_else(tau > limit, limit, ca.if_else(tau < -limit, -limit, tau))
        x_next = x_c_next if ekf is None else ca.vertcat(x_e, tau, x_c_next)
        record = ca.vertcat(q_ref, v_ref, tau, *(signals[name] for name in self.signal_names))
        return ca.Function("control", [t, q_meas, v_meas, x, p], [tau, x_next, record],
                           ["t", "q_meas", "v_meas", "x", "p"], ["tau", "x_next", "record"])

    def reset(self) -> None:
        self.state = PipelineState(self.controller.initial_state(), None, np.zeros(self.n))
        if self.estimator is not None:
            self._set_parameters(self.estimator.theta0)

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
        state = self.state
        if self.estimator is None:
            q, v = q_meas, v_meas
        else:
            q, v = self._estimate(state, q_meas)
        q_ref, v_ref, a_ref = self.trajectory(t) if reference is None else reference
        tau = self.controller.torque(state.controller, q, v, q_ref, v_ref, a_ref)
        if self.torque_limit is not None:
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        state.last_tau = tau
        return tau

    def _set_parameters(self, theta: np.ndarray) -> None:
        """The controller's model takes theta; when it is the estimator's own model (as an
        experiment builds it), the estimator's next prediction then needs no update of its own."""
        ekf = self.estimator
        if self.controller.model is ekf.model:
            ekf.set_parameters(theta)
        else:
            ekf.param.apply(self.controller.model, theta)

    def _estimate(self, state: PipelineState, z: np.ndarray):
        ekf = self.estimator
        if state.estimator is None:
            state.estimator = ekf.initial_state(z)
        else:
            ekf.step(state.estimator, z, state.last_tau)
        x = state.estimator.x
        n = self.n
        q, v, theta = x[:n], x[n : 2 * n], x[2 * n :]
        self._set_parameters(theta)
        signals = self.signals
        signals["q_hat"], signals["v_hat"], signals["theta_hat"] = q, v, theta
        signals["nis"] = np.array([state.estimator.nis])
        return q, v
