"""The plant: the exact model of the arm integrated by fixed-step RK4, with payload and disturbance
events (the plant model switches at a payload's pick-up and release; a disturbance torque is
added to the held input). Its step is written once, as CasADi expressions
(:meth:`Plant.step_function`), which the compiled loop, the vm backend and the plant FMU run
split in two (:meth:`Plant.step_functions`): the terms that depend on the parameters alone,
evaluated once per event segment, and the step that reads them.

Limits, when asked for (``torque_limit``, ``hard_stops``), are part of that step:

* the actuators saturate: the torque applied is ``clip(tau, -L, L) + d``, the commanded torque
  clipped to the actuators' limit L, then the disturbance d added: a disturbance is an external
  force on the joint, which no actuator limits;
* a hard stop is inelastic: after each RK4 step a joint beyond its position limit is put on it,
  and its velocity into the limit is set to 0 (away from it is kept); the other joints keep
  theirs (no impulse through the mass matrix). Joints without position limits (continuous
  joints, an unbounded URDF range) are never stopped.

Both keep NaN as NaN (``if_else`` on comparisons, not C's fmin/fmax, which would return the other
argument and hide a divergence). Without limits the step is the same function as before they
existed: those runs are unchanged bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tarek.blocks.layout import plant_parameter_layout, plant_state_layout
from tarek.deprecation import deprecated
from tarek.dynamics.model import RobotModel

if TYPE_CHECKING:
    import casadi as ca

    from tarek.codegen.loop import PlantStep

__all__ = [
    "INLINE_STEP_LIMIT",
    "Plant",
    "PayloadEvent",
    "DisturbanceEvent",
    "rk4",
    "clip",
    "hard_stop",
    "has_position_limits",
]


#: the inputs of the plant's generated step (:meth:`Plant.step_function`)
_STEP_INPUTS = ("q", "v", "tau", "pi", "fp", "disturbance")
#: the most CasADi operations of a generated RK4 step written as straight-line code (four
#: inlined stages; :meth:`Plant.step_functions`): about 10 bytes of machine code each, 30 KB, the
#: size of a common level-1 instruction cache (32 KB)
INLINE_STEP_LIMIT = 3000


def clip(x, limit) -> Any:
    """``x`` clipped to [-limit, limit] elementwise on CasADi expressions, as ``np.clip``: NaN stays NaN."""
    import casadi as ca

    return ca.if_else(x > limit, limit, ca.if_else(x < -limit, -limit, x))


def hard_stop(q, v, lower, upper) -> tuple[Any, Any]:
    """An inelastic stop at [lower, upper] (CasADi expressions, one joint or elementwise): q beyond
    a limit is put on it and the velocity into the limit set to 0; NaN stays NaN."""
    import casadi as ca

    above, below = q > upper, q < lower
    q_stopped = ca.if_else(above, upper, ca.if_else(below, lower, q))
    v_stopped = ca.if_else(ca.logic_and(above, v > 0), 0.0, ca.if_else(ca.logic_and(below, v < 0), 0.0, v))
    return q_stopped, v_stopped


def has_position_limits(robot: RobotModel) -> np.ndarray:
    """Whether each joint has a position range a hard stop can hold (finite, below 1e10, lower <
    upper: not a continuous joint or an unbounded URDF range)."""
    lower, upper = robot.position_limits
    bounded = np.isfinite(lower) & np.isfinite(upper) & (np.abs(lower) < 1e10) & (np.abs(upper) < 1e10)
    return bounded & (lower < upper)


@dataclass(frozen=True)
class PayloadEvent:
    """A point mass on ``link`` from ``start`` to ``end`` seconds (``end=None``: to the end)."""

    link: str | int
    mass: float
    start: float
    end: float | None = None
    position: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class DisturbanceEvent:
    """A constant disturbance torque (N m per joint) added to the plant input on [start, end)."""

    torque: tuple[float, ...]
    start: float
    end: float | None = None


def event_step(t: float, dt: float) -> int:
    """The plant step nearest to time ``t`` (s): when an event starts or ends."""
    return int(round(t / dt))


def event_active(event: PayloadEvent | DisturbanceEvent, step: int, dt: float) -> bool:
    """Whether ``event`` is in force at plant step ``step`` (from its start, up to its end)."""
    return event_step(event.start, dt) <= step and (event.end is None or step < event_step(event.end, dt))


def change_steps(events: Sequence[PayloadEvent | DisturbanceEvent], dt: float) -> list[int]:
    """Every plant step at which the plant changes (0, and each event's start and end), in order."""
    marks = {0}
    for e in events:
        marks.add(event_step(e.start, dt))
        if e.end is not None:
            marks.add(event_step(e.end, dt))
    return sorted(marks)


class Plant:
    """The exact model integrated by fixed-step RK4 (steps of ``dt`` s), with payload and disturbance events.

    Event times are rounded to the nearest plant step. The step is written once, as CasADi
    expressions (:meth:`step_function`), and runs as generated code: inside the closed loop, or
    over an interval by :meth:`advance` (the plant FMU).

    ``torque_limit``: the actuators' symmetric limit (N m per joint; ``None``: they apply any
    torque). ``hard_stops``: the joints stop at the URDF's position limits (inelastic; the
    joints without limits never stop). See the module docstring.
    """

    def __init__(
        self,
        robot: RobotModel,
        dt: float | None = None,
        payloads: Sequence[PayloadEvent] = (),
        disturbances: Sequence[DisturbanceEvent] = (),
        backend: str = "compiled",
        *,
        h: float | None = None,
        torque_limit=None,
        hard_stops: bool = False,
    ):
        if h is not None:  # the old name of the step, as a keyword
            deprecated("Plant(robot, h=...)", "Plant(robot, dt=...), the name of every period in tarek")
            dt = h if dt is None else dt
        if dt is None:
            raise TypeError("Plant() needs dt, its integration step (s)")
        self.robot = robot
        self.dt = float(dt)
        self.n = robot.n
        self.backend = backend
        self._payloads = list(payloads)
        self._disturbances = list(disturbances)
        self.change_steps = change_steps([*self._payloads, *self._disturbances], self.dt)
        self.torque_limit = (
            None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (self.n,)).copy()
        )
        #: the joints a hard stop holds (none without ``hard_stops``)
        self.stopped = has_position_limits(robot) if hard_stops else np.zeros(self.n, dtype=bool)
        self.hard_stops = bool(hard_stops)
        #: what steps it (a summary's ``plant_engine``)
        self.engine = "pinocchio"
        self.state_layout = plant_state_layout(self.n)
        self.parameter_layout = plant_parameter_layout(self.n, self.torque_limit is not None, self.hard_stops)
        self._steppers: dict[str, PlantStep] = {}  # built code per backend

    @property
    def h(self) -> float:
        """Deprecated: :attr:`dt`."""
        deprecated("Plant.h", "Plant.dt")
        return self.dt

    def _active(self, event, step: int) -> bool:
        return event_active(event, step, self.dt)

    def segment(self, step: int) -> tuple[RobotModel, np.ndarray | None]:
        """The model and disturbance torque in force at plant step ``step``."""
        model = self.robot
        for e in self._payloads:
            if self._active(e, step):
                model = model.with_payload(e.link, e.mass, e.position)
        disturbance: np.ndarray | None = None
        for d in self._disturbances:
            if self._active(d, step):
                torque = np.asarray(d.torque, dtype=float)
                disturbance = torque if disturbance is None else torque + disturbance
        return model, disturbance

    def _symbols(self):
        """The plant's CasADi symbols (q, v, tau, pi, fp) and its acceleration: Pinocchio's ABA with
        inertial parameters ``pi`` (10 per body) on tau less the friction of ``fp``."""
        import casadi as ca

        from tarek.codegen.dynamics import Dynamics
        from tarek.dynamics.friction import remove_friction

        n, dyn = self.n, Dynamics.of(self.robot)
        q, v, tau = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("tau", n)
        F = self.parameter_layout
        pi, fp = ca.SX.sym("pi", dyn.n_parameters), ca.SX.sym("fp", F.size)
        viscous, coulomb = fp[F.slice("viscous")], fp[F.slice("coulomb")]

        def acceleration(q, v, tau):
            return dyn.aba_pi(q, v, remove_friction(tau, viscous, coulomb, v), pi)

        return (q, v, tau, pi, fp), acceleration

    @property
    def structure(self) -> tuple:
        """What the generated step's code depends on besides the model: whether the actuators
        saturate and which joints stop (two plants of equal structure share one build)."""
        return (self.torque_limit is not None, tuple(np.flatnonzero(self.stopped).tolist()))

    def _applied(self, tau, disturbance, fp):
        """The torque the joints get: the actuators' (clipped when they saturate) plus the disturbance."""
        if self.torque_limit is not None:
            tau = clip(tau, fp[self.parameter_layout.slice("torque_limit")])
        return tau + disturbance

    def _step_expressions(self) -> tuple[list, list]:
        """The inputs (q, v, tau, pi, fp, disturbance) and outputs (q_next, v_next) of one RK4
        step as CasADi expressions (:meth:`step_function`)."""
        import casadi as ca

        (q, v, tau, pi, fp), acceleration = self._symbols()
        disturbance = ca.SX.sym("disturbance", self.n)
        q1, v1 = self._integrate(acceleration, q, v, tau, fp, disturbance)
        return [q, v, tau, pi, fp, disturbance], [q1, v1]

    def _integrate(self, acceleration, q, v, tau, fp, disturbance) -> tuple[Any, Any]:
        """One :func:`rk4` step of size h (of ``fp``) on ``acceleration`` holding the applied
        torque, then the hard stops: on CasADi SX or MX expressions."""
        import casadi as ca

        F = self.parameter_layout
        h = fp[F.offset("h")]
        coefficients = (0.5 * h, h, h / 6.0, h * h / 4.0, h * h / 2.0, h * h / 6.0)
        q1, v1 = rk4(acceleration, q, v, self._applied(tau, disturbance, fp), coefficients, 1)
        if self.stopped.any():
            lower, upper = fp[F.slice("q_min")], fp[F.slice("q_max")]
            q_rows, v_rows = [], []
            for j in range(self.n):
                qj, vj = hard_stop(q1[j], v1[j], lower[j], upper[j]) if self.stopped[j] else (q1[j], v1[j])
                q_rows.append(qj)
                v_rows.append(vj)
            q1, v1 = ca.vertcat(*q_rows), ca.vertcat(*v_rows)
        return q1, v1

    def step_function(self) -> ca.Function:
        """``plant(q, v, tau, pi, fp, disturbance) -> (q, v)``: one RK4 step of size h as a CasADi
        Function, the :func:`rk4` stages on Pinocchio's ABA with inertial parameters ``pi`` (10 per
        body), holding the actuators' torque ``tau`` plus the ``disturbance`` (N m), and ``fp`` =
        :attr:`parameter_layout` (friction, h, and the limits when the plant has them: the torque
        saturates before the disturbance is added, a hard stop acts after the step)."""
        import casadi as ca

        inputs, outputs = self._step_expressions()
        return ca.Function("plant", inputs, outputs, [*_STEP_INPUTS], ["q_next", "v_next"])

    def step_functions(self) -> tuple[ca.Function, ca.Function]:
        """:meth:`step_function` as the generated code runs it, in two functions:

        * ``plant_terms(pi, fp, disturbance) -> terms``: every term of the acceleration that
          depends on the parameters alone (the inertias' products and quotients in the ABA;
          CasADi's ``extract_parametric``), evaluated when they change: at the start and at each
          event segment;
        * ``plant(q, v, tau, pi, fp, disturbance, terms) -> (q_next, v_next)``: the RK4 step that
          reads those terms instead of computing them again.

        A step whose four inlined stages would be more than :data:`INLINE_STEP_LIMIT` CasADi
        operations (a 6-joint arm's: about 80 KB of straight-line machine code, more than the
        instruction cache) runs its stages as four calls of one generated acceleration function
        (``plant_stage``), a quarter of the code, which reads the terms. A smaller one (the
        two-link arm's) stays one inlined function with its terms in it (``terms`` is empty):
        the compiler shares them between the stages, and hoisting them out was measured slower.

        Each number is computed by the same operations on the same values as in
        :meth:`step_function`, so both give the same results bit for bit."""
        import casadi as ca

        (q, v, tau, pi, fp), acceleration = self._symbols()
        rewritten, symbols, parametric = ca.extract_parametric(acceleration(q, v, tau), ca.vertcat(pi, fp))
        w = ca.vertcat(*symbols)
        stage = ca.Function("plant_stage", [q, v, tau, pi, fp, w], [rewritten])
        if 4 * stage.n_instructions() <= INLINE_STEP_LIMIT:
            return self._inline_step_functions()
        disturbance = ca.SX.sym("disturbance", self.n)
        terms = ca.Function(
            "plant_terms", [pi, fp, disturbance], [ca.vertcat(*parametric)], [*_STEP_INPUTS[3:]], ["terms"]
        )
        sizes = (self.n, self.n, self.n, pi.numel(), fp.numel(), self.n, w.numel())
        inputs = [ca.MX.sym(name, size) for name, size in zip([*_STEP_INPUTS, "terms"], sizes, strict=True)]
        Q, V, T, PI, FP, D, W = inputs
        q1, v1 = self._integrate(lambda q, v, tau: stage(q, v, tau, PI, FP, W), Q, V, T, FP, D)
        step = ca.Function("plant", inputs, [q1, v1], [*_STEP_INPUTS, "terms"], ["q_next", "v_next"])
        return terms, step

    def _inline_step_functions(self) -> tuple[ca.Function, ca.Function]:
        """:meth:`step_functions` of a step that stays one straight-line SX function: there the
        parameter terms are left in the step (no terms), since the compiler already shares them
        between the four inlined stages, and reading them as inputs was measured to cost more
        than it saves (docs/performance.md)."""
        import casadi as ca

        inputs, outputs = self._step_expressions()
        none = ca.SX(0, 1)
        terms = ca.Function("plant_terms", inputs[3:], [none], [*_STEP_INPUTS[3:]], ["terms"])
        step = ca.Function("plant", [*inputs, none], outputs, [*_STEP_INPUTS, "terms"], ["q_next", "v_next"])
        return terms, step

    def derivative_function(self) -> ca.Function:
        """``plant_ode(q, v, tau, pi, fp, disturbance) -> (q_dot, v_dot)``: the continuous
        dynamics that :meth:`step_function` integrates (q' = v, v' = ABA, the torque saturated as
        there), for the Model Exchange FMU. A hard stop is not part of them (it is a jump of the
        state after a step, which an importer's solver does not take)."""
        import casadi as ca

        (q, v, tau, pi, fp), acceleration = self._symbols()
        disturbance = ca.SX.sym("disturbance", self.n)
        return ca.Function(
            "plant_ode",
            [q, v, tau, pi, fp, disturbance],
            [v, acceleration(q, v, self._applied(tau, disturbance, fp))],
            ["q", "v", "tau", "pi", "fp", "disturbance"],
            ["q_dot", "v_dot"],
        )

    def step_parameters(self) -> np.ndarray:
        """``fp`` of :meth:`step_function` (:attr:`parameter_layout`): friction, the step size and the limits."""
        values: dict[str, object] = {"viscous": self.robot.viscous, "coulomb": self.robot.coulomb, "h": self.dt}
        if self.torque_limit is not None:
            values["torque_limit"] = self.torque_limit
        if self.hard_stops:
            lower, upper = self.robot.position_limits
            values.update(q_min=np.where(self.stopped, lower, 0.0), q_max=np.where(self.stopped, upper, 0.0))
        return self.parameter_layout.pack(values)

    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The event segments: first plant step, inertial parameters (10 per body) and
        disturbance torque of each (rows), in time order."""
        starts = np.array(self.change_steps, dtype=np.int64)
        pis, disturbances = [], []
        for step in self.change_steps:
            model, disturbance = self.segment(step)
            pis.append(model.standard_parameters())
            disturbances.append(np.zeros(self.n) if disturbance is None else disturbance)
        return starts, np.array(pis), np.array(disturbances)

    def advance(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, first_step: int, steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate ``steps`` RK4 steps from plant step ``first_step`` holding ``tau`` (new arrays)."""
        return self.stepper()(q, v, tau, first_step, steps)

    def stepper(self, backend: str | None = None) -> PlantStep:
        """The generated plant steps for ``backend`` (default: the plant's), built once."""
        from tarek.codegen.loop import PlantStep

        backend = self.backend if backend is None else backend
        if backend not in self._steppers:
            self._steppers[backend] = PlantStep(self, backend)
        return self._steppers[backend]


