"""tarek export-controller: the exported real-time block is C99 and warning-clean, calls no
allocator, printf or file function (nm -u), allocates nothing over 10^5 steps (an LD_PRELOAD
counter), keeps all its state in the caller's block (two interleaved blocks), refuses
out-of-range tunables whole, holds the last good torque on a non-finite input, and, stepped by
the compiled loop's own driver against the compiled plant, reproduces ``tarek run`` bit for bit."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tarek.codegen.compiler import FLAGS, c_compiler
from tarek.codegen.sources import loop_sources
from tarek.config.build import load_experiment
from tarek.deploy import export_controller
from tarek.deploy.export import BUILD_FLAGS, CHECK_FLAGS
from tarek.errors import ConfigError

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")

CC = c_compiler() or "cc"
#: what a real-time step must not call
FORBIDDEN = re.compile(
    r"^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|"
    r"v?f?s?n?printf|puts|putchar|fputs|fputc|perror|pthread_\w+|"
    r"f?open(64)?|fclose|fread|fwrite|fflush|read|write|close|syslog|mmap|sbrk|brk)$"
)


def _run(cmd, **kwargs):
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, done.stderr + done.stdout
    return done.stdout


@pytest.fixture(scope="module")
def ch7(tmp_path_factory) -> Path:
    return export_controller("configs/ch7_smfc.yaml", tmp_path_factory.mktemp("ch7") / "ch7_smfc")


@pytest.fixture(scope="module")
def ch9(tmp_path_factory) -> Path:
    return export_controller("configs/ch9_tarek.yaml", tmp_path_factory.mktemp("ch9") / "ch9_tarek")


def _objects(folder: Path, tmp: Path, compiler: str, flags) -> list[Path]:
    objects = []
    for source in ("block.c", "generated.c"):
        obj = tmp / f"{compiler.replace('/', '_')}_{source}.o"
        _run(
            [
                compiler,
                *flags,
                f"-I{folder / 'include'}",
                f"-I{folder / 'src'}",
                "-c",
                folder / "src" / source,
                "-o",
                obj,
            ]
        )
        objects.append(obj)
    return objects


def _undefined(obj: Path) -> set[str]:
    return {line.split()[-1] for line in _run(["nm", "-u", obj]).splitlines() if line.strip()}


def _clang() -> str | None:
    """clang on PATH, else the newest of Debian's versioned clang-NN; None: none installed."""
    if shutil.which("clang"):
        return "clang"
    found = []
    for folder in os.environ.get("PATH", "").split(os.pathsep):
        if Path(folder).is_dir():
            found += [(int(m[1]), m[0]) for f in os.listdir(folder) if (m := re.fullmatch(r"clang-(\d+)", f))]
    return max(found)[1] if found else None


@pytest.mark.parametrize("family", ["gcc", "clang"])
@pytest.mark.parametrize("which", ["ch7", "ch9"])
def test_c99_warning_clean_and_no_forbidden_symbols(which, family, request, tmp_path):
    if family == "gcc":
        compilers = [CC] + (["gcc"] if shutil.which("gcc") and CC != "gcc" else [])
    else:
        clang = _clang()
        if clang is None:
            pytest.skip("no clang or clang-NN on PATH (tests/run.sh installs Debian's clang as root)")
        compilers = [clang]
    folder = request.getfixturevalue(which)
    for compiler in compilers:
        for obj in _objects(folder, tmp_path, compiler, [*CHECK_FLAGS, "-O2"]):
            undefined = _undefined(obj)
            assert not {s for s in undefined if FORBIDDEN.match(s)}, (compiler, obj.name, undefined)
    # the check can fail: the bench's object, which prints, is caught
    bench = tmp_path / "bench.o"
    _run([CC, "-O2", f"-I{folder / 'include'}", "-c", folder / "bench" / "bench.c", "-o", bench])
    assert any(FORBIDDEN.match(s) for s in _undefined(bench))


