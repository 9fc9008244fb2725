"""Cost of the FMU shell: µs per pipeline step through fmpy versus in process.

Usage: python benchmarks/bench_fmu.py [CONFIG] [--steps N] [--warmup N] [--repeat N]

Both run the same measurement sequence (a recorded run of the config, ch9_tarek by default);
"in process" is Pipeline.step. Through the FMU one step is one setReal (q_meas, and v_meas
without an estimator) + doStep + one getReal (tau and the estimates), the traffic of a
co-simulation master, timed two ways:

* fmpy's methods ``setReal`` / ``doStep`` / ``getReal`` (they build ctypes arrays from Python
  lists at every call);
* fmpy's FMI functions ``fmi2SetReal`` / ``fmi2DoStep`` / ``fmi2GetReal`` on ctypes buffers
  made once, as a master written for speed (or any C master) calls an FMU; the doStep calls
  alone are also timed here ("doStep").

The difference to in process is what the FMU adds per step. Each is timed over the steps after
the first WARMUP (loading compiled kernels, first-call caches), replayed REPEAT times from the
same state (the in-process pipeline by set_state, the FMU by fmi2SetFMUstate); the best repeat
is reported.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from tarek.experiment import load_experiment
from tarek.fmu import build_fmu
from tarek.fmu.cosim import FMUInstance


def best_of(repeat: int, restore, run) -> float:
    best = float("inf")
    for _ in range(repeat):
        restore()
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default="ch9_tarek")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    dt = load_experiment(args.config).pipeline.dt
    experiment = load_experiment(args.config, [f"duration={(args.warmup + args.steps) * dt}"])
    record = experiment.run()
    pipeline = experiment.pipeline
    n, estimated = experiment.plant_model.n, pipeline.estimator is not None
    timed = range(args.warmup, record.steps)
    z, v = record.q_meas, record.v_meas

    pipeline.reset()
    for k in range(args.warmup):
        pipeline.step(k * dt, z[k], v[k])
    saved = pipeline.get_state()

    def in_process():
        step = pipeline.step
        for k in timed:
            step(k * dt, z[k], v[k])

    in_process_s = best_of(args.repeat, lambda: pipeline.set_state(saved), in_process)

    with tempfile.TemporaryDirectory() as tmp:
        fmu = FMUInstance(build_fmu(args.config, Path(tmp)))
        s = fmu.slave
        # one setReal for all inputs, one getReal for all outputs: what an efficient master does
        inputs = fmu.refs("q_meas", n) + ([] if estimated else fmu.refs("v_meas", n))
        outputs = fmu.refs("tau", n) + (fmu.refs("q_hat", n) + fmu.refs("v_hat", n) if estimated else [])
        values = (z if estimated else np.hstack([z, v])).tolist()

        def exchange(k):
            s.setReal(inputs, values[k])
            s.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
            s.getReal(outputs)

        for k in range(args.warmup):
            exchange(k)
        fmu_state = s.getFMUstate()
        restore = lambda: s.setFMUstate(fmu_state)  # noqa: E731
        methods = best_of(args.repeat, restore, lambda: [exchange(k) for k in timed])

        in_refs = (fmi2ValueReference * len(inputs))(*inputs)
        in_values = (fmi2Real * len(inputs))()
        out_refs = (fmi2ValueReference * len(outputs))(*outputs)
        out_values = (fmi2Real * len(outputs))()
        component, set_real, do_step, get_real = s.component, s.fmi2SetReal, s.fmi2DoStep, s.fmi2GetReal
        clock = time.perf_counter
        do_step_s = [float("inf")]

        def buffered():
            spent = 0.0
            for k in timed:
                in_values[:] = values[k]
                set_real(component, in_refs, len(inputs), in_values)
                start = clock()
                do_step(component, k * dt, dt, fmi2True)
                spent += clock() - start
                get_real(component, out_refs, len(outputs), out_values)
                out_values[:]  # the outputs as a list, as the master would read them
            do_step_s[0] = min(do_step_s[0], spent)

        functions = best_of(args.repeat, restore, buffered)
        fmu.close()
    steps = len(timed)
    base = 1e6 * in_process_s / steps
    print(f"{args.config}: in process {base:.1f} us/step")
    for label, seconds in (("fmpy methods (set + doStep + get)", methods), ("fmpy FMI functions, buffers (set + doStep + get)", functions),
                           ("fmpy FMI functions, buffers (doStep)", do_step_s[0])):
        us = 1e6 * seconds / steps
        print(f"  {label:<50} {us:6.1f} us/step, the FMU adds {us - base:5.1f} us/step")


if __name__ == "__main__":
    main()
