"""The pipeline, the plant and the closed loop as generated code.

Each block states its law once, as CasADi expressions (``Pipeline.control_function``,
``Plant.step_function``). This module generates C for them with CasADi, compiles it with the
small hand-written C files of ``c/`` (cached by content hash, :mod:`tarek.codegen.compiler`) and
calls it:

* :class:`ClosedLoop` — a whole simulation in one call (``c/driver.c``: the step order of
  :mod:`tarek.simulate`), every row written into NumPy buffers;
* :class:`PipelineStep` — one pipeline step per call (``Pipeline.step``, the FMU);
* :class:`PlantStep` — the plant's RK4 steps over one interval (``Plant.advance``, the FMU).

Every number a run may vary is a runtime parameter: the pipeline's slots (gains, the controller
model's inertias and friction, the filter's noise and prior, the trajectory's numbers, the
torque limit), the plant's inertias per event segment and friction, the initial state and the
noise. ``backend="vm"`` evaluates the same CasADi functions in CasADi's virtual machine instead
(no compiler needed, much slower): :class:`PipelineStep` and :class:`PlantStep` do, and the
closed loop is then :func:`tarek.simulate.simulate`'s Python loop over them.
"""

from __future__ import annotations

import ctypes
import sys
import tempfile
import time
import weakref
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import BuildError
from .compiler import c_compiler, provided_libraries, shared_library

__all__ = [
    "ClosedLoop",
    "PipelineStep",
    "PlantStep",
    "BACKENDS",
    "LOOP_FILES",
    "generate_sources",
    "loop_sources",
]

BACKENDS = ("compiled", "vm")
_C = Path(__file__).parent / "c"
_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lp = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
_i, _ll, _d, _vp = ctypes.c_int, ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p
_SIGNATURES = {
    "tarek_run": [_i, _i, _i, _i, _ll, _i, _i, _d, _dp, _dp, _dp, _dp, _dp, _dp, _i, _lp, _dp, _dp, _d, _dp, _dp, _lp],
    "tarek_control": [_vp, _d, _vp, _vp, _vp, _vp, _vp, _vp, _vp, _vp],  # raw pointers (PipelineStep's buffers)
    "tarek_control_new": [],
    "tarek_control_free": [_vp],
    "tarek_advance": [_i, _i, _dp, _dp, _dp, _ll, _i, _i, _lp, _dp, _dp, _dp],
}
#: the functions each C file of ``c/`` exports
_EXPORTS = {
    "step.c": ("tarek_control", "tarek_control_new", "tarek_control_free"),
    "advance.c": ("tarek_advance",),
    "driver.c": ("tarek_run",),
}
_RESTYPES = {"tarek_control_new": _vp, "tarek_control_free": None}
LOOP_FILES = ("step.c", "advance.c", "driver.c")
_libraries: dict[Path, ctypes.CDLL] = {}
_loops: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # pipeline -> {plant structure: library}