def rk4(acceleration, q, v, tau, coefficients, steps) -> tuple[Any, Any]:
    """``steps`` classical Runge-Kutta steps of q' = v, v' = acceleration(q, v, tau).

    ``coefficients`` = (h/2, h, h/6, h^2/4, h^2/2, h^2/6). The textbook stages with the
    position stages written out for q' = v: q + h/2 v,  q + h/2 v + h^2/4 a1,
    q + h v + h^2/2 a2, and the update q + h v + h^2/6 (a1 + a2 + a3),
    v + h/6 (a1 + 2 a2 + 2 a3 + a4): the same scheme with fewer operations. Works on NumPy
    arrays and on CasADi expressions (the plant's generated step)."""
    h2, h1, h6, hh4, hh2, hh6 = coefficients
    for _ in range(steps):
        qa = q + h2 * v
        a1 = acceleration(q, v, tau)
        a2 = acceleration(qa, v + h2 * a1, tau)
        a3 = acceleration(qa + hh4 * a1, v + h2 * a2, tau)
        qb = q + h1 * v
        a4 = acceleration(qb + hh2 * a2, v + h1 * a3, tau)
        a23 = a2 + a3
        q = qb + hh6 * (a1 + a23)
        v = v + h6 * (a1 + a4 + (a23 + a23))
    return q, v
