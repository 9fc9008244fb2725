"""The pipeline: everything between a measurement and a torque, in one fixed step order.

    measure (given) -> estimate -> reference -> control -> saturate

and the caller holds the torque (zero-order hold) while it advances the plant. Without an
estimator the controller sees the measured positions and velocities; with one it sees the
estimates, and its model's inertias follow the estimated parameters (TAREK, eq. 9.14 and
Figure 9.1). The step is written once, as CasADi expressions (:attr:`Pipeline.control_function`,
assembled from the blocks' own symbolic laws), and runs as generated code: the whole closed
loop of :func:`tarek.simulation.simulate.simulate` in one call, or one :meth:`Pipeline.step` per call for a
caller that steps it from Python.

A pipeline is a definition and keeps no run state: a run's state vector, runtime parameters and
last record live in a :class:`~tarek.simulation.context.Context` (:meth:`Pipeline.new_context`). Every
vector that crosses into the generated code is a declared :class:`~tarek.blocks.layout.Layout`:
:attr:`~Pipeline.state_layout`, :attr:`~Pipeline.record_layout`, the ``reference`` input
(:func:`tarek.blocks.layout.reference_layout`) and the runtime parameters (:attr:`Pipeline.parameters`).
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from tarek.blocks.layout import Layout, Slot, reference_layout
from tarek.blocks.trajectories import JointTrajectory
from tarek.control.base import Controller
from tarek.dynamics.friction import add_friction
from tarek.errors import ModelError
from tarek.simulation.context import Context

if TYPE_CHECKING:
    import casadi as ca

    from tarek.codegen.loop import PipelineStep
    from tarek.codegen.parameters import ParameterLayout
    from tarek.estimation import Estimator

__all__ = ["Pipeline"]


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
        self.trajectory = trajectory.as_generated()  # its references in Python as its generated code's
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
        self._steppers: dict[str, PipelineStep] = {}  # built code per backend, not run state

    # ------------------------------------------------------------------ layout
    @property
    def signal_names(self) -> tuple[str, ...]:
        """The blocks' signals in record order (after q_ref, v_ref and tau)."""
        return self.record_layout.names[3:]

    @cached_property
    def record_layout(self) -> Layout:
        """The ``record`` output of :attr:`control_function`: q_ref, v_ref, tau, the controller's
        signals (n values each), then the estimator's (its :attr:`signal_layout`)."""
        n = self.n
        slots = [
            Slot("q_ref", n, "rad", "desired position"),
            Slot("v_ref", n, "rad/s", "desired velocity"),
            Slot("tau", n, "N.m", "joint torque to hold until the next step"),
        ]
        slots += [Slot(s.name, n, s.unit, s.description) for s in self.controller.signals]
        if self.estimator is not None:
            slots += list(self.estimator.signal_layout)
        return Layout("record", slots)

    @cached_property
    def state_layout(self) -> Layout:
        """The flat running state: with an estimator its state and the torque it holds (the
        filter's input of the next step), then the controller's."""
        slots = []
        if self.estimator is not None:
            slots += [
                Slot("estimator", self.estimator.state_size, "1", "the estimator's state"),
                Slot("tau_held", self.n, "N.m", "the torque applied since the last step"),
            ]
        slots.append(Slot("controller", self.controller.state_size, "1", "the controller's state"))
        return Layout("state", slots)

    @property
    def state_size(self) -> int:
        return self.state_layout.size

    def initial_state_vector(self) -> np.ndarray:
        """Zeros for the estimator's part (it starts at the first measurement), then the controller's."""
        x = np.zeros(self.state_size)
        x[self.state_layout.slice("controller")] = self.controller.initial_state_vector()
        return x

    def parameter_layout(self) -> ParameterLayout:
        """The runtime parameters of :attr:`control_function`, from the blocks' current values:
        the controller's tunables, the estimator's noise, prior and bounds, the controller
        model's inertial parameters ``pi_hat`` (10 per body; with an estimator they follow from
        theta_hat instead) and friction, the trajectory's numbers and the torque limit."""
        from tarek.codegen.parameters import ParameterLayout

        model = self.controller.model
        values = dict(self.controller.parameters())
        if self.estimator is None:
            values["pi_hat"] = model.standard_parameters()
        else:
            values.update(self.estimator.parameters())
        values.update(viscous_hat=model.viscous, coulomb_hat=model.coulomb, trajectory=self.trajectory.parameters())
        if self.torque_limit is not None:
            values["torque_limit"] = self.torque_limit
        tunables = list(self.controller.tunables) + ([] if self.estimator is None else list(self.estimator.tunables))
        units = {t.name: (t.unit, t.description) for t in tunables}
        units.update(
            pi_hat=("1", "the controller model's inertial parameters (10 per body, SI)"),
            viscous_hat=("N.m.s/rad", "the controller model's viscous friction"),
            coulomb_hat=("N.m", "the controller model's Coulomb friction"),
            trajectory=("1", "the trajectory's numbers"),
            torque_limit=("N.m", "symmetric torque limit"),
        )
        return ParameterLayout(values, units)

    def set_parameter(self, name: str, values) -> None:
        """Change one runtime parameter's default (a gain, the filter's noise, ...) for the runs
        and contexts made after this; to change one run only, use ``Context.set_parameter``."""
        self.parameters.set(name, values)

    # ------------------------------------------------------------------ the law
    @cached_property
    def control_function(self) -> ca.Function:
        """``control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record)`` as a CasADi
        Function: estimate, reference, control law and saturation of one step. ``reference`` =
        (use, q_ref, v_ref, a_ref): ``use`` nonzero takes it instead of the trajectory at t;
        ``record`` is q_ref, v_ref, tau and the signals (``signal_names`` order)."""
        import casadi as ca

        from tarek.codegen.dynamics import Dynamics

        n, c, ekf, layout = self.n, self.controller, self.estimator, self.parameters
        dyn = Dynamics.of(c.model)
        sym: Any = c.symbol_type if ekf is None or ekf.symbol_type is ca.SX else ca.MX
        t, q_meas, v_meas = sym.sym("t"), sym.sym("q_meas", n), sym.sym("v_meas", n)
        R, X = reference_layout(n), self.state_layout
        x, p, given = sym.sym("x", X.size), sym.sym("p", layout.size), sym.sym("reference", R.size)
        P = layout.symbols(p)
        use = given[R.offset("use")]
        q_ref, v_ref, a_ref = (
            ca.if_else(use, given[R.slice(name)], value)
            for name, value in zip(
                ("q_ref", "v_ref", "a_ref"), self.trajectory.symbolic(t, P["trajectory"]), strict=True
            )
        )
        viscous, coulomb = P["viscous_hat"], P["coulomb_hat"]
        signals: dict = {}
        if ekf is None:
            q, v, pi, x_c = q_meas, v_meas, P["pi_hat"], x
        else:
            x_e, q, v, theta, nis = ekf.symbolic_step(
                P,
                x[X.slice("estimator")],
                q_meas,
                x[X.slice("tau_held")],
                dyn,
                ekf.param.symbolic_standard,
                viscous,
                coulomb,
            )
            pi, x_c = ekf.param.symbolic_standard(theta), x[X.slice("controller")]
            signals.update(zip(ekf.signal_layout.names, (q, v, theta, nis), strict=True))

        def inverse_dynamics(q, v, a):
            return add_friction(dyn.rnea_pi(q, v, a, pi), viscous, coulomb, v)

        tau, x_c_next, law_signals = c.symbolic(P, x_c, q, v, q_ref, v_ref, a_ref, inverse_dynamics)
        signals.update(law_signals)
        if self.torque_limit is not None:  # as np.clip: NaN stays NaN
            limit = P["torque_limit"]
            tau = ca.if_else(tau > limit, limit, ca.if_else(tau < -limit, -limit, tau))
        x_next = x_c_next if ekf is None else ca.vertcat(x_e, tau, x_c_next)  # the order of state_layout
        signals.update(q_ref=q_ref, v_ref=v_ref, tau=tau)
        record = ca.vertcat(*(signals[name] for name in self.record_layout.names))
        return ca.Function(
            "control",
            [t, q_meas, v_meas, x, p, given],
            [tau, x_next, record],
            ["t", "q_meas", "v_meas", "x", "p", "reference"],
            ["tau", "x_next", "record"],
        )

    @cached_property
    def code_key(self) -> str:
        """The content hash of :attr:`control_function` (what its generated code depends on)."""
        from tarek.store.cache import content_hash

        return content_hash([self.control_function.serialize()])

    # ------------------------------------------------------------------ stepping from Python
    def new_context(self) -> Context:
        """A fresh run: the initial state, a copy of the default parameters, a zero record."""
        return Context(
            self.state_layout,
            self.record_layout,
            self.initial_state_vector(),
            self.parameters.copy(),
            np.zeros(self.record_layout.size),
        )

    def stepper(self, backend: str | None = None) -> PipelineStep:
        """The generated step for ``backend`` (default: the pipeline's), built once."""
        from tarek.codegen.loop import PipelineStep

        backend = self.backend if backend is None else backend
        if backend not in self._steppers:
            self._steppers[backend] = PipelineStep(self, backend)
        return self._steppers[backend]

    def step(
        self,
        context: Context,
        t: float,
        q_meas: np.ndarray,
        v_meas: np.ndarray | None,
        reference=None,
        backend: str | None = None,
    ) -> np.ndarray:
        """One control sample at time ``t`` (s) of the run ``context`` (advanced in place): the
        torque to hold until the next sample, by one call of the generated step. ``reference`` is
        ``(q_ref, v_ref, a_ref)``; when ``None`` the pipeline's own trajectory is evaluated at
        ``t``. ``v_meas`` is not used with an estimator (may be ``None``). The step's record
        (q_ref, v_ref, tau and the signals) is ``context.signals`` afterwards."""
        return self.stepper(backend).advance(context, t, q_meas, v_meas, reference)
