"""The pipeline, the plant and the closed loop as compiled code, called from Python.

Each block states its law once, as CasADi expressions (``Pipeline.control_function``,
``Plant.step_function``). This module compiles their C (:mod:`tarek.codegen.sources`: CasADi's
code with the small hand-written files of ``c/``; cached by content hash,
:mod:`tarek.codegen.compiler`) and calls it through ctypes:

* :class:`ClosedLoop` — a whole simulation in one call (``c/driver.c``: the step order of
  :mod:`tarek.simulation.simulate`), every row written into NumPy buffers;
* :class:`PipelineStep` — one pipeline step per call (``Pipeline.step``, the FMU);
* :class:`PlantStep` — the plant's RK4 steps over one interval (``Plant.advance``, the FMU).

Every number a run may vary is a runtime parameter: the pipeline's slots (gains, the controller
model's inertias and friction, the filter's noise and prior, the trajectory's numbers, the
torque limit), the plant's inertias per event segment and friction, the initial state and the
noise. ``backend="vm"`` evaluates the same CasADi functions in CasADi's virtual machine instead
(no compiler needed, much slower): :class:`PipelineStep` and :class:`PlantStep` do, and the
closed loop is then :func:`tarek.simulation.simulate.simulate`'s Python loop over them.
"""

from __future__ import annotations

import ctypes
import sys
import time

import casadi as ca
import numpy as np

from tarek.blocks.layout import loop_row_layout, reference_layout
from tarek.blocks.status import RunStatus
from tarek.codegen.compiler import c_compiler, shared_library
from tarek.codegen.emit import PLANT_SEGMENTS, RUN_ARGS
from tarek.codegen.sources import (
    LOOP_FILES,
    generate_sources,
    loop_functions,
    loop_header,
    loop_sources,
    pipeline_header,
    plant_header,
)
from tarek.errors import BuildError
from tarek.interrupt import interrupt_requested
from tarek.progress import progress_bar
from tarek.store.build_context import current

__all__ = [
    "ClosedLoop",
    "PipelineStep",
    "PlantStep",
    "BACKENDS",
    "compile_functions",
    "resolve_backend",
    "run_arguments",
]

BACKENDS = ("compiled", "vm")
_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_d, _vp = ctypes.c_double, ctypes.c_void_p
_RunArgs = RUN_ARGS.ctypes_structure()
_PlantSegments = PLANT_SEGMENTS.ctypes_structure()
_SIGNATURES = {
    "tarek_run": [ctypes.POINTER(_RunArgs)],
    "tarek_run_lanes": [ctypes.POINTER(_RunArgs), ctypes.c_int],
    "tarek_control": [_vp, _d, _vp, _vp, _vp, _vp, _vp, _vp, _vp, _vp],  # raw pointers (PipelineStep's buffers)
    "tarek_control_new": [],
    "tarek_control_free": [_vp],
    "tarek_advance": [_dp, _dp, _dp, ctypes.c_longlong, ctypes.c_int, ctypes.POINTER(_PlantSegments)],
    "tarek_mujoco_run": [ctypes.POINTER(_RunArgs), _vp],
}
#: the functions each C file of ``c/`` exports
_EXPORTS = {
    "step.c": ("tarek_control", "tarek_control_new", "tarek_control_free"),
    "advance.c": ("tarek_advance",),
    "driver.c": ("tarek_run",),
    "driver_lanes.c": ("tarek_run_lanes",),
    "mujoco.c": ("tarek_mujoco_run",),
}
_RESTYPES = {"tarek_control_new": _vp, "tarek_control_free": None}


