"""The pipeline: everything between a measurement and a torque, in one fixed step order.

    measure (given) -> estimate -> reference -> control -> saturate

and the caller holds the torque (zero-order hold) while it advances the plant. Without an
estimator the controller sees the measured positions and velocities; with one it sees the
estimates, and its model's inertias follow the estimated parameters (TAREK, eq. 9.14 and
Figure 9.1). The step is written once, as CasADi expressions (:attr:`Pipeline.control_function`,
assembled from the blocks' own symbolic laws), and runs as generated code: the whole closed
loop of :func:`tarek.simulate.simulate` in one call, or one :meth:`Pipeline.step` per call for a
caller that steps it from Python (the FMU). The running state (controller integrators, the
filter's mean and covariance, the held torque) is one flat vector, :attr:`Pipeline.state`, that
can be copied and restored; the numbers a user may tune are :attr:`Pipeline.parameters`.
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers.base import Controller
from .errors import ModelError
from .trajectories import JointTrajectory

if TYPE_CHECKING:
    import casadi as ca

    from .codegen.loop import PipelineStep
    from .codegen.parameters import ParameterLayout
    from .estimation import Estimator

__all__ = ["Pipeline", "ESTIMATOR_SIGNALS"]

#: Extra signals of a pipeline with an estimator (theta_hat has p values, nis one).
ESTIMATOR_SIGNALS = ("q_hat", "v_hat", "theta_hat", "nis")


class Pipeline:
    """Controller (and, when given, estimator) with torque saturation.

    Parameters
    ----------
    controller: the control law.
    trajectory: the desired motion, used when ``step`` is not given a reference.
    torque_limit: symmetric limits per joint (N m) or ``None``.
    estimator: an :class:`~tarek.estimation.ExtendedKalmanFilter`; the controller then sees its
        estimates q_hat, v_hat and a model with the estimated inertial parameters. The measured
        velocity is not used.
    backend: ``compiled`` (generated C) or ``vm`` (CasADi's virtual machine) for :meth:`step`.
    """

    def __init__(
        self,
        controller: Controller,
        trajectory: JointTrajectory,
        torque_limit=None,
        estimator: Estimator | None = None,
        backend: str = "compiled",
    ):
        if trajectory.n != controller.n:
            raise ModelError(f"trajectory has {trajectory.n} joints, controller {controller.n}")
        self.controller = controller
        self.trajectory = trajectory
        self.n = controller.n
        self.dt = controller.dt
        self.torque_limit = (
            None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (self.n,)).copy()
        )
        self.estimator = estimator
        if estimator is not None and estimator.dt != self.dt:
            raise ModelError(f"estimator period {estimator.dt} s differs from the control period {self.dt} s")
        self.backend = backend
        self.parameters = self.parameter_layout()
        self.signals: dict[str, np.ndarray] = {}
        self._step: PipelineStep | None = None
        self.reset()

    # ------------------------------------------------------------------ layout
    @property
    def signal_names(self) -> tuple[str, ...]:
        names = self.controller.signal_names
        return names + ESTIMATOR_SIGNALS if self.estimator is not None else names

    @property
    def signal_slices(self) -> dict[str, slice]:
        """Where each signal lies in the record of :attr:`control_function` (after q_ref, v_ref
        and tau): n values per joint signal, theta_hat p, nis 1."""
        widths = {name: self.n for name in self.signal_names}
        if self.estimator is not None:
            widths.update(theta_hat=self.estimator.p, nis=1)
        slices, k = {}, 3 * self.n
        for name, width in widths.items():
            slices[name] = slice(k, k + width)
            k += width
        return slices

    @property
    def state_size(self) -> int:
        """The flat running state: the estimator's (with an estimator: its state and the held
        torque) then the controller's."""
        extra = 0 if self.estimator is None else self.estimator.state_size + self.n
        return extra + self.controller.state_size

    def initial_state_vector(self) -> np.ndarray:
        """Zeros for the estimator's part (it starts at the first measurement), then the controller's."""
        controller = self.controller.initial_state_vector()
        return np.concatenate([np.zeros(self.state_size - controller.size), controller])

    def parameter_layout(self) -> ParameterLayout:
        """The runtime parameters of :attr:`control_function`, from the blocks' current values:
        the controller's tunables, the estimator's noise, prior and bounds, the controller
        model's inertial parameters ``pi_hat`` (10 per body; with an estimator they follow from
        theta_hat instead) and friction, the trajectory's numbers and the torque limit."""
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

    def set_parameter(self, name: str, values) -> None:
        """Change one runtime parameter (a gain, the filter's noise, ...) for the next steps and runs."""
        self.parameters.set(name, values)

    # ------------------------------------------------------------------ the law
    @cached_property
    def control_function(self) -> ca.Function:
        """``control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record)`` as a CasADi
        Function: estimate, reference, control law and saturation of one step. ``reference`` =
        (use, q_ref, v_ref, a_ref): ``use`` nonzero takes it instead of the trajectory at t;
        ``record`` is q_ref, v_ref, tau and the signals (``signal_names`` order)."""
        import casadi as ca

        from .codegen.dynamics import Dynamics

        n, c, ekf, layout = self.n, self.controller, self.estimator, self.parameters
        dyn = Dynamics.of(c.model)
        sym: Any = c.symbol_type if ekf is None or ekf.symbol_type is ca.SX else ca.MX
        t, q_meas, v_meas = sym.sym("t"), sym.sym("q_meas", n), sym.sym("v_meas", n)
        x, p, given = sym.sym("x", self.state_size), sym.sym("p", layout.size), sym.sym("reference", 3 * n + 1)
        P = layout.symbols(p)
        use = given[0]
        q_ref, v_ref, a_ref = (
            ca.if_else(use, given[1 + k * n : 1 + (k + 1) * n], value)
            for k, value in enumerate(self.trajectory.symbolic(t, P["trajectory"]))
        )
        viscous, coulomb = P["viscous_hat"], P["coulomb_hat"]
        signals: dict = {}
        if ekf is None:
            q, v, pi, x_c = q_meas, v_meas, P["pi_hat"], x
        else:
            E = ekf.state_size
            x_e, q, v, theta, nis = ekf.symbolic_step(
                P, x[:E], q_meas, x[E : E + n], dyn.aba_pi, ekf.param.symbolic_standard, viscous, coulomb
            )
            pi, x_c = ekf.param.symbolic_standard(theta), x[E + n :]
            signals.update(q_hat=q, v_hat=v, theta_hat=theta, nis=nis)

        def inverse_dynamics(q, v, a):
            return dyn.rnea_pi(q, v, a, pi) + viscous * v + coulomb * ca.sign(v)

        tau, x_c_next, law_signals = c.symbolic(P, x_c, q, v, q_ref, v_ref, a_ref, inverse_dynamics)
        signals.update(law_signals)
        if self.torque_limit is not None:  # as np.clip: NaN stays NaN
            limit = P["torque_limit"]
            tau = ca.if_else(tau > limit, limit, ca.if_else(tau < -limit, -limit, tau))
        x_next = x_c_next if ekf is None else ca.vertcat(x_e, tau, x_c_next)
        record = ca.vertcat(q_ref, v_ref, tau, *(signals[name] for name in self.signal_names))
        return ca.Function(
            "control",
            [t, q_meas, v_meas, x, p, given],
            [tau, x_next, record],
            ["t", "q_meas", "v_meas", "x", "p", "reference"],
            ["tau", "x_next", "record"],
        )

    # ------------------------------------------------------------------ stepping from Python
    def reset(self) -> None:
        self.state = self.initial_state_vector()

    def get_state(self) -> np.ndarray:
        """A copy of the running state (flat vector)."""
        return self.state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state` (copied, so it can be restored again)."""
        state = np.asarray(state, dtype=float)
        if state.shape != (self.state_size,):
            raise ModelError(f"a pipeline state has {self.state_size} values, got {state.size}")
        self.state = state.copy()

    def step(self, t: float, q_meas: np.ndarray, v_meas: np.ndarray | None, reference=None) -> np.ndarray:
        """One control sample at time ``t`` (s): the torque to hold until the next sample, by one
        call of the generated step. ``reference`` is ``(q_ref, v_ref, a_ref)``; when ``None`` the
        pipeline's own trajectory is evaluated at ``t``. ``v_meas`` is not used with an estimator
        (may be ``None``). The signals of the step are in :attr:`signals` afterwards."""
        if self._step is None:
            from .codegen.loop import PipelineStep

            self._step = PipelineStep(self.control_function, self.backend)
        n = self.n
        given = np.zeros(3 * n + 1)
        if reference is not None:
            given[0] = 1.0
            given[1:] = np.concatenate([np.asarray(r, float).ravel() for r in reference])
        q_meas = np.ascontiguousarray(q_meas, dtype=float)
        v_meas = np.zeros(n) if v_meas is None else np.ascontiguousarray(v_meas, dtype=float)
        tau, self.state, record = self._step(float(t), q_meas, v_meas, self.state, self.parameters.vector(), given)
        self.signals = {name: record[s] for name, s in self.signal_slices.items()}
        return tau