def resolve_backend(backend: str) -> str:
    """``backend``, or ``vm`` with a one-line notice when ``compiled`` is asked and there is neither a
    C compiler nor a library compiled elsewhere (a sweep's worker has those)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "compiled" and c_compiler() is None and not provided_libraries():
        print(
            "tarek: no C compiler found: running in CasADi's virtual machine (backend: vm), much slower",
            file=sys.stderr,
        )
        return "vm"
    return backend


def compile_functions(functions: list[ca.Function], c_files: tuple[str, ...], name: str) -> tuple[ctypes.CDLL, float]:
    """Generate C for ``functions``, compile it with ``c_files`` of ``c/`` and load it; returns the
    library and the seconds spent generating and compiling (0.0 when it was cached)."""
    start = time.perf_counter()
    path, compile_time = shared_library(generate_sources(functions, c_files), name)
    lib = _libraries.get(path)
    if lib is None:
        lib = ctypes.CDLL(str(path))
        for symbol in (name for file in c_files for name in _EXPORTS[file]):
            function = getattr(lib, symbol)  # cached on the library (lib[symbol] would be a new object)
            function.argtypes = _SIGNATURES[symbol]
            function.restype = _RESTYPES.get(symbol, _i)
        _libraries[path] = lib
    return lib, (time.perf_counter() - start) if compile_time else 0.0


def _loop_functions(pipeline, plant) -> list[ca.Function]:
    return [pipeline.control_function, plant.step_function()]


def loop_sources(pipeline, plant) -> dict[str, str]:
    """The C of the closed loop of ``pipeline`` and ``plant`` (what :class:`ClosedLoop` compiles)."""
    return generate_sources(_loop_functions(pipeline, plant), LOOP_FILES)


def generate_sources(functions: list[ca.Function], c_files: tuple[str, ...]) -> dict[str, str]:
    """The C of ``functions`` (``generated.c``, ``generated.h``) with ``workspace.h`` and ``c_files`` of ``c/``."""
    gen = ca.CodeGenerator("generated.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"})
    for f in functions:
        gen.add(f)
    sources = {
        "generated.c": _faster_dense_products(gen.dump()),
        "generated.h": _header(gen),
        "workspace.h": (_C / "workspace.h").read_text(),
    }
    sources.update({file: (_C / file).read_text() for file in c_files})
    return sources


class PipelineStep:
    """``control(t, q_meas, v_meas, x, p, reference) -> (tau, x_next, record)``, one call a step.

    The compiled call goes through buffers made once (inputs copied in, results copied out), so
    that a step costs one ctypes call with raw pointers rather than ten array conversions."""

    def __init__(self, control: ca.Function, backend: str = "compiled"):
        self.control = control
        self.backend = resolve_backend(backend)
        self.build_time_s = 0.0
        self.n, self.state_size, self.n_record = control.size1_in(1), control.size1_in(3), control.size1_out(2)
        self._lib = self._ws = None
        if self.backend == "compiled":
            self._lib, self.build_time_s = compile_functions([control], ("step.c",), "pipeline")
            self._ws = self._lib.tarek_control_new()
            if not self._ws:
                raise BuildError("could not allocate the compiled pipeline's work memory")
            n, nx = self.n, max(1, self.state_size)
            self._buffers = [np.zeros(size) for size in (n, n, nx, 3 * n + 1, n, nx, self.n_record)]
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

    def __del__(self):
        if self._lib is not None and self._ws:
            self._lib.tarek_control_free(self._ws)
            self._ws = None


class PlantStep:
    """The plant's RK4 steps over an interval, holding tau (``Plant.advance``)."""

    def __init__(self, plant, backend: str = "compiled"):
        self.plant = plant
        self.step = plant.step_function()
        self.backend = resolve_backend(backend)
        self.starts, self.pis, self.disturbances = plant.segments()
        self.plant_p = plant.step_parameters()
        self._lib = None
        if self.backend == "compiled":
            self._lib, _ = compile_functions([self.step], ("advance.c",), "plant")

    def __call__(self, q, v, tau, first_step: int, steps: int):
        q, v = np.array(q, float), np.array(v, float)
        tau = np.ascontiguousarray(tau, dtype=float)
        if self._lib is not None:
            if self._lib.tarek_advance(
                q.size,
                self.pis.shape[1],
                q,
                v,
                tau,
                first_step,
                steps,
                len(self.starts),
                self.starts,
                self.pis,
                self.disturbances,
                self.plant_p,
            ):
                raise BuildError("the compiled plant step failed to evaluate")
            return q, v
        for step in range(first_step, first_step + steps):
            segment = int(np.searchsorted(self.starts, step, side="right")) - 1
            q, v = (
                np.asarray(r, float).ravel()
                for r in self.step(q, v, tau + self.disturbances[segment], self.pis[segment], self.plant_p)
            )
        return q, v