_STEPPER = r"""
#include <stdio.h>
#include <string.h>
#include <math.h>
#include "NAME.h"
/* inputs: the arm a little off the block's own trajectory (each measurement the last reference) */
static void inputs_of(const NAME_outputs *y, long k, double shift, NAME_inputs *u) {
  memset(u, 0, sizeof *u);
  for (int i = 0; i < (int)(sizeof u->q_meas / sizeof u->q_meas[0]); ++i) {
    u->q_meas[i] = y->q_ref[i] + shift * sin(0.01 * (double)k + i);
    u->v_meas[i] = y->v_ref[i];
  }
}
"""

_ALLOC_COUNTER = r"""
#define _GNU_SOURCE
#include <stddef.h>
extern void *__libc_malloc(size_t), *__libc_calloc(size_t, size_t), *__libc_realloc(void *, size_t);
extern void __libc_free(void *);
static int counting; static long count;
void count_allocations(int on) { counting = on; }
long allocations(void) { return count; }
void *malloc(size_t n) { if (counting) ++count; return __libc_malloc(n); }
void *calloc(size_t n, size_t m) { if (counting) ++count; return __libc_calloc(n, m); }
void *realloc(void *p, size_t n) { if (counting) ++count; return __libc_realloc(p, n); }
void free(void *p) { if (counting && p) ++count; __libc_free(p); }
"""

_ALLOC_MAIN = r"""
#include <dlfcn.h>
#include <stdlib.h>
int main(void) {
  void (*count_allocations)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "count_allocations");
  long (*allocations)(void) = (long (*)(void))dlsym(RTLD_DEFAULT, "allocations");
  if (!count_allocations || !allocations) { printf("no counter\n"); return 1; }
  static NAME_block b; NAME_inputs u; NAME_outputs y; memset(&y, 0, sizeof y);
  NAME_startup(&b);
  count_allocations(1);
  char *volatile probe = malloc(8); /* the counter counts: 2 (malloc and free) */
  free(probe);
  count_allocations(0);
  long control = allocations();
  inputs_of(&y, 0, 1e-3, &u);
  NAME_reinit(&b, &u);
  count_allocations(1);
  for (long k = 0; k < 100000; ++k) { inputs_of(&y, k, 1e-3, &u); NAME_do_step(&b, &u, &y); }
  count_allocations(0);
  printf("%ld %ld %.17g\n", control, allocations() - control, y.tau[0]);
  return 0;
}
"""


def _program(folder: Path, tmp: Path, body: str, name: str, extra=()) -> Path:
    block = json.loads((folder / "manifest.json").read_text())["name"]
    source = tmp / f"{name}.c"
    source.write_text((_STEPPER + body).replace("NAME", block))
    exe = tmp / name
    objects = _objects(folder, tmp, CC, BUILD_FLAGS)
    _run([CC, *BUILD_FLAGS, f"-I{folder / 'include'}", source, *objects, "-o", exe, "-lm", *extra])
    return exe


@pytest.mark.parametrize("which", ["ch7", "ch9"])
def test_no_allocation_over_1e5_steps(which, request, tmp_path):
    folder = request.getfixturevalue(which)
    counter = tmp_path / "counter.so"
    (tmp_path / "counter.c").write_text(_ALLOC_COUNTER)
    _run([CC, "-shared", "-fPIC", "-O2", tmp_path / "counter.c", "-o", counter])
    exe = _program(folder, tmp_path, _ALLOC_MAIN, "alloc", ["-ldl"])
    control, during, tau = _run([exe], env={"LD_PRELOAD": str(counter)}).split()
    assert int(control) == 2  # the interposer sees the program's own malloc and free
    assert int(during) == 0
    assert np.isfinite(float(tau))


