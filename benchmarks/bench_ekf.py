"""Speed of the EKF: its generated step alone, a step of the pipeline from Python, and the closed
loop; optionally against another commit of tarek, side by side.

Usage:
    python benchmarks/bench_ekf.py [--repeat N]
    python benchmarks/bench_ekf.py --old DIR [--rounds K] [CONFIG ...]

Without ``--old``: ``Pipeline.step`` (one call of the generated step: filter predict + update,
controller, saturation, as the FMU and a user's own loop make it) timed over the measurements
of a recorded run (best of N), against the same step inside the compiled closed loop
(``tarek run``; its µs per control step include the plant's RK4 sub-steps).

With ``--old DIR`` (a git worktree of another commit, e.g. ``git worktree add /tmp/old main``):
for each config, this checkout and the one in DIR are measured alternately, K rounds each, in
fresh processes (``DIR/.venv/bin/python`` if it exists, else this interpreter with DIR first
on the import path), and the best of each is compared:

* ``ekf us``: the filter's step alone (``ExtendedKalmanFilter.symbolic_step`` as one CasADi
  Function, generated and compiled with the pipeline's flags, called 300 times in a C loop on
  the filter state of a 0.3 s run), best of 5;
* ``RTF``: simulated seconds per wall second of the config's full run (``tarek run``), best of 2;
* ``mult-adds``: the multiply-adds of the step's matrix products (counted from the sparsity of
  the operands of every product in the step's graph; for an unrolled (SX) filter, the step's
  scalar operations instead), and the step's generated C size.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import subprocess
import sys
import time
from pathlib import Path

CASES = ["ch9_tarek", "panda_tarek", "panda_tarek_consistent"]

#: the C loop that times the generated ``ekf_step`` (visible although the library hides the rest)
_TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#define TIMER_SLOTS 64
int ekf_step(const double** arg, double** res, long long int* iw, double* w, int mem);
int ekf_step_work(long long int* n_arg, long long int* n_res, long long int* n_iw, long long int* n_w);
__attribute__((visibility("default"))) double ekf_timer(const double* s, const double* z, const double* u,
    const double* p, double* out, int reps, long long int* iw, double* w) {
  const double* arg[TIMER_SLOTS] = {s, z, u, p};  /* the step uses the slots after its own as */
  double* res[TIMER_SLOTS] = {out};               /* its calls' arguments (sz_arg, sz_res) */
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int k = 0; k < reps; ++k) ekf_step(arg, res, iw, w, 0);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  return ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) * 1e-3 / reps;
}
"""


def step_us(config: str, repeat: int, steps: int = 3000) -> tuple[float, float, int]:
    from tarek.config.build import load_experiment

    rate = load_experiment(config).config.control_rate_hz
    experiment = load_experiment(config, [f"duration={steps / rate}"])
    result = experiment.run()
    pipeline = experiment.pipeline
    best = float("inf")
    for _ in range(repeat):
        context = pipeline.new_context()
        start = time.perf_counter()
        for k in range(result.steps):
            pipeline.step(context, result.t[k], result.q_meas[k], None)
        best = min(best, (time.perf_counter() - start) / result.steps)
    loop = result.wall_time_s / result.steps
    return 1e6 * best, 1e6 * loop, pipeline.estimator.state_size


def multiply_adds(function) -> int:
    """The multiply-adds of the matrix products in an MX Function (each product: the sum over k of
    nnz(x[:, k]) nnz(y[k, :])), or the scalar operations of an SX Function."""
    import casadi as ca
    import numpy as np

    if function.is_a("SXFunction"):
        skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
        return sum(function.instruction_id(k) not in skip for k in range(function.n_instructions()))
    total = 0
    for k in range(function.n_instructions()):
        if function.instruction_id(k) != ca.OP_MTIMES:
            continue
        node = function.instruction_MX(k)
        x, y = node.dep(1).sparsity(), node.dep(2).sparsity()
        columns_x = np.diff(np.array(x.colind()))  # nnz per column of x
        rows_y = np.bincount(np.array(y.row(), dtype=int), minlength=y.size1())  # nnz per row of y
        total += int(columns_x @ rows_y)
    return total