def resolve_backend(backend: str) -> str:
    """``backend``, or ``vm`` with a one-line notice when ``compiled`` is asked, there is no C
    compiler and this process may build (a process that may not, a sweep's worker, runs the
    libraries its client built, or reports the code it lacks)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "compiled" and c_compiler() is None and current().builds_allowed:
        print(
            "tarek: no C compiler found: running in CasADi's virtual machine (backend: vm), much slower",
            file=sys.stderr,
        )
        return "vm"
    return backend


def compile_functions(
    functions: list[ca.Function], c_files: tuple[str, ...], name: str, header: str
) -> tuple[ctypes.CDLL, float]:
    """Generate C for ``functions``, compile it with ``c_files`` of ``c/`` and the layout header
    ``header`` and load it; returns the library and the seconds spent generating and compiling
    (0.0 when it was cached)."""
    start = time.perf_counter()
    path, compile_time = shared_library(generate_sources(functions, c_files, header), name)
    return load_library(path, c_files), (time.perf_counter() - start) if compile_time else 0.0


def load_library(path, c_files: tuple[str, ...]) -> ctypes.CDLL:
    """The compiled library at ``path`` (of ``c_files`` of ``c/``), loaded once, its exports typed."""
    libraries = current().libraries
    lib = libraries.get(path)
    if lib is None:
        lib = ctypes.CDLL(str(path))
        for symbol in (name for file in c_files for name in _EXPORTS[file]):
            function = getattr(lib, symbol)  # cached on the library (lib[symbol] would be a new object)
            function.argtypes = _SIGNATURES[symbol]
            function.restype = _RESTYPES.get(symbol, ctypes.c_int)
        libraries[path] = lib
    return lib


class PipelineStep:
    """``control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record)``, one call a step.

    The compiled call goes through buffers made once (inputs copied in, results copied out), so
    that a step costs one ctypes call with raw pointers rather than ten array conversions."""

    def __init__(self, pipeline, backend: str = "compiled"):
        self._lib = self._ws = None  # first: __del__ runs even when what follows raises
        self.control = control = pipeline.control_function
        self.backend = resolve_backend(backend)
        self.build_time_s = 0.0
        self.n, self.state_size, self.n_record = control.size1_in(1), control.size1_in(3), control.size1_out(2)
        self.reference = reference_layout(self.n)
        self._given = np.zeros(self.reference.size)
        self._lib = self._ws = None
        if self.backend == "compiled":
            self._lib, self.build_time_s = compile_functions(
                [control], ("step.c",), "pipeline", pipeline_header(pipeline)
            )
            self._ws = self._lib.tarek_control_new()
            if not self._ws:
                raise BuildError("could not allocate the compiled pipeline's work memory")
            n, nx = self.n, max(1, self.state_size)
            self._buffers = [np.zeros(size) for size in (n, n, nx, self.reference.size, n, nx, self.n_record)]
            self._pointers = [b.ctypes.data for b in self._buffers]
            self._p: np.ndarray | None = None
            self._p_pointer = 0

    def __call__(self, t: float, q_meas, v_meas, x, p, reference):
        if self._lib is None:
            return tuple(np.asarray(r, float).ravel() for r in self.control(t, q_meas, v_meas, x, p, reference))
        q_buf, v_buf, x_buf, ref_buf, tau, x_next, record = self._buffers
        q_buf[:] = q_meas
        v_buf[:] = v_meas
        x_buf[: self.state_size] = x
        ref_buf[:] = reference
        if p is not self._p:  # the layout's vector is rebuilt only when a parameter changes
            self._p, self._p_pointer = p, np.ascontiguousarray(p, dtype=float).ctypes.data
        pq, pv, px, pr, ptau, pxn, prec = self._pointers
        if self._lib.tarek_control(self._ws, float(t), pq, pv, px, self._p_pointer, pr, ptau, pxn, prec):
            raise BuildError("the compiled pipeline step failed to evaluate")
        return tau.copy(), x_next[: self.state_size].copy(), record.copy()

    def advance(self, context, t: float, q_meas, v_meas, reference=None) -> np.ndarray:
        """One step of the run ``context`` (its state and record replaced): the torque.
        ``reference``: ``(q_ref, v_ref, a_ref)`` or ``None`` for the trajectory at ``t``."""
        given, R = self._given, self.reference
        if reference is None:
            given[:] = 0.0  # use = 0: the trajectory
        else:
            given[R.offset("use")] = 1.0
            for name, values in zip(("q_ref", "v_ref", "a_ref"), reference, strict=True):
                given[R.slice(name)] = np.asarray(values, float).ravel()
        q_meas = np.ascontiguousarray(q_meas, dtype=float)
        v_meas = np.zeros(self.n) if v_meas is None else np.ascontiguousarray(v_meas, dtype=float)
        tau, context.state, context.record = self(
            float(t), q_meas, v_meas, context.state, context.parameters.vector(), given
        )
        return tau

    def __del__(self):
        if self._lib is not None and self._ws:
            self._lib.tarek_control_free(self._ws)
            self._ws = None


class PlantStep:
    """The plant's RK4 steps over an interval, holding tau (``Plant.advance``)."""

    def __init__(self, plant, backend: str = "compiled"):
        self.plant = plant
        self.terms, self.step = plant.step_functions()
        self.backend = resolve_backend(backend)
        self.starts, self.pis, self.disturbances = plant.segments()
        self.plant_p = plant.step_parameters()
        self._lib = None
        self._segment_terms: dict[int, np.ndarray] = {}  # the vm's parameter terms by segment
        if self.backend == "compiled":
            functions = [self.terms, self.step]
            header = plant_header(plant, *functions)
            self._lib, _ = compile_functions(functions, ("advance.c",), "plant", header)
            self._segments, self._segment_arrays = segments_struct(
                self.starts, self.pis, self.disturbances, self.plant_p
            )

    def __call__(self, q, v, tau, first_step: int, steps: int):
        q, v = np.array(q, float), np.array(v, float)
        tau = np.ascontiguousarray(tau, dtype=float)
        if self._lib is not None:
            if self._lib.tarek_advance(q, v, tau, first_step, steps, ctypes.byref(self._segments)):
                raise BuildError("the compiled plant step failed to evaluate")
            return q, v
        for step in range(first_step, first_step + steps):
            segment = int(np.searchsorted(self.starts, step, side="right")) - 1
            parameters = (self.pis[segment], self.plant_p, self.disturbances[segment])
            if segment not in self._segment_terms:
                self._segment_terms[segment] = np.asarray(self.terms(*parameters), float).ravel()
            results = self.step(q, v, tau, *parameters, self._segment_terms[segment])
            q, v = (np.asarray(r, float).ravel() for r in results)
        return q, v


