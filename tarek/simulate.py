"""Closed-loop simulation: an exact plant, sampled measurements and a pipeline.

Step order (written once, here and in :mod:`tarek.pipeline`), at each control
instant t_k = k T:

1. measure: q_meas = q + noise, v_meas = v + noise (seeded Gaussian);
2. pipeline: estimate, reference, control, saturate -> tau_k;
3. hold tau_k for one control period T, adding any disturbance torque active at
   each plant step, while the plant advances ``T / h`` fixed RK4 steps of size h
   with the plant model active at that step (payload events switch it);
4. check divergence: non-finite state or |q - q_ref| above the limit stops the run.

Row k of the result holds the state at t_k, the reference at t_k and the torque
applied on [t_k, t_k + T). A run that stops early keeps the rows computed so far.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .model import RobotModel
from .pipeline import Pipeline

if TYPE_CHECKING:
    import casadi as ca

    from .codegen.loop import PlantStep

__all__ = ["Plant", "PayloadEvent", "DisturbanceEvent", "SimulationResult", "simulate", "rk4"]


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
        self._advance: PlantStep | None = None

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

    def step_function(self) -> ca.Function:
        """``plant(q, v, tau, pi, fp) -> (q, v)``: one RK4 step of size h as a CasADi Function,
        the :func:`rk4` stages on Pinocchio's ABA with inertial parameters ``pi`` (10 per body)
        and ``fp`` = (viscous (n), coulomb (n), h)."""
        import casadi as ca

        from .codegen.dynamics import Dynamics

        n, dyn = self.n, Dynamics.of(self.robot)
        q, v, tau = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("tau", n)
        pi, fp = ca.SX.sym("pi", dyn.n_parameters), ca.SX.sym("fp", 2 * n + 1)
        viscous, coulomb, h = fp[:n], fp[n : 2 * n], fp[2 * n]

        def acceleration(q, v, tau):
            return dyn.aba_pi(q, v, tau - viscous * v - coulomb * ca.sign(v), pi)

        coefficients = (0.5 * h, h, h / 6.0, h * h / 4.0, h * h / 2.0, h * h / 6.0)
        q1, v1 = rk4(acceleration, q, v, tau, coefficients, 1)
        return ca.Function("plant", [q, v, tau, pi, fp], [q1, v1], ["q", "v", "tau", "pi", "fp"], ["q_next", "v_next"])

    def step_parameters(self) -> np.ndarray:
        """``fp`` of :meth:`step_function`: friction and the step size."""
        return np.concatenate([self.robot.viscous, self.robot.coulomb, [self.h]])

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
        if self._advance is None:
            from .codegen.loop import PlantStep

            self._advance = PlantStep(self, self.backend)
        return self._advance(q, v, tau, first_step, steps)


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
    """Time series at the control instants (SI units) and how the run ended."""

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

    @property
    def steps(self) -> int:
        return len(self.t)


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
) -> SimulationResult:
    """Run the closed loop for ``duration`` s (see the module docstring for the step order).

    ``q0``/``v0`` default to the reference position at t = 0 and rest. Noise standard
    deviations are in rad and rad/s; ``max_position_error`` in rad.

    A :class:`Plant` with a :class:`~tarek.pipeline.Pipeline` of backend "compiled" runs as one
    generated call (:class:`tarek.codegen.loop.ClosedLoop`). Otherwise the loop below steps from
    Python: with backend "vm" (or no C compiler) ``Pipeline.step`` and ``Plant.advance`` evaluate the
    same functions in CasADi's virtual machine; the co-simulation passes adapters to its FMUs.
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
    backend = "compiled"  # an FMU adapter's: the FMUs run the generated code
    if isinstance(plant, Plant) and isinstance(pipeline, Pipeline):
        from .codegen.loop import resolve_backend

        backend = resolve_backend(pipeline.backend)
        if backend == "compiled":
            noise = np.hstack([noise_q, noise_v]) if noisy else np.zeros((steps, 2 * n))
            return _simulate_generated(plant, pipeline, t, q, v, noise, max_position_error, progress)
        pipeline.backend = plant.backend = backend  # no compiler: step the same functions in the VM
    q_ref, v_ref, a_ref = pipeline.trajectory(t)
    # rows are collected as lists of the (fresh, never mutated) arrays each step produces
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "v", "tau", "q_meas", "v_meas")}
    rows_q, rows_v, rows_tau, rows_qm, rows_vm = rows.values()
    recorded: list[tuple[str, list[np.ndarray]]] = [(name, []) for name in pipeline.signal_names]
    references = list(zip(q_ref, v_ref, a_ref, strict=True))  # row views made once, not per step
    times = t.tolist()
    step, advance = pipeline.step, plant.advance
    status = "ok"
    bar = _progress(steps, progress)
    start = time.perf_counter()
    for k in range(steps):
        q_meas, v_meas = (q + noise_q[k], v + noise_v[k]) if noisy else (q, v)
        tau = step(times[k], q_meas, v_meas, references[k])
        rows_q.append(q)
        rows_v.append(v)
        rows_tau.append(tau)
        rows_qm.append(q_meas)
        rows_vm.append(v_meas)
        live = pipeline.signals
        for name, values in recorded:
            values.append(live[name])
        status = _check(times[k], q, v, tau, references[k][0], max_position_error)
        if status != "ok":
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
    return SimulationResult(
        t=t[:done],
        q_ref=q_ref[:done],
        q=stack(rows_q),
        v_ref=v_ref[:done],
        v=stack(rows_v),
        tau=stack(rows_tau),
        q_meas=stack(rows_qm),
        v_meas=stack(rows_vm),
        signals={name: stack(values) for name, values in recorded},
        status=status,
        wall_time_s=wall,
        backend=backend,
    )


def _simulate_generated(plant, pipeline, t, q, v, noise, limit, progress) -> SimulationResult:
    from .codegen.loop import ClosedLoop

    loop = ClosedLoop(pipeline, plant)
    n = plant.n
    done, states, records, status, joint, wall = loop.run(len(t), q, v, noise, limit, progress)
    tau = records[:, 2 * n : 3 * n]
    message = "ok"
    if status:
        k = done - 1
        q_k, q_ref_k = states[k, :n], records[k, :n]
        message = _divergence_message(t[k], ("q", "v", "tau", "error")[status - 1], joint, q_k, q_ref_k, limit)
    signals = {name: records[:, s] for name, s in pipeline.signal_slices.items()}
    return SimulationResult(
        t=t[:done],
        q_ref=records[:, :n],
        q=states[:, :n],
        v_ref=records[:, n : 2 * n],
        v=states[:, n : 2 * n],
        tau=tau,
        q_meas=states[:, 2 * n : 3 * n],
        v_meas=states[:, 3 * n :],
        signals=signals,
        status=message,
        wall_time_s=wall,
        backend="compiled",
        build_time_s=loop.build_time_s,
    )


def _check(t, q, v, tau, q_ref, limit) -> str:
    d = q - q_ref
    # |d|^2 >= max |d_i|^2, and NaN fails the test; a non-finite v or tau reaches q one step later
    if d @ d <= limit * limit:
        return "ok"
    for name, x in (("q", q), ("v", v), ("tau", tau)):
        if not np.all(np.isfinite(x)):
            return _divergence_message(t, name, int(np.flatnonzero(~np.isfinite(x))[0]), q, q_ref, limit)
    error = np.abs(q - q_ref)
    if np.any(error > limit):
        return _divergence_message(t, "error", int(np.argmax(error)), q, q_ref, limit)
    return "ok"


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


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulating", mininterval=0.5, leave=False)
