"""Cost of the FMU shell: µs per pipeline step through fmpy versus in process.

Usage: python benchmarks/bench_fmu.py [CONFIG] [--steps N] [--warmup N] [--repeat N]

In process, a step is Pipeline.step. Through the FMU it is one setReal (q_meas, and v_meas
without an estimator) + doStep + one getReal (tau and the estimates), the traffic of a
co-simulation master, made two ways:

* "methods": fmpy's ``setReal`` / ``doStep`` / ``getReal``, which build ctypes arrays from Python
  lists at every call;
* "buffers": fmpy's FMI functions ``fmi2SetReal`` / ``fmi2DoStep`` / ``fmi2GetReal`` on ctypes
  arrays made once, as a master written for speed (or any C master) calls an FMU; the doStep
  calls alone are timed too.

Two settings (ch9_tarek by default):

* "open loop": the pipeline alone on a recorded measurement sequence, step after step;
* "closed loop": the config's plant (in process, RK4) between the steps, as in a co-simulation:
  both loops then do the same work besides the pipeline, which also keeps the comparison from
  crediting the in-process pipeline with caches that nothing else touches.

The difference to in process is what the FMU adds per step. Each loop is timed over the steps
after the first WARMUP (loading compiled kernels, first-call caches), replayed REPEAT times from
the same state (the pipeline from a copy of its context, the FMU by fmi2SetFMUstate); the best repeat counts.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from tarek.config.build import load_experiment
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


class Exchange:
    """One step through the FMU: set the measurement, doStep, get the outputs; ``buffered`` picks
    fmpy's FMI functions on preallocated ctypes arrays over its list-taking methods."""

    def __init__(self, fmu: FMUInstance, inputs: list[int], outputs: list[int], dt: float):
        self.s, self.inputs, self.outputs, self.dt = fmu.slave, inputs, outputs, dt
        self.in_refs = (fmi2ValueReference * len(inputs))(*inputs)
        self.in_values = (fmi2Real * len(inputs))()
        self.out_refs = (fmi2ValueReference * len(outputs))(*outputs)
        self.out_values = (fmi2Real * len(outputs))()
        self.do_step_s = 0.0

    def methods(self, k: int, values: list[float]) -> list[float]:
        s = self.s
        s.setReal(self.inputs, values)
        s.doStep(currentCommunicationPoint=k * self.dt, communicationStepSize=self.dt)
        return s.getReal(self.outputs)

    def buffered(self, k: int, values: list[float]) -> list[float]:
        s = self.s
        self.in_values[:] = values
        s.fmi2SetReal(s.component, self.in_refs, len(self.inputs), self.in_values)
        start = time.perf_counter()
        s.fmi2DoStep(s.component, k * self.dt, self.dt, fmi2True)
        self.do_step_s += time.perf_counter() - start
        s.fmi2GetReal(s.component, self.out_refs, len(self.outputs), self.out_values)
        return self.out_values[:]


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
    pipeline, plant = experiment.pipeline, experiment.plant
    n, estimated = experiment.plant_model.n, pipeline.estimator is not None
    substeps = int(round(dt / plant.dt))
    timed = range(args.warmup, record.steps)
    z, v = record.q_meas, record.v_meas
    q0, v0 = record.q[args.warmup], record.v[args.warmup]
    measurement = (lambda q, v: q.tolist()) if estimated else (lambda q, v: q.tolist() + v.tolist())
    recorded = [measurement(z[k], v[k]) for k in range(record.steps)]

    warm = pipeline.new_context()
    for k in range(args.warmup):
        pipeline.step(warm, k * dt, z[k], v[k])
    context = warm.copy()

    def restore_pipeline():
        nonlocal context
        context = warm.copy()

    def open_in_process():
        for k in timed:
            pipeline.step(context, k * dt, z[k], v[k])

    def closed_in_process():
        q, w = q0, v0
        for k in timed:
            tau = pipeline.step(context, k * dt, q, w)
            q, w = plant.advance(q, w, tau, k * substeps, substeps)

    results = {
        "open loop": [best_of(args.repeat, restore_pipeline, open_in_process)],
        "closed loop": [best_of(args.repeat, restore_pipeline, closed_in_process)],
    }

    with tempfile.TemporaryDirectory() as tmp:
        path = build_fmu(args.config, Path(tmp))
        size = path.stat().st_size
        start = time.perf_counter()
        fmu = FMUInstance(path, initialize=False)
        instantiate = time.perf_counter() - start
        fmu.initialize()
        inputs = fmu.refs("q_meas", n) + ([] if estimated else fmu.refs("v_meas", n))
        outputs = fmu.refs("tau", n) + (fmu.refs("q_hat", n) + fmu.refs("v_hat", n) if estimated else [])
        exchange = Exchange(fmu, inputs, outputs, dt)
        for k in range(args.warmup):
            exchange.methods(k, recorded[k])
        fmu_state = fmu.slave.getFMUstate()
        restore = lambda: fmu.slave.setFMUstate(fmu_state)  # noqa: E731

        for kind in ("methods", "buffered"):
            call = getattr(exchange, kind)

            def open_loop(call=call):
                for k in timed:
                    call(k, recorded[k])

            def closed_loop(call=call):
                q, w = q0, v0
                for k in timed:
                    tau = np.array(call(k, measurement(q, w))[:n])
                    q, w = plant.advance(q, w, tau, k * substeps, substeps)

            exchange.do_step_s = float("inf")
            for setting, loop in (("open loop", open_loop), ("closed loop", closed_loop)):
                spent = []

                def timed_loop(loop=loop, spent=spent):
                    exchange.do_step_s = 0.0
                    loop()
                    spent.append(exchange.do_step_s)

                results[setting].append(best_of(args.repeat, restore, timed_loop))
                if kind == "buffered":
                    results[setting].append(min(spent))
        c_master_us = _c_master(path, fmu, inputs, outputs, dt, Path(tmp))
        fmu.close()

    steps = len(timed)
    labels = [
        "in process (Pipeline.step)",
        "FMU, fmpy methods (set + doStep + get)",
        "FMU, fmpy FMI functions on buffers (set + doStep + get)",
        "  of which doStep",
    ]
    print(
        f"{args.config}, {steps} steps, best of {args.repeat}; FMU {size // 1024} KB, "
        f"unzip + fmi2Instantiate {1e3 * instantiate:.1f} ms"
    )
    for setting, seconds in results.items():
        base = 1e6 * seconds[0] / steps
        print(f"{setting}:")
        for i, (label, s) in enumerate(zip(labels, seconds, strict=True)):
            us = 1e6 * s / steps
            extra = f"   the FMU adds {us - base:5.1f}" if i in (1, 2) else ""
            print(f"  {label:<58} {us:6.1f} us/step{extra}")
    print(f"a C master (benchmarks/fmu_master.c: dlopen, set + doStep + get):  {c_master_us:6.2f} us/step")


def _c_master(path: Path, fmu: FMUInstance, inputs, outputs, dt: float, tmp: Path) -> float:
    """µs per exchange from the C master of fmu_master.c, compiled here against the FMU's headers."""
    import subprocess

    master = tmp / "fmu_master"
    headers = Path(fmu.folder) / "sources"
    subprocess.run(
        ["cc", "-O2", f"-I{headers}", str(Path(__file__).with_name("fmu_master.c")), "-o", str(master), "-ldl"],
        check=True,
    )
    binary = next((Path(fmu.folder) / "binaries").rglob("*.so"))
    out = subprocess.run(
        [
            str(master),
            str(binary),
            fmu.description.guid,
            repr(dt),
            str(len(inputs)),
            *map(str, inputs),
            str(len(outputs)),
            *map(str, outputs),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout)


if __name__ == "__main__":
    main()
