"""Cost of the FMU shell: µs per pipeline step through fmpy versus in process.

Usage: python benchmarks/bench_fmu.py [CONFIG] [--steps N]

Both run the same measurement sequence (a recorded ch9_tarek run by default). "FMU" is one
setReal (q_meas, and v_meas without an estimator) + doStep + one getReal (tau and the
estimates), the traffic of a co-simulation master; "in process" is Pipeline.step. The difference is what the FMU adds per step.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tarek.experiment import load_experiment
from tarek.fmu import build_fmu
from tarek.fmu.cosim import FMUInstance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", nargs="?", default="ch9_tarek")
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    experiment = load_experiment(args.config)
    dt = experiment.pipeline.dt
    experiment = load_experiment(args.config, [f"duration={args.steps * dt}"])
    record = experiment.run()
    z = record.q_meas
    pipeline = experiment.pipeline
    pipeline.reset()
    start = time.perf_counter()
    for k in range(record.steps):
        pipeline.step(k * dt, z[k], record.v_meas[k])
    in_process = (time.perf_counter() - start) / record.steps
    with tempfile.TemporaryDirectory() as tmp:
        fmu = FMUInstance(build_fmu(args.config, Path(tmp)))
        n = experiment.plant_model.n
        tau = fmu.refs("tau", n)
        outputs = tau + (fmu.refs("q_hat", n) + fmu.refs("v_hat", n) if pipeline.estimator is not None else [])
        # one setReal for all inputs, one getReal for all outputs: what an efficient master does
        inputs = fmu.refs("q_meas", n) + (fmu.refs("v_meas", n) if pipeline.estimator is None else [])
        values = z if pipeline.estimator is not None else np.hstack([z, record.v_meas])
        s = fmu.slave
        start = time.perf_counter()
        for k in range(record.steps):
            s.setReal(inputs, values[k].tolist())
            s.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
            s.getReal(outputs)
        through_fmu = (time.perf_counter() - start) / record.steps
        fmu.close()
    print(f"{args.config}: in process {1e6 * in_process:.1f} us/step, through the FMU {1e6 * through_fmu:.1f} us/step, "
          f"the FMU adds {1e6 * (through_fmu - in_process):.1f} us/step")


if __name__ == "__main__":
    main()
