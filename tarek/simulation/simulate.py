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
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from tarek.blocks.layout import loop_row_layout, noise_layout
from tarek.blocks.status import RunStatus
from tarek.interrupt import interrupt_requested
from tarek.progress import progress_bar
from tarek.simulation.mujoco_plant import MujocoLoop, MujocoPlant, MujocoStep
from tarek.simulation.pipeline import Pipeline
from tarek.simulation.plant import Plant
from tarek.simulation.result import SimulationResult

__all__ = [
    "simulate",
    "check_divergence",
    "compiled_result",
    "control_steps",
    "noise_rows",
    "run_start",
    "SteppedPlant",
    "SteppedPipeline",
]


class SteppedPlant(Protocol):
    """What :func:`simulate` advances as the plant: a :class:`~tarek.simulation.plant.Plant`, or
    an adapter of a plant FMU (:mod:`tarek.fmu.cosim`)."""

    n: int
    dt: float

    def stepper(self, backend: str | None = None) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
        """``advance(q, v, tau, first_step, steps) -> (q, v)``: ``steps`` plant steps of ``dt``."""
        ...


class SteppedPipeline(Protocol):
    """What :func:`simulate` steps as the pipeline: a :class:`~tarek.simulation.pipeline.Pipeline`,
    or an adapter of a pipeline FMU (:mod:`tarek.fmu.cosim`)."""

    dt: float
    n: int

    @property
    def trajectory(self) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]: ...

    @property
    def signal_names(self) -> Sequence[str]: ...

    def new_context(self) -> Any:
        """The run state a step reads and updates (a :class:`~tarek.simulation.context.Context`)."""
        ...

    def stepper(self, backend: str = "compiled") -> Any:
        """Its ``advance(context, t, q_meas, v_meas, reference) -> tau``."""
        ...


def simulate(
    plant: SteppedPlant,
    pipeline: SteppedPipeline,
    duration: float,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    position_noise: np.ndarray | float = 0.0,
    velocity_noise: np.ndarray | float = 0.0,
    seed: int = 0,
    max_position_error: float = np.inf,
    progress: bool = False,
    context: Any = None,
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
    n, T, h = plant.n, pipeline.dt, plant.dt
    substeps = int(round(T / h))
    t, q, v, noise_q, noise_v = run_start(plant, pipeline, duration, q0, v0, position_noise, velocity_noise, seed)
    steps = len(t)  # a noiseless run has no noise arrays, not even zeros (a sweep runs thousands)
    context = pipeline.new_context() if context is None else context.copy()
    backend = "compiled"  # an FMU adapter's: the FMUs run the generated code
    engine_run = None
    if isinstance(plant, MujocoPlant) and isinstance(pipeline, Pipeline):
        from tarek.codegen.loop import resolve_backend

        backend = resolve_backend(pipeline.backend)
        if backend == "compiled" and plant.backend == "compiled":
            noise = noise_rows(n, steps, noise_q, noise_v)
            return _simulate_generated(
                plant, pipeline, context, t, q, v, noise, max_position_error, progress, interruptible
            )
    elif isinstance(plant, Plant) and isinstance(pipeline, Pipeline):
        from tarek.codegen.loop import resolve_backend

        backend = resolve_backend(pipeline.backend)
        if backend == "compiled":
            noise = noise_rows(n, steps, noise_q, noise_v)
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
            q_meas, v_meas = (q + noise_q[k], v + noise_v[k]) if noise_q is not None and noise_v is not None else (q, v)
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
    if isinstance(advance, MujocoStep):
        engine_run = advance.finish()  # the run it started at step 0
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
        plant_warnings=[] if engine_run is None else engine_run.warnings(),
    )


def _simulate_generated(
    plant, pipeline, context, t, q, v, noise, limit, progress, interruptible=False
) -> SimulationResult:
    from tarek.codegen.loop import ClosedLoop

    loop = MujocoLoop(pipeline, plant) if isinstance(plant, MujocoPlant) else ClosedLoop(pipeline, plant)
    done, states, records, status, joint, wall = loop.run(len(t), q, v, noise, limit, progress, context, interruptible)
    warned = [] if loop.engine_run is None else loop.engine_run.warnings()
    return compiled_result(pipeline, t, (done, states, records, status, joint), limit, wall, loop.build_time_s, warned)


def run_start(
    plant, pipeline, duration: float, q0, v0, position_noise, velocity_noise, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """A run's control instants, initial state and measurement noise (see :func:`simulate`):
    ``(t, q, v, noise_q, noise_v)``, the noise (steps, n) each or None for a noiseless run."""
    n, T = plant.n, pipeline.dt
    steps = control_steps(duration, T)
    t = np.arange(steps) * T
    q = pipeline.trajectory(t[:1])[0][0] if q0 is None else np.asarray(q0, float).copy()
    v = np.zeros(n) if v0 is None else np.asarray(v0, float).copy()
    sigma_q, sigma_v = np.broadcast_to(position_noise, (n,)), np.broadcast_to(velocity_noise, (n,))
    if not (np.any(sigma_q) or np.any(sigma_v)):
        return t, q, v, None, None
    rng = np.random.default_rng(seed)
    return t, q, v, sigma_q * rng.standard_normal((steps, n)), sigma_v * rng.standard_normal((steps, n))


def control_steps(duration: float, T: float) -> int:
    """The control steps of a run of ``duration`` s at period ``T``."""
    return int(np.ceil(duration / T - 1e-9))


def noise_rows(n: int, steps: int, noise_q: np.ndarray | None, noise_v: np.ndarray | None) -> np.ndarray:
    """The compiled loop's noise argument: (steps, noise layout) rows, zeros for a noiseless run."""
    layout = noise_layout(n)
    noise = np.zeros((steps, layout.size))
    if noise_q is not None:
        noise[:, layout.slice("q")], noise[:, layout.slice("v")] = noise_q, noise_v
    return noise


def compiled_result(
    pipeline, t: np.ndarray, rows: tuple, limit: float, wall: float, build_time: float, plant_warnings: list
) -> SimulationResult:
    """The result of a compiled run: ``rows`` is ``(rows, state_rows, control_rows, status, joint)``
    as the compiled loops return them."""
    done, states, records, status, joint = rows
    S, R = loop_row_layout(pipeline.n).split(states), pipeline.record_layout.split(records)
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
        build_time_s=build_time,
        run_status=status,
        plant_warnings=plant_warnings,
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
