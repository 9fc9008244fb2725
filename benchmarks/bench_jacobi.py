"""What a Jacobi master does to each shipped controller, against `tarek run`.

Usage: python benchmarks/bench_jacobi.py [CONFIG ...]

`tarek cosim` (and fmusim, and any master that steps the pipeline before the plant and passes
the torque on within the same communication step: Gauss-Seidel order) reproduces `tarek run`
bit for bit. A Jacobi master (libcosim, OMSimulator) steps both FMUs from the same point and
exchanges outputs after the step, so the plant holds each torque one control period late: a
delay of T in the loop. This script runs each config's full duration both ways (fmpy, the
pipeline and plant FMUs, communication step = control period) and prints the largest position
difference, the largest torque difference relative to the peak torque, and the median
step-to-step change of the torque (chattering) in both runs.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from tarek.config.build import load_experiment
from tarek.fmu import build_fmu
from tarek.fmu.cosim import jacobi

CASES = ["ch7_pid_test1", "ch7_smc", "ch7_smfc", "ch9_tarek"]


def main(configs: list[str]) -> None:
    print(
        f"{'config':<15} {'max |dq| (deg)':>15} {'max |dtau|/peak':>16} {'median |step dtau| run / Jacobi (N m)':>40}"
    )
    for config in configs:
        experiment = load_experiment(config)
        run = experiment.run()
        with tempfile.TemporaryDirectory() as tmp:
            pipeline, plant = build_fmu(config, Path(tmp)), build_fmu(config, Path(tmp), plant=True)
            rows = jacobi(pipeline, plant, run.steps, experiment.pipeline.dt)
        n = run.q.shape[1]
        # row k of the Jacobi run: q after step k, the torque computed at step k
        dq = np.abs(rows[:-1, :n] - run.q[1:]).max()
        tau = rows[:, n:]
        dtau = np.abs(tau - run.tau).max() / np.abs(run.tau).max()
        chatter_run = np.median(np.abs(np.diff(run.tau, axis=0)))
        chatter_jacobi = np.median(np.abs(np.diff(tau, axis=0)))
        print(
            f"{config:<15} {np.rad2deg(dq):>15.3g} {dtau:>16.3g} {chatter_run:>19.3g} / {chatter_jacobi:<18.3g}",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:] or CASES)