_TWO_BLOCKS = r"""
static void run(NAME_block *b, double shift, long steps, NAME_outputs *y) {
  NAME_inputs u; memset(y, 0, sizeof *y);
  NAME_startup(b); inputs_of(y, 0, shift, &u); NAME_reinit(b, &u);
  for (long k = 0; k < steps; ++k) { inputs_of(y, k, shift, &u); NAME_do_step(b, &u, y); }
}
int main(void) {
  static NAME_block a, b, alone_a, alone_b;
  NAME_outputs ya, yb, y1, y2; NAME_inputs ua, ub;
  run(&alone_a, 1e-3, 3000, &y1);
  run(&alone_b, -2e-3, 3000, &y2);
  memset(&ya, 0, sizeof ya); memset(&yb, 0, sizeof yb);
  NAME_startup(&a); NAME_startup(&b);
  inputs_of(&ya, 0, 1e-3, &ua); NAME_reinit(&a, &ua);
  inputs_of(&yb, 0, -2e-3, &ub); NAME_reinit(&b, &ub);
  for (long k = 0; k < 3000; ++k) {
    inputs_of(&ya, k, 1e-3, &ua); NAME_do_step(&a, &ua, &ya);
    inputs_of(&yb, k, -2e-3, &ub); NAME_do_step(&b, &ub, &yb);
  }
  printf("%d %d %d\n", memcmp(&ya, &y1, sizeof ya) == 0, memcmp(&yb, &y2, sizeof yb) == 0,
         memcmp(&y1, &y2, sizeof y1) != 0);
  return 0;
}
"""


@pytest.mark.parametrize("which", ["ch7", "ch9"])
def test_two_blocks_interleaved_are_independent(which, request, tmp_path):
    folder = request.getfixturevalue(which)
    exe = _program(folder, tmp_path, _TWO_BLOCKS, "two")
    # each interleaved block equals itself run alone, and the two runs differ (the test can fail)
    assert _run([exe]).split() == ["1", "1", "1"]


class _Block:
    """The exported library through ctypes, its structs as raw bytes at the manifest's offsets."""

    def __init__(self, folder: Path, tmp: Path):
        self.m = json.loads((folder / "manifest.json").read_text())
        lib = tmp / "block.so"
        offset = tmp / "x_offset.c"  # where the state x lies in the block, from the compiler
        offset.write_text(
            f'#include <stddef.h>\n#include "{self.m["name"]}.h"\n'
            f"size_t block_x_offset(void) {{ return offsetof({self.m['name']}_block, x); }}\n"
            f"size_t use_reference_offset(void) {{ return offsetof({self.m['name']}_inputs, use_reference); }}\n"
        )
        sources = [folder / "src" / "block.c", folder / "src" / "generated.c", offset]
        _run(
            [
                CC,
                *BUILD_FLAGS,
                "-shared",
                "-fPIC",
                f"-I{folder / 'include'}",
                f"-I{folder / 'src'}",
                *sources,
                "-o",
                lib,
                "-lm",
            ]
        )
        self.lib = ctypes.CDLL(str(lib))
        self.lib.block_x_offset.restype = self.lib.use_reference_offset.restype = ctypes.c_size_t
        size = self.m["sizeof"]
        self.block = ctypes.create_string_buffer(size["block"])
        self.u = ctypes.create_string_buffer(size["inputs"])
        self.y = ctypes.create_string_buffer(size["outputs"])
        self.name = self.m["name"]
        assert self.call("startup", self.block) == 0

    def call(self, what, *args):
        return getattr(self.lib, f"{self.name}_{what}")(*args)

    def state(self, block=None) -> np.ndarray:
        """The block's state x (a view into its bytes)."""
        block = self.block if block is None else block
        return np.frombuffer(block, dtype=np.float64, count=self.m["sizes"]["state"], offset=self.lib.block_x_offset())

    def field(self, struct: str, name: str) -> np.ndarray:
        row = next(v for v in self.m["variables"] if v["struct"] == struct and v["name"] == name)
        buffer = {"inputs": self.u, "outputs": self.y}[struct]
        return np.frombuffer(buffer, dtype=np.float64, count=row["size"], offset=row["offset"])


