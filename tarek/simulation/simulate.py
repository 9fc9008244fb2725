"""Closed-loop simulation: an exact plant, sampled measurements and a pipeline.

Step order (written once, here and in :mod:`tarek.simulation.pipeline`), at each control
instant t_k = k T:

1. measure: q_meas = q + noise, v_meas = v + noise (seeded Gaussian);
2. pipeline: estimate, reference, control, saturate -> tau_k;
3. hold tau_k for one control period T, adding any disturbance torque active at
   each plant step, while the plant advances ``T / h`` fixed RK4 steps of size h
   with the plant model active at that step (payload events switch it);
4. check divergence: non-finite state or |q - q_ref| above the limit stops the run.

Row k of the result holds the state at t_k, the reference at t_k and the torque
applied on [t_k, t_k + T). A run that stops early keeps the rows computed so far; how it ended
is a :class:`~tarek.blocks.layout.RunStatus` and a message.

``simulate`` never changes its arguments: every run starts from a fresh
:class:`~tarek.simulation.context.Context` of the pipeline (or a copy of the one passed), so running the same
objects twice gives the same run on both backends.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from tarek.blocks.layout import loop_row_layout, noise_layout, plant_parameter_layout, plant_state_layout
from tarek.blocks.status import RunStatus
from tarek.dynamics.model import RobotModel
from tarek.interrupt import interrupt_requested
from tarek.progress import progress_bar
from tarek.simulation.context import Context
from tarek.simulation.pipeline import Pipeline

if TYPE_CHECKING:
    import casadi as ca

    from tarek.codegen.loop import PlantStep

__all__ = ["Plant", "PayloadEvent", "DisturbanceEvent", "SimulationResult", "simulate", "rk4", "check_divergence"]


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


class Plant:
    """The exact model integrated by fixed-step RK4 (``h`` s), with payload and disturbance events.

    Event times are rounded to the nearest plant step. The step is written once, as CasADi
    expressions (:meth:`step_function`), and runs as generated code: inside the closed loop, or
    over an interval by :meth:`advance` (the plant FMU).
    """

    def __init__(
        self,
        robot: RobotModel,
        h: float,
        payloads: Sequence[PayloadEvent] = (),
        disturbances: Sequence[DisturbanceEvent] = (),
        backend: str = "compiled",
    ):
        self.robot = robot
        self.h = float(h)
        self.n = robot.n
        self.backend = backend
        self._payloads = list(payloads)
        self._disturbances = list(disturbances)
        # every time the plant changes, as a plant-step index
        marks = {0}
        events: list[PayloadEvent | DisturbanceEvent] = [*self._payloads, *self._disturbances]
        for e in events:
            marks.add(self._index(e.start))
            if e.end is not None:
                marks.add(self._index(e.end))
        self.change_steps = sorted(marks)
        self.state_layout = plant_state_layout(self.n)
        self.parameter_layout = plant_parameter_layout(self.n)
        self._steppers: dict[str, PlantStep] = {}  # built code per backend

    def _index(self, t: float) -> int:
        return int(round(t / self.h))

    def _active(self, event, step: int) -> bool:
        return self._index(event.start) <= step and (event.end is None or step < self._index(event.end))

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

    def step_function(self) -> ca.Function:
        """``plant(q, v, tau, pi, fp) -> (q, v)``: one RK4 step of size h as a CasADi Function,
        the :func:`rk4` stages on Pinocchio's ABA with inertial parameters ``pi`` (10 per body)
        and ``fp`` = (viscous (n), coulomb (n), h)."""
        import casadi as ca

        (q, v, tau, pi, fp), acceleration = self._symbols()
        h = fp[self.parameter_layout.offset("h")]
        coefficients = (0.5 * h, h, h / 6.0, h * h / 4.0, h * h / 2.0, h * h / 6.0)
        q1, v1 = rk4(acceleration, q, v, tau, coefficients, 1)
        return ca.Function("plant", [q, v, tau, pi, fp], [q1, v1], ["q", "v", "tau", "pi", "fp"], ["q_next", "v_next"])

    def derivative_function(self) -> ca.Function:
        """``plant_ode(q, v, tau, pi, fp) -> (q_dot, v_dot)``: the continuous dynamics that
        :meth:`step_function` integrates (q' = v, v' = ABA), for the Model Exchange FMU."""
        import casadi as ca

        (q, v, tau, pi, fp), acceleration = self._symbols()
        return ca.Function(
            "plant_ode",
            [q, v, tau, pi, fp],
            [v, acceleration(q, v, tau)],
            ["q", "v", "tau", "pi", "fp"],
            ["q_dot", "v_dot"],
        )

    def step_parameters(self) -> np.ndarray:
        """``fp`` of :meth:`step_function` (:attr:`parameter_layout`): friction and the step size."""
        return self.parameter_layout.pack({"viscous": self.robot.viscous, "coulomb": self.robot.coulomb, "h": self.h})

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


def rk4(acceleration, q, v, tau, coefficients, steps):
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


@dataclass
class SimulationResult:
    """Time series at the control instants (SI units) and how the run ended: ``run_status``
    (:class:`~tarek.blocks.layout.RunStatus`) and ``status``, its message (``ok`` or why it stopped)."""

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    v_ref: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    q_meas: np.ndarray
    v_meas: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = "ok"
    wall_time_s: float = 0.0
    backend: str = "compiled"
    build_time_s: float = 0.0
    run_status: RunStatus = RunStatus.OK

    @property
    def steps(self) -> int:
        return len(self.t)

    def table(self):
        """The time series as a ``pyarrow.Table`` (the columns of ``timeseries.csv``)."""
        from tarek.outputs.results import timeseries_table

        return timeseries_table(self)


def simulate(
    plant: Plant,
    pipeline: Pipeline,
    duration: float,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    position_noise: np.ndarray | float = 0.0,
    velocity_noise: np.ndarray | float = 0.0,
    seed: int = 0,
    max_position_error: float = np.inf,
    progress: bool = False,
    context: Context | None = None,
    interruptible: bool = False,
) -> SimulationResult:
    """Run the closed loop for ``duration`` s (see the module docstring for the step order).

    ``q0``/``v0`` default to the reference position at t = 0 and rest. Noise standard
    deviations are in rad and rad/s; ``max_position_error`` in rad. ``context``: the pipeline's
    state and parameters to start from (copied, never changed; default a fresh one).
    ``interruptible``: Ctrl-C ends the run after the step (or the chunk of the compiled loop) that
    runs, with the steps done so far and the status ``INTERRUPTED``, instead of raising
    KeyboardInterrupt (``tarek run`` then writes what was computed).

    A :class:`Plant` with a :class:`~tarek.simulation.pipeline.Pipeline` of backend "compiled" runs as one
    generated call (:class:`tarek.codegen.loop.ClosedLoop`). Otherwise the loop below steps from
    Python: with backend "vm" (or no C compiler) the pipeline's and the plant's steppers evaluate
    the same functions in CasADi's virtual machine; the co-simulation passes adapters to its FMUs.
    """
    n, T, h = plant.n, pipeline.dt, plant.h
    substeps = int(round(T / h))
    steps = int(np.ceil(duration / T - 1e-9))
    t = np.arange(steps) * T
    q = pipeline.trajectory(t[:1])[0][0] if q0 is None else np.asarray(q0, float).copy()
    v = np.zeros(n) if v0 is None else np.asarray(v0, float).copy()
    sigma_q, sigma_v = np.broadcast_to(position_noise, (n,)), np.broadcast_to(velocity_noise, (n,))
    noisy = bool(np.any(sigma_q) or np.any(sigma_v))
    if noisy:
        rng = np.random.default_rng(seed)
        noise_q = sigma_q * rng.standard_normal((steps, n))
        noise_v = sigma_v * rng.standard_normal((steps, n))
    else:  # the same zeros, without drawing them (a sweep runs thousands of noiseless runs)
        noise_q = noise_v = np.zeros((steps, n))
    context = pipeline.new_context() if context is None else context.copy()
    backend = "compiled"  # an FMU adapter's: the FMUs run the generated code
    if isinstance(plant, Plant) and isinstance(pipeline, Pipeline):
        from tarek.codegen.loop import resolve_backend

        backend = resolve_backend(pipeline.backend)
        if backend == "compiled":
            noise_rows = noise_layout(n)
            noise = np.zeros((steps, noise_rows.size))
            if noisy:
                noise[:, noise_rows.slice("q")], noise[:, noise_rows.slice("v")] = noise_q, noise_v
            return _simulate_generated(
                plant, pipeline, context, t, q, v, noise, max_position_error, progress, interruptible
            )
    q_ref, v_ref, a_ref = pipeline.trajectory(t)
    # rows are collected as lists of the (fresh, never mutated) arrays each step produces
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "v", "tau", "q_meas", "v_meas")}
    rows_q, rows_v, rows_tau, rows_qm, rows_vm = rows.values()
    recorded: list[tuple[str, list[np.ndarray]]] = [(name, []) for name in pipeline.signal_names]
    references = list(zip(q_ref, v_ref, a_ref, strict=True))  # row views made once, not per step
    times = t.tolist()
    step, advance = pipeline.stepper(backend).advance, plant.stepper(backend)
    status, joint = RunStatus.OK, 0
    with interrupt_requested(interruptible) as stop:  # before the bar: a Ctrl-C once it shows stops the loop
        bar = progress_bar(steps, progress, leave=False)
        start = time.perf_counter()
        for k in range(steps):
            q_meas, v_meas = (q + noise_q[k], v + noise_v[k]) if noisy else (q, v)
            tau = step(context, times[k], q_meas, v_meas, references[k])
            rows_q.append(q)
            rows_v.append(v)
            rows_tau.append(tau)
            rows_qm.append(q_meas)
            rows_vm.append(v_meas)
            live = context.signals
            for name, values in recorded:
                values.append(live[name])
            status, joint = check_divergence(q, v, tau, references[k][0], max_position_error)
            if status:
                break
            if stop[0] and k < steps - 1:
                status = RunStatus.INTERRUPTED
                break
            q, v = advance(q, v, tau, k * substeps, substeps)
            if bar is not None and k % 100 == 99:
                bar.update(100)
    wall = time.perf_counter() - start
    done = len(rows_q)
    if bar is not None:
        bar.update(done - bar.n)
        bar.close()
    stack = lambda values: np.array(values).reshape(len(values), -1)  # noqa: E731
    q_rows = stack(rows_q)
    return SimulationResult(
        t=t[:done],
        q_ref=q_ref[:done],
        q=q_rows,
        v_ref=v_ref[:done],
        v=stack(rows_v),
        tau=stack(rows_tau),
        q_meas=stack(rows_qm),
        v_meas=stack(rows_vm),
        signals={name: stack(values) for name, values in recorded},
        status=_message(status, t, q_rows, q_ref, joint, max_position_error),
        wall_time_s=wall,
        backend=backend,
        run_status=status,
    )


def _simulate_generated(
    plant, pipeline, context, t, q, v, noise, limit, progress, interruptible=False
) -> SimulationResult:
    from tarek.codegen.loop import ClosedLoop

    loop = ClosedLoop(pipeline, plant)
    done, states, records, status, joint, wall = loop.run(len(t), q, v, noise, limit, progress, context, interruptible)
    S, R = loop_row_layout(plant.n).split(states), pipeline.record_layout.split(records)
    return SimulationResult(
        t=t[:done],
        q_ref=R["q_ref"],
        q=S["q"],
        v_ref=R["v_ref"],
        v=S["v"],
        tau=R["tau"],
        q_meas=S["q_meas"],
        v_meas=S["v_meas"],
        signals={name: R[name] for name in pipeline.signal_names},
        status=_message(status, t, S["q"], R["q_ref"], joint, limit),
        wall_time_s=wall,
        backend="compiled",
        build_time_s=loop.build_time_s,
        run_status=status,
    )


def check_divergence(q, v, tau, q_ref, limit) -> tuple[RunStatus, int]:
    """The divergence test of one step (``driver.c`` makes the same): non-finite q, v or tau, or
    an |q - q_ref| above ``limit`` (rad); the status and the 0-based joint."""
    d = q - q_ref
    # |d|^2 >= max |d_i|^2, and NaN fails the test; a non-finite v or tau reaches q one step later
    if d @ d <= limit * limit:
        return RunStatus.OK, 0
    for status, x in ((RunStatus.Q_NOT_FINITE, q), (RunStatus.V_NOT_FINITE, v), (RunStatus.TAU_NOT_FINITE, tau)):
        if not np.all(np.isfinite(x)):
            return status, int(np.flatnonzero(~np.isfinite(x))[0])
    error = np.abs(q - q_ref)
    if np.any(error > limit):
        return RunStatus.ERROR_LIMIT, int(np.argmax(error))
    return RunStatus.OK, 0


def _message(status: RunStatus, t, q_rows, q_ref_rows, joint: int, limit: float) -> str:
    """The status text of a run that ended with ``status`` at its last row."""
    if status is RunStatus.OK:
        return "ok"
    if status is RunStatus.INTERRUPTED:
        done = len(q_rows)
        at = f" at t = {t[done - 1]:.6g} s" if done else " before the first step"
        return f"interrupted{at} (Ctrl-C): {done} of {len(t)} control steps were run"
    k = len(q_rows) - 1
    return _divergence_message(t[k], status.signal, joint, q_rows[k], q_ref_rows[k], limit)


def _divergence_message(t: float, signal: str, joint: int, q, q_ref, limit: float) -> str:
    """Why a run stopped: ``signal`` ("q", "v", "tau": not finite; "error": the limit) at 0-based ``joint``."""
    j = joint + 1
    if signal != "error":
        return f"diverged at t = {t:.6g} s: {signal}[{j}] is not finite"
    error = abs(q[joint] - q_ref[joint])
    return (
        f"diverged at t = {t:.6g} s: |q[{j}] - q_ref[{j}]| = {np.rad2deg(error):.4g} deg "
        f"exceeds the limit of {np.rad2deg(limit):.4g} deg"
    )