def measure(config: str) -> dict:
    """This checkout's numbers for ``config`` (see the module docstring)."""
    import ctypes

    import casadi as ca
    import numpy as np

    from tarek.codegen.compiler import shared_library
    from tarek.codegen.dynamics import Dynamics
    from tarek.codegen.sources import _faster_dense_products
    from tarek.config.build import load_experiment

    experiment = load_experiment(config, ["duration=0.3"])
    pipeline, ekf = experiment.pipeline, experiment.pipeline.estimator
    result = experiment.run()
    context = pipeline.new_context()
    for k in range(result.steps):
        pipeline.step(context, result.t[k], result.q_meas[k], None)
    sym, layout = ekf.symbol_type, pipeline.parameters
    s, z, u, p = sym.sym("s", ekf.state_size), sym.sym("z", ekf.n), sym.sym("u", ekf.n), sym.sym("p", layout.size)
    P = layout.symbols(p)
    dynamics = Dynamics.of(pipeline.controller.model)
    if "forward_dynamics" in inspect.signature(ekf.symbolic_step).parameters:  # before the regressor's Jacobian
        dynamics = dynamics.aba_pi
    step = ekf.symbolic_step(P, s, z, u, dynamics, ekf.param.symbolic_standard, P["viscous_hat"], P["coulomb_hat"])[0]
    function = ca.Function("ekf_step", [s, z, u, p], [step])
    assert max(function.sz_arg(), function.sz_res()) <= 64, "raise the timer's TIMER_SLOTS"
    gen = ca.CodeGenerator("ekf_step.c", {"casadi_real": "double", "casadi_int": "long long int"})
    gen.add(function)
    code = _faster_dense_products(gen.dump())
    path, _ = shared_library({"ekf_step.c": code, "timer.c": _TIMER}, "ekf_step")
    library = ctypes.CDLL(str(path))
    library.ekf_timer.restype = ctypes.c_double
    library.ekf_timer.argtypes = [ctypes.c_void_p] * 5 + [ctypes.c_int] + [ctypes.c_void_p] * 2

    def buffer(values):
        return np.ascontiguousarray(values, dtype=float)

    state, zk, uk = buffer(context.part("estimator")), buffer(result.q_meas[-1]), buffer(result.tau[-1])
    pv, out = buffer(context.parameters.vector()), np.zeros(function.nnz_out(0))
    iw, w = np.zeros(function.sz_iw() + 1, dtype=np.int64), np.zeros(function.sz_w() + 1)
    times = [
        library.ekf_timer(*(a.ctypes.data for a in (state, zk, uk, pv, out)), 300, iw.ctypes.data, w.ctypes.data)
        for _ in range(5)
    ]
    full = load_experiment(config)
    runs = [full.run() for _ in range(2)]
    return {
        "ekf_us": min(times),
        "rtf": max(full.config.duration / r.wall_time_s for r in runs),
        "mult_adds": multiply_adds(function),
        "c_kb": len(code) // 1024,
    }


def _child(directory: Path | None, config: str) -> dict:
    """``measure(config)`` in a fresh process of the checkout in ``directory`` (None: this one)."""
    script = str(Path(__file__).resolve())
    python = sys.executable
    env = dict(os.environ)
    if directory is not None:
        own = directory / ".venv" / "bin" / "python"
        python = str(own) if own.exists() else sys.executable
        env["PYTHONPATH"] = f"{directory}{os.pathsep}{env.get('PYTHONPATH', '')}"
    proc = subprocess.run([python, script, "--measure", config], env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{config} in {directory or 'this checkout'} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(old: Path, configs: list[str], rounds: int) -> None:
    print(
        f"{'config':<24} {'ekf us old':>10} {'new':>8} {'x':>6} {'RTF old':>8} {'new':>7} {'x':>6} "
        f"{'mult-adds old':>13} {'new':>8} {'C KB old':>8} {'new':>5}"
    )
    for config in configs:
        best: dict[str, dict] = {}
        for _ in range(rounds):
            for side, directory in (("old", old), ("new", None)):
                got = _child(directory, config)
                mine = best.setdefault(side, got)
                mine["ekf_us"] = min(mine["ekf_us"], got["ekf_us"])
                mine["rtf"] = max(mine["rtf"], got["rtf"])
        o, n = best["old"], best["new"]
        print(
            f"{config:<24} {o['ekf_us']:>10.2f} {n['ekf_us']:>8.2f} {o['ekf_us'] / n['ekf_us']:>6.2f} "
            f"{o['rtf']:>8.1f} {n['rtf']:>7.1f} {n['rtf'] / o['rtf']:>6.2f} "
            f"{o['mult_adds']:>13} {n['mult_adds']:>8} {o['c_kb']:>8} {n['c_kb']:>5}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--old", type=Path, help="a checkout of another commit to compare with")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--measure", help=argparse.SUPPRESS)
    parser.add_argument("configs", nargs="*", default=CASES)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.measure)))
        return
    if args.old:
        compare(args.old.resolve(), args.configs, args.rounds)
        return
    print(f"{'config':<23} {'Pipeline.step us':>17} {'in the loop us':>15}")
    for config in args.configs:
        step, loop, _ = step_us(config, args.repeat)
        print(f"{config:<23} {step:>17.1f} {loop:>15.1f}", flush=True)


if __name__ == "__main__":
    main()