def segments_struct(
    starts: np.ndarray, pis: np.ndarray, disturbances: np.ndarray, plant_p: np.ndarray
) -> tuple[ctypes.Structure, list[np.ndarray]]:
    """The C ``tarek_plant_segments`` of a plant's event segments (``Plant.segments``) and step
    parameters, and the arrays it points into (the caller keeps them alive while it is used)."""
    arrays = [
        np.ascontiguousarray(a, dtype=dtype)
        for a, dtype in ((starts, np.int64), (pis, float), (disturbances, float), (plant_p, float))
    ]
    return _PlantSegments(len(starts), *(a.ctypes.data for a in arrays)), arrays


def run_arguments(args: ctypes.Structure, pipeline, plant, context, q0, v0, max_error: float) -> list[np.ndarray]:
    """Fill what a run's ``tarek_run_args`` ``args`` holds for the whole run (the period, the plant
    steps per control step, the divergence limit, the pipeline's parameters and state from
    ``context``, the initial q and v, the plant's segments) and return the arrays it points into
    (the caller keeps them alive while it is used; q, v and x are written back at the end)."""
    q, v = np.array(q0, float), np.array(v0, float)
    x = np.array(context.state, float)
    p = np.ascontiguousarray(context.parameters.vector(), dtype=float)
    starts, pis, disturbances = plant.segments()
    args.plant, arrays = segments_struct(starts, pis, disturbances, plant.step_parameters())
    args.k0, args.steps, args.substeps = 0, 0, int(round(pipeline.dt / plant.dt))
    args.T, args.max_error = pipeline.dt, max_error
    args.p, args.q, args.v = p.ctypes.data, q.ctypes.data, v.ctypes.data
    args.x = x.ctypes.data if x.size else None
    return [q, v, x, p, *arrays]


#: control steps per generated call without a progress bar: Ctrl-C is seen between calls (a
#: Panda EKF + SMFC step takes about 50 us: under a second), one call for most runs of a sweep
CHUNK_STEPS = 10_000


