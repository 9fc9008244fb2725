"""The closed loop as generated code: one call into a small C driver runs a whole simulation.

:class:`ClosedLoop` takes a pipeline and a plant (each declares its own symbolic law, see
``Pipeline.symbolic_function`` and ``Plant.symbolic_function``), generates C for both with
CasADi, compiles it with ``c/driver.c`` (cached by content hash, :mod:`tarek.codegen.compiler`)
and runs the loop of :mod:`tarek.simulate`'s step order in C, writing every row into NumPy
buffers. Every number a run may vary is a runtime parameter: the pipeline's slots
(``ClosedLoop.parameters``: gains, the controller model's inertias and friction, the
trajectory's numbers, the torque limit), the plant's inertias per event segment and friction,
the initial state and the noise.

``backend="vm"`` evaluates the same CasADi functions in CasADi's virtual machine from a Python
loop with the same step order (no compiler needed, much slower).
"""

from __future__ import annotations

import ctypes
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import BuildError
from .compiler import c_compiler, shared_library

__all__ = ["ClosedLoop", "BACKENDS"]

BACKENDS = ("compiled", "vm")
_DRIVER = Path(__file__).parent / "c" / "driver.c"
_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lp = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
_libraries: dict[Path, ctypes.CDLL] = {}


class ClosedLoop:
    """The generated closed loop of ``pipeline`` and ``plant``.

    ``build_time_s`` is the code generation plus compilation spent building it (0 when the
    library was cached).
    """

    def __init__(self, pipeline, plant, backend: str = "compiled"):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        if backend == "compiled" and c_compiler() is None:
            backend = _without_compiler()
        self.pipeline, self.plant = pipeline, plant
        self.n = pipeline.n
        start = time.perf_counter()
        self.parameters = pipeline.parameter_layout()
        self.control = pipeline.symbolic_function(self.parameters)
        self.plant_step = plant.symbolic_function()
        self.n_record = self.control.size1_out(2)
        self.state_size = pipeline.state_size
        self.backend = backend
        self.build_time_s = 0.0
        self._lib = None
        if backend == "compiled":
            sources = self._generate()
            path, compile_time = shared_library(sources)
            self.build_time_s = (time.perf_counter() - start) if compile_time else 0.0
            self._lib = _load(path)

    def _generate(self) -> dict[str, str]:
        gen = ca.CodeGenerator("loop.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"})
        gen.add(self.control)
        gen.add(self.plant_step)
        return {"loop.c": _faster_dense_products(gen.dump()), "loop.h": _header(gen), "driver.c": _DRIVER.read_text()}

    # ------------------------------------------------------------------ running
    def run(self, steps: int, q0, v0, noise: np.ndarray, max_error: float, progress: bool = False):
        """Run ``steps`` control steps from (q0, v0) with the initial controller state.

        ``noise``: (steps, 2n) measurement noise (q then v). Returns ``(rows, state_rows,
        control_rows, status, joint, wall_s)``: rows written, (rows, 4n) q, v, q_meas, v_meas,
        (rows, n_record) q_ref, v_ref, tau, signals; status 0 ok, 1/2/3 q/v/tau not finite,
        4 error limit, with the 0-based joint of a divergence.
        """
        n = self.n
        q, v = np.array(q0, float), np.array(v0, float)
        x = self.pipeline.initial_state_vector().astype(float)
        noise = np.ascontiguousarray(noise, dtype=float)
        state_rows = np.empty((steps, 4 * n))
        control_rows = np.empty((steps, self.n_record))
        p = self.parameters.vector()
        plant_p = self.plant.symbolic_parameters()
        starts, pis, disturbances = self.plant.segments()
        T, substeps = self.pipeline.dt, int(round(self.pipeline.dt / self.plant.h))
        bar = _progress(steps, progress)
        chunk = steps if bar is None else max(1, steps // 50)
        done, status, joint = 0, 0, 0
        start = time.perf_counter()
        while done < steps and status == 0:
            count = min(chunk, steps - done)
            sl = slice(done, done + count)
            if self._lib is not None:
                info = np.zeros(3, dtype=np.int64)
                failed = self._lib.tarek_run(
                    n, self.state_size, self.n_record, pis.shape[1], done, count, substeps, T, p, plant_p,
                    q, v, x, noise[sl], len(starts), starts, pis, disturbances, max_error,
                    state_rows[sl], control_rows[sl], info,
                )
                if failed:
                    raise BuildError("the compiled loop failed to evaluate a generated function")
                written, status, joint = int(info[0]), int(info[1]), int(info[2])
            else:
                written, status, joint, q, v, x = self._run_vm(done, count, substeps, T, p, plant_p, q, v, x,
                                                               noise[sl], starts, pis, disturbances, max_error,
                                                               state_rows[sl], control_rows[sl])
            done += written
            if bar is not None:
                bar.update(written)
        wall = time.perf_counter() - start
        if bar is not None:
            bar.close()
        return done, state_rows[:done], control_rows[:done], status, joint, wall

    def _run_vm(self, k0, steps, substeps, T, p, plant_p, q, v, x, noise, starts, pis, disturbances, max_error,
                state_rows, control_rows):
        """The C driver's loop, written again over CasADi's virtual machine (same order)."""
        n = self.n
        segment, plant_step = 0, k0 * substeps
        for k in range(steps):
            t = (k0 + k) * T
            qm, vm = q + noise[k, :n], v + noise[k, n:]
            tau, x1, record = (np.asarray(r, float).ravel() for r in self.control(t, qm, vm, x, p))
            state_rows[k] = np.concatenate([q, v, qm, vm])
            control_rows[k] = record
            d = q - record[:n]
            if not d @ d <= max_error * max_error:
                for c, vec in enumerate((q, v, tau)):
                    bad = np.flatnonzero(~np.isfinite(vec))
                    if bad.size:
                        return k + 1, c + 1, int(bad[0]), q, v, x
                error = np.abs(d)
                if np.any(error > max_error):
                    return k + 1, 4, int(np.argmax(error)), q, v, x
            x = x1
            for _ in range(substeps):
                while segment + 1 < len(starts) and starts[segment + 1] <= plant_step:
                    segment += 1
                q, v = (np.asarray(r, float).ravel() for r in self.plant_step(q, v, tau + disturbances[segment], pis[segment], plant_p))
                plant_step += 1
        return steps, 0, 0, q, v, x

    def control_step(self, t: float, q_meas, v_meas, x, p=None):
        """One pipeline step (tau, x_next, record) through the same generated function."""
        p = self.parameters.vector() if p is None else p
        if self._lib is None:
            return tuple(np.asarray(r, float).ravel() for r in self.control(t, q_meas, v_meas, x, p))
        tau, x1, record = np.empty(self.n), np.empty(max(1, self.state_size)), np.empty(self.n_record)
        if self._lib.tarek_control(float(t), np.ascontiguousarray(q_meas, float), np.ascontiguousarray(v_meas, float),
                                   np.ascontiguousarray(x, float) if self.state_size else x1, p, tau, x1, record):
            raise BuildError("the compiled control step failed")
        return tau, x1[: self.state_size], record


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
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + "/")
        return Path(tmp, "loop.h").read_text()


def _load(path: Path) -> ctypes.CDLL:
    lib = _libraries.get(path)
    if lib is None:
        lib = ctypes.CDLL(str(path))
        i, ll, d = ctypes.c_int, ctypes.c_longlong, ctypes.c_double
        lib.tarek_run.restype = ctypes.c_int
        lib.tarek_run.argtypes = [i, i, i, i, ll, i, i, d, _dp, _dp, _dp, _dp, _dp, _dp, i, _lp, _dp, _dp, d, _dp, _dp, _lp]
        lib.tarek_control.restype = ctypes.c_int
        lib.tarek_control.argtypes = [d, _dp, _dp, _dp, _dp, _dp, _dp, _dp]
        _libraries[path] = lib
    return lib


def _without_compiler() -> str:
    """The fallback when no C compiler is found: ``vm``, with a one-line notice."""
    print("tarek: no C compiler found: running in CasADi's virtual machine (backend: vm), much slower",
          file=sys.stderr)
    return "vm"


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulating", mininterval=0.5, leave=False)