class ClosedLoop:
    """The compiled closed loop of ``pipeline`` and ``plant`` (the vm backend steps
    ``Pipeline.step`` and ``Plant.advance`` from :func:`tarek.simulate.simulate`'s Python loop).

    ``build_time_s`` is the code generation plus compilation spent building it (0 when the
    library was cached). A pipeline keeps its loop libraries per plant structure, so runs of
    one pipeline on plants that differ only in their numbers (a sweep) generate no code again.
    """

    def __init__(self, pipeline, plant):
        from .dynamics import Dynamics

        self.pipeline, self.plant = pipeline, plant
        self.n = pipeline.n
        self.n_record = pipeline.control_function.size1_out(2)
        self.state_size = pipeline.state_size
        loops = _loops.setdefault(pipeline, {})
        structure = Dynamics.of(plant.robot).key
        if structure in loops:
            self._lib, self.build_time_s = loops[structure], 0.0
        else:
            self._lib, self.build_time_s = compile_functions(_loop_functions(pipeline, plant), LOOP_FILES, "loop")
            loops[structure] = self._lib

    def run(
        self, steps: int, q0, v0, noise: np.ndarray, max_error: float, progress: bool = False
    ) -> tuple[int, np.ndarray, np.ndarray, int, int, float]:
        """Run ``steps`` control steps from (q0, v0) and the pipeline's initial state.

        ``noise``: (steps, 2n) measurement noise (q then v). Returns ``(rows, state_rows,
        control_rows, status, joint, wall_s)``: rows written, (rows, 4n) q, v, q_meas, v_meas,
        (rows, n_record) q_ref, v_ref, tau, signals; status 0 ok, 1/2/3 q/v/tau not finite,
        4 error limit, with the 0-based joint of a divergence.
        """
        n = self.n
        q, v = np.array(q0, float), np.array(v0, float)
        x = self.pipeline.initial_state_vector()
        noise = np.ascontiguousarray(noise, dtype=float)
        state_rows = np.empty((steps, 4 * n))
        control_rows = np.empty((steps, self.n_record))
        p = self.pipeline.parameters.vector()
        plant_p = self.plant.step_parameters()
        starts, pis, disturbances = self.plant.segments()
        T, substeps = self.pipeline.dt, int(round(self.pipeline.dt / self.plant.h))
        bar = _progress(steps, progress)
        chunk = steps if bar is None else max(1, steps // 50)
        done, status, joint = 0, 0, 0
        start = time.perf_counter()
        while done < steps and status == 0:
            count = min(chunk, steps - done)
            sl = slice(done, done + count)
            info = np.zeros(3, dtype=np.int64)
            failed = self._lib.tarek_run(
                n,
                self.state_size,
                self.n_record,
                pis.shape[1],
                done,
                count,
                substeps,
                T,
                p,
                plant_p,
                q,
                v,
                x,
                noise[sl],
                len(starts),
                starts,
                pis,
                disturbances,
                max_error,
                state_rows[sl],
                control_rows[sl],
                info,
            )
            if failed:
                raise BuildError("the compiled loop failed to evaluate a generated function")
            written, status, joint = int(info[0]), int(info[1]), int(info[2])
            done += written
            if bar is not None:
                bar.update(written)
        wall = time.perf_counter() - start
        if bar is not None:
            bar.close()
        return done, state_rows[:done], control_rows[:done], status, joint, wall


_DENSE_PRODUCT = """void casadi_mtimes_dense(const casadi_real* x, casadi_int nrow_x, casadi_int ncol_x,
    const casadi_real* y, casadi_int ncol_y, casadi_real* z, casadi_int tr) {
  casadi_int i, j, k;
  if (tr) {"""
_DENSE_PRODUCT_FAST = """void casadi_mtimes_dense(const casadi_real* restrict x, casadi_int nrow_x, casadi_int ncol_x,
    const casadi_real* restrict y, casadi_int ncol_y, casadi_real* restrict z, casadi_int tr) {
  casadi_int i, j, k;
  if (!tr) { /* tarek: column order (i, k, j), the same sum order for every entry of z */
    for (i=0; i<ncol_y; ++i) {
      for (k=0; k<ncol_x; ++k) {
        casadi_real yk = y[k + i*ncol_x];
        for (j=0; j<nrow_x; ++j) z[j + i*nrow_x] += x[j + k*nrow_x] * yk;
      }
    }
    return;
  }
  if (tr) {"""


def _faster_dense_products(code: str) -> str:
    """CasADi's dense product runs its inner loop along a row of x with z re-stored at every
    step (z may alias x and y for the compiler); for the Panda filters' 57 x 57 products that
    loop was 80 % of a step. The same products in column order with ``restrict``: every entry
    of z sums the same terms in the same order, so results are unchanged."""
    if _DENSE_PRODUCT not in code:
        return code
    return code.replace(_DENSE_PRODUCT, _DENSE_PRODUCT_FAST)


def _header(gen: ca.CodeGenerator) -> str:
    """The generated header (CasADi writes it next to the C file only through generate())."""
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + "/")
        return Path(tmp, "generated.h").read_text()


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulating", mininterval=0.5, leave=False)