class ClosedLoop:
    """The compiled closed loop of ``pipeline`` and ``plant`` (the vm backend steps the
    pipeline's and the plant's steppers from :func:`tarek.simulation.simulate.simulate`'s Python loop).

    ``build_time_s`` is the code generation plus compilation spent building it (0 when the
    library was cached). The build context keeps loop libraries by the pipeline's generated code
    and the plant's structure (its model's dynamics and which limits it has), so runs on plants
    that differ only in their numbers (a sweep) generate no code again.
    """

    def __init__(self, pipeline, plant, engine=None):
        self.pipeline, self.plant, self.engine = pipeline, plant, engine
        self.n = pipeline.n
        self.record = pipeline.record_layout
        self.row = loop_row_layout(self.n)
        #: the engine's run state of the last :meth:`run` (a MuJoCo plant's data and clipping counts)
        self.engine_run = None
        loops = current().loops
        if engine is None:
            from tarek.codegen.dynamics import Dynamics

            key = (pipeline.code_key, Dynamics.of(plant.robot).key, plant.structure)
        else:
            key = (pipeline.code_key, engine.c_file, plant.structure)
        if key in loops:
            self._lib, self.build_time_s = loops[key], 0.0
        elif engine is None:
            functions = loop_functions(pipeline, plant)
            self._lib, self.build_time_s = compile_functions(
                functions, LOOP_FILES, "loop", loop_header(pipeline, plant, functions)
            )
            loops[key] = self._lib
        else:  # an engine's C file in place of the generated plant step (advance.c)
            start = time.perf_counter()
            path, compiled = shared_library(loop_sources(pipeline, plant, engine), "loop", flags=tuple(engine.flags()))
            self._lib = load_library(path, ("step.c", engine.c_file, "driver.c"))
            self.build_time_s = time.perf_counter() - start if compiled else 0.0
            loops[key] = self._lib

    def run(
        self,
        steps: int,
        q0,
        v0,
        noise: np.ndarray,
        max_error: float,
        progress: bool = False,
        context=None,
        interruptible: bool = False,
    ) -> tuple[int, np.ndarray, np.ndarray, RunStatus, int, float]:
        """Run ``steps`` control steps from (q0, v0) and the pipeline state and parameters of
        ``context`` (default a fresh one; it is not changed). The steps run in chunks (one
        generated call each, at most :data:`CHUNK_STEPS` or a fiftieth of the run with a progress
        bar); ``interruptible``: Ctrl-C ends the run after the chunk that runs, with the rows so far
        and the status ``INTERRUPTED``, instead of raising KeyboardInterrupt.

        ``noise``: (steps, noise layout) measurement noise. Returns ``(rows, state_rows,
        control_rows, status, joint, wall_s)``: rows written, (rows, loop_row layout) and
        (rows, record layout) arrays, how the run ended and the 0-based joint of a divergence.
        """
        context = self.pipeline.new_context() if context is None else context
        noise = np.ascontiguousarray(noise, dtype=float)
        state_rows = np.empty((steps, self.row.size))
        control_rows = np.empty((steps, self.record.size))
        args = _RunArgs()
        arrays = run_arguments(args, self.pipeline, self.plant, context, q0, v0, max_error)
        engine_args, engine_arrays = (None, []) if self.engine is None else self.engine.arguments()
        with interrupt_requested(interruptible) as stop:  # before the bar: a Ctrl-C once it shows stops the loop
            bar = progress_bar(steps, progress, leave=False)
            chunk = CHUNK_STEPS if bar is None else max(1, steps // 50)
            done, status, joint = 0, RunStatus.OK, 0
            start = time.perf_counter()
            while done < steps and status is RunStatus.OK:
                count = min(chunk, steps - done)
                args.k0, args.steps = done, count
                args.noise = noise[done:].ctypes.data
                args.rec_state, args.rec_control = state_rows[done:].ctypes.data, control_rows[done:].ctypes.data
                failed = (
                    self._lib.tarek_run(ctypes.byref(args))
                    if engine_args is None
                    else self._lib.tarek_mujoco_run(ctypes.byref(args), ctypes.addressof(engine_args))
                )
                if failed == 2:
                    raise BuildError("the compiled loop was built for another MuJoCo than the one loaded")
                if failed:
                    raise BuildError("the compiled loop failed to evaluate a generated function")
                status, joint = RunStatus(args.status), int(args.joint)
                done += int(args.rows)
                if bar is not None:
                    bar.update(int(args.rows))
                if stop[0] and status is RunStatus.OK and done < steps:
                    status = RunStatus.INTERRUPTED
        wall = time.perf_counter() - start
        if self.engine is not None:
            self.engine_run = self.engine.finish(engine_args, engine_arrays)
        del arrays, engine_arrays  # the structs pointed into them until here
        if bar is not None:
            bar.close()
        return done, state_rows[:done], control_rows[:done], status, joint, wall