def test_recalibrate_is_all_or_nothing_and_nonfinite_input_holds_the_torque(ch9, tmp_path):
    b = _Block(ch9, tmp_path)
    tunables = [v for v in b.m["variables"] if v["struct"] == "tunables"]
    p = ctypes.create_string_buffer(b.m["sizeof"]["tunables"])
    values = np.frombuffer(p, dtype=np.float64)
    for t in tunables:
        values[t["offset"] // 8 : t["offset"] // 8 + t["size"]] = t["start"]
    assert b.call("recalibrate", b.block, p) == 0
    before = bytes(b.block)
    doubled = tunables[0]
    values[doubled["offset"] // 8] *= 2  # a valid change ...
    bad = next(t for t in tunables if t["minimum"] is not None and t["minimum_exclusive"])
    values[bad["offset"] // 8 + bad["size"] - 1] = bad["minimum"]  # ... with one value at its excluded bound
    assert b.call("recalibrate", b.block, p) == 32  # TUNABLE_OUT_OF_RANGE
    assert bytes(b.block) == before  # nothing applied
    values[bad["offset"] // 8 + bad["size"] - 1] = bad["start"][-1]
    assert b.call("recalibrate", b.block, p) == 0
    assert bytes(b.block) != before  # the valid change is applied
    # a good sample, then a NaN measurement: the status bit, the last good torque, never NaN
    q_meas = b.field("inputs", "q_meas")
    q_meas[:] = np.frombuffer(b.y, dtype=np.float64, count=len(q_meas))  # q_ref of the start: zeros
    assert b.call("reinit", b.block, b.u) == 0
    assert b.call("do_step", b.block, b.u, b.y) & 1 == 0
    tau = b.field("outputs", "tau").copy()
    assert np.all(np.isfinite(tau)) and np.any(tau != 0)
    q_meas[0] = np.nan
    assert b.call("do_step", b.block, b.u, b.y) & 1 == 1
    assert np.array_equal(b.field("outputs", "tau"), tau)
    assert b.call("do_step", None, b.u, b.y) == 64  # BAD_ARGUMENT


def _tunables_at_start(b: _Block):
    """A tunables struct holding every tunable's start value, and a numpy view of it."""
    p = ctypes.create_string_buffer(b.m["sizeof"]["tunables"])
    values = np.frombuffer(p, dtype=np.float64)
    for t in (v for v in b.m["variables"] if v["struct"] == "tunables"):
        values[t["offset"] // 8 : t["offset"] // 8 + t["size"]] = t["start"]
    return p, values


#: ch9_tarek with gravity in the arm's plane and the filter on the base parameters: a held arm
#: needs a torque (the horizontal arm at rest needs none, and a test at zero torque cannot fail)
_VERTICAL = ["gravity=[0, -9.81, 0]", "estimator.parameters=base", "estimator.initial_estimate=null"]


def test_reinit_at_a_steady_state_gives_no_torque_jump(tmp_path):
    folder = export_controller("configs/ch9_tarek.yaml", tmp_path / "vertical", overrides=_VERTICAL)
    b = _Block(folder, tmp_path)
    # the arm held at a fixed reference (given: use_reference), measured exactly there
    ctypes.c_int.from_buffer(b.u, b.lib.use_reference_offset()).value = 1
    q_ref = b.field("inputs", "q_ref")
    q_ref[:] = [0.3, 0.6]
    b.field("inputs", "q_meas")[:] = q_ref
    assert b.call("reinit", b.block, b.u) == 0
    for _ in range(5000):
        assert b.call("do_step", b.block, b.u, b.y) == 0
    steady = b.field("outputs", "tau").copy()
    assert np.max(np.abs(steady)) > 1.0  # N m: gravity is held
    # theta_0 changed (a restart at it would jump): the running filter does not use it
    p, values = _tunables_at_start(b)
    theta_0 = next(v for v in b.m["variables"] if v["struct"] == "tunables" and v["name"] == "theta_0")
    values[theta_0["offset"] // 8 : theta_0["offset"] // 8 + theta_0["size"]] *= 1.5
    assert b.call("recalibrate", b.block, p) == 0
    reinit = ctypes.create_string_buffer(bytes(b.block))
    assert b.call("reinit", reinit, b.u) == 0
    restarted = ctypes.create_string_buffer(bytes(b.block))  # the filter restarted at theta_0 instead
    experiment = load_experiment("configs/ch9_tarek.yaml", _VERTICAL)
    b.state(restarted)[experiment.pipeline.state_layout.offset("estimator")] = 0.0  # "started"
    torques = []
    for block in (b.block, reinit, restarted):
        assert b.call("do_step", block, b.u, b.y) == 0
        torques.append(b.field("outputs", "tau").copy())
    continued, after_reinit, after_restart = torques
    scale = np.max(np.abs(continued))
    assert np.max(np.abs(after_reinit - continued)) <= 1e-9 * scale  # measured: ~1e-16 relative
    assert np.max(np.abs(after_restart - continued)) > 0.1 * scale  # the test can fail


@pytest.mark.parametrize("which", ["ch9", "pid"])
def test_reinit_starts_the_estimate_at_the_measurement_and_zeroes_the_integrators(which, request, tmp_path):
    config = {"ch9": "configs/ch9_tarek.yaml", "pid": "configs/ur5_pid.yaml"}[which]
    folder = request.getfixturevalue("ch9") if which == "ch9" else export_controller(config, tmp_path / "pid")
    b = _Block(folder, tmp_path)
    pipeline = load_experiment(config).pipeline
    n, X, ekf = pipeline.n, pipeline.state_layout, pipeline.estimator
    q_meas, v_meas = b.field("inputs", "q_meas"), b.field("inputs", "v_meas")
    assert b.call("reinit", b.block, b.u) == 0
    for _ in range(500):  # along the trajectory, 0.05 rad off it (the controller's state grows)
        q_meas[:] = b.field("outputs", "q_ref") + 0.05
        v_meas[:] = b.field("outputs", "v_ref")
        b.call("do_step", b.block, b.u, b.y)
    before = b.state().copy()
    assert np.any(before[X.slice("controller")] != 0) or X["controller"].size == 0
    continued = ctypes.create_string_buffer(bytes(b.block))
    q_meas[:] += 0.5  # far from the estimate
    v_meas[:] = np.linspace(-0.3, 0.3, n)
    assert b.call("reinit", b.block, b.u) == 0
    after = b.state()
    assert np.all(after[X.slice("controller")] == 0)  # the PID's error integral zeroed
    if ekf is not None:
        E = X.offset("estimator")
        S = ekf.state_layout
        mean = after[E + S.offset("mean") :][: 2 * n + ekf.p]
        assert after[E + S.offset("started")] == 1.0
        assert np.array_equal(mean[:n], q_meas) and np.array_equal(mean[n : 2 * n], v_meas)
        assert np.array_equal(mean[2 * n :], before[E + S.offset("mean") + 2 * n :][: ekf.p])  # theta kept
        covariance = after[E + S.offset("covariance") :][: (2 * n + ekf.p) ** 2]
        assert np.array_equal(covariance.reshape(2 * n + ekf.p, -1), np.diag(ekf.P0))
        assert after[E + S.offset("nis")] == 0.0
        assert np.array_equal(after[X.slice("tau_held")], before[X.slice("tau_held")])  # what is applied now
        # the next estimate is at the measurement (P0 and R weigh the prediction and it alike)
        assert b.call("do_step", b.block, b.u, b.y) & 1 == 0
        q_ahead = b.field("outputs", "q_ref").copy()
        assert np.max(np.abs(b.field("outputs", "q_hat") - q_meas)) < 1e-2
        b.call("do_step", continued, b.u, b.y)
        assert np.array_equal(b.field("outputs", "q_ref"), q_ahead)  # the time went on: the same reference
        assert np.max(np.abs(b.field("outputs", "q_hat") - q_meas)) > 0.4  # without reinit: far
        # a velocity not measured (NaN) starts at 0, a non-finite theta_hat at theta_0
        v_meas[:] = np.nan
        b.state()[E + S.offset("mean") + 2 * n] = np.inf
        assert b.call("reinit", b.block, b.u) == 0
        mean = b.state()[E + S.offset("mean") :][: 2 * n + ekf.p]
        assert np.all(mean[n : 2 * n] == 0) and np.array_equal(mean[2 * n :], ekf.theta0)
    else:  # no filter: the measured velocity is the controller's, NaN refused
        v_meas[0] = np.nan
        assert b.call("reinit", b.block, b.u) == 1  # INPUT_NOT_FINITE


_HARNESS = r"""
/* The library stepped by the compiled loop's own driver (driver.c) against the compiled plant:
 * driver.c's pipeline step delegates to NAME_do_step. */
#include <string.h>
#include "loop.h"
#include "NAME.h"
static NAME_block block;
TAREK_EXPORT void harness_start(void) { NAME_startup(&block); }
TAREK_EXPORT long long harness_steps(void) { return block.k; }
int tarek_control_step(tarek_workspace *ws, double t, const double *q_meas, const double *v_meas,
                       const double *x, const double *p, const double *reference,
                       double *tau, double *x_next, double *record) {
  (void)ws; (void)x; (void)p; (void)reference;
  NAME_inputs u; NAME_outputs y;
  memset(&u, 0, sizeof u);
  memcpy(u.q_meas, q_meas, sizeof u.q_meas);
  memcpy(u.v_meas, v_meas, sizeof u.v_meas);
  if (t != (double)block.k * UNAME_DT) return 1; /* the block's clock is the loop's */
  if (NAME_do_step(&block, &u, &y) & (UNAME_INPUT_NOT_FINITE | UNAME_STEP_FAILED)) return 1;
  memcpy(tau, y.tau, sizeof y.tau);
  memcpy(x_next, block.x, sizeof(double) * TAREK_STATE_SIZE);
  memcpy(record, block.record, sizeof(double) * TAREK_RECORD_SIZE);
  return 0;
}
"""


def _harness(folder: Path, experiment, tmp: Path, library_flags=None) -> ctypes.CDLL:
    name = json.loads((folder / "manifest.json").read_text())["name"]
    loop = tmp / "loop"
    loop.mkdir()
    sources = loop_sources(experiment.pipeline, experiment.plant)
    del sources["step.c"]
    sources["harness.c"] = _HARNESS.replace("UNAME", name.upper()).replace("NAME", name)
    objects = []
    for file, text in sources.items():
        (loop / file).write_text(text)
    flags = [f for f in FLAGS if f != "-shared"]
    for file in sources:
        if file.endswith(".c"):
            objects.append(loop / f"{file}.o")
            _run([CC, *flags, f"-I{loop}", f"-I{folder / 'include'}", "-c", loop / file, "-o", objects[-1]])
    objects += _objects(folder, tmp, CC, flags if library_flags is None else library_flags)
    _run([CC, *FLAGS, *objects, "-o", tmp / "harness.so", "-lm"])
    return ctypes.CDLL(str(tmp / "harness.so"))


def _equivalent(config: str, duration: float, tmp: Path, monkeypatch, library_flags=None, tolerance=0.0):
    import tarek.codegen.loop as loop_module

    overrides = [f"duration={duration}"]
    folder = export_controller(config, tmp / "block", overrides=overrides)
    experiment = load_experiment(config, overrides)
    reference = experiment.run()
    harness = _harness(folder, experiment, tmp, library_flags)
    harness.tarek_run.argtypes = loop_module._SIGNATURES["tarek_run"]

    class Harnessed(loop_module.ClosedLoop):
        def __init__(self, pipeline, plant, engine=None):
            super().__init__(pipeline, plant, engine)
            self._lib = harness

        def run(self, *args, **kwargs):
            harness.harness_start()
            return super().run(*args, **kwargs)

    monkeypatch.setattr(loop_module, "ClosedLoop", Harnessed)
    result = load_experiment(config, overrides).run()
    harness.harness_steps.restype = ctypes.c_longlong
    assert harness.harness_steps() == len(result.t) == len(reference.t) > 10  # the library took every step
    if tolerance:  # other flags: the joint positions within tolerance (rad)
        assert np.max(np.abs(result.q - reference.q)) <= tolerance
        return
    for what in ("q", "v", "tau", "q_ref", "q_meas", "v_meas"):
        a, b = getattr(result, what), getattr(reference, what)
        assert np.array_equal(a, b), (what, float(np.max(np.abs(a - b))))
    for key in reference.signals:
        assert np.array_equal(result.signals[key], reference.signals[key]), key


@pytest.mark.parametrize(("config", "duration"), [("ch7_smfc", 0.2), ("ch9_tarek", 0.2), ("ur5_smfc", 0.2)])
def test_library_reproduces_tarek_run_bit_for_bit(config, duration, tmp_path, monkeypatch):
    _equivalent(f"configs/{config}.yaml", duration, tmp_path, monkeypatch)


def test_library_with_other_flags_is_within_1e_12_rad(tmp_path, monkeypatch):
    # the library at -O1 without -march=native, the loop's driver and plant at the loop's flags
    _equivalent("configs/ch9_tarek.yaml", 0.2, tmp_path, monkeypatch, ["-O1", "-std=c99", "-fPIC"], 1e-12)


@pytest.mark.slow
def test_panda_library_reproduces_tarek_run_bit_for_bit(tmp_path, monkeypatch):
    _equivalent("configs/panda_tarek.yaml", 0.05, tmp_path, monkeypatch)


def test_manifest_maps_every_field(ch9):
    m = json.loads((ch9 / "manifest.json").read_text())
    assert m["sample_period_s"] == load_experiment("configs/ch9_tarek.yaml").pipeline.dt
    for rel, digest in m["files"].items():
        assert hashlib.sha256((ch9 / rel).read_bytes()).hexdigest() == digest, rel
    # the URDF's bytes, found here by hand (the config's robot: relative to the repository)
    assert m["model_sha256"] == hashlib.sha256(Path("urdf/two_link_planar.urdf").read_bytes()).hexdigest()
    assert m["model_code_sha256"] == hashlib.sha256((ch9 / "src" / "generated.c").read_bytes()).hexdigest()
    names = {(v["struct"], v["name"]) for v in m["variables"]}
    assert {("inputs", "q_meas"), ("outputs", "tau"), ("outputs", "nis"), ("tunables", "R")} <= names
    assert m["stack_bytes"] and m["do_step_stack_bytes"] > 0


def test_export_refuses_overrides_for_an_experiment():
    with pytest.raises(ConfigError, match="overrides"):
        export_controller(load_experiment("configs/ch7_smfc.yaml"), "unused", overrides=["duration=1"])


def test_a_pipeline_without_a_casadi_law_is_one_clear_error(tmp_path, monkeypatch):
    from tarek.simulation.pipeline import Pipeline

    def python_only(self):
        raise NotImplementedError("the controller's law is Python code")

    monkeypatch.setattr(Pipeline, "control_function", property(python_only))
    with pytest.raises(ConfigError, match=r"cannot be exported as C \(SlidingModeFuzzyController: the controller's"):
        export_controller("configs/ch7_smfc.yaml", tmp_path / "x")
    assert not (tmp_path / "x").exists()  # refused before anything is written


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_the_makefile_builds_the_library(ch7, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(ch7, folder)
    _run(["make", "-s", "-C", folder])
    assert (folder / "libch7_smfc.a").is_file()
    assert "ch7_smfc_do_step" in _run(["nm", folder / "libch7_smfc.a"])


_ROBOT = r"""
/* the README example's robot: held at q = 0.1 rad, at rest; SAMPLES periods; a NaN position at NAN_AT */
#include <math.h>
#include <stdio.h>
#include "NAME.h"
static long samples, stops, finite = 1;
static double last[UNAME_N];
int read_joints(double *q, double *v) {
  for (int i = 0; i < UNAME_N; ++i) { q[i] = samples == NAN_AT ? NAN : 0.1; v[i] = 0.0; }
  return 0;
}
void command_torque(const double *tau) {
  for (int i = 0; i < UNAME_N; ++i) { finite &= isfinite(tau[i]) != 0; last[i] = tau[i]; }
}
int wait_next_period(void) { return samples++ < SAMPLES; }
void stop_robot(void) {
  ++stops;
  printf("%ld %ld %ld", samples, stops, finite);
  for (int i = 0; i < UNAME_N; ++i) printf(" %.17g", last[i]);
  printf("\n");
}
"""


def _readme_example(folder: Path) -> str:
    text = (folder / "README.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    assert len(blocks[0].splitlines()) <= 30
    return blocks[0]


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_the_readme_example_builds_with_the_makefile_and_cmake_and_runs(ch7, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(ch7, folder)
    name = json.loads((folder / "manifest.json").read_text())["name"]
    (tmp_path / "main.c").write_text(_readme_example(folder))
    (tmp_path / "robot.c").write_text(_ROBOT.replace("UNAME", name.upper()).replace("NAME", name))
    _run(["make", "-s", "-C", folder])
    libraries = {"make": folder / f"lib{name}.a"}
    if shutil.which("cmake"):
        build = tmp_path / "cmake-build"
        _run(["cmake", "-S", folder, "-B", build, "-DCMAKE_BUILD_TYPE=Release"])
        _run(["cmake", "--build", build])
        libraries["cmake"] = build / f"lib{name}.a"
    for how, library in libraries.items():
        runs = {}
        for case, nan_at in (("clean", -1), ("nan", 120)):
            exe = tmp_path / f"example_{how}_{case}"
            cmd = [CC, *CHECK_FLAGS, f"-I{folder / 'include'}", "-DSAMPLES=200", f"-DNAN_AT={nan_at}"]
            _run([*cmd, tmp_path / "main.c", tmp_path / "robot.c", library, "-lm", "-o", exe])
            done = subprocess.run([exe], capture_output=True, text=True)
            samples, stops, finite, *tau = done.stdout.split()
            runs[case] = (done.returncode, int(samples), int(stops), int(finite), np.array(tau, float))
        code, samples, stops, finite, tau = runs["clean"]
        # 200 periods and the one that ended the run; stopped once; every torque finite, one not zero
        assert (code, samples, stops, finite) == (0, 201, 1, 1), how
        assert np.all(np.isfinite(tau)) and np.any(tau != 0), how
        # a NaN position at the 120th read: the status stops the run with the last good torque
        code, samples, stops, finite, tau_nan = runs["nan"]
        assert (code, samples, stops, finite) == (1, 120, 1, 1), how
        assert np.all(np.isfinite(tau_nan)), how
    if not shutil.which("cmake"):
        pytest.skip("cmake is not installed: the example was built with the Makefile only")


def test_cli_export_and_bench_errors(tmp_path, capsys):
    from tarek.apps.cli import main

    assert main(["export-controller", "ch7_smfc", "-o", str(tmp_path / "rt"), "--set", "duration=0.1"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert json.loads((tmp_path / "rt" / "manifest.json").read_text())["timing"] is None
    assert main(["bench-controller", str(tmp_path)]) == 2  # no manifest: a one-line error, no traceback
    assert "no manifest.json" in capsys.readouterr().err
