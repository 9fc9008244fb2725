"""Speed of closed-loop simulation: real-time factor and microseconds per control step.

Usage: python benchmarks/bench_sim.py [--repeat N] [--backend compiled|vm]

RTF = simulated seconds / wall seconds of the control loop (building the experiment,
writing outputs and start-up are excluded); us/step = loop wall time / control steps
(each step: measurement, pipeline step, and all plant RK4 sub-steps of one period).
The best of N (default 5) repeats is reported. build s = code generation plus C compilation of the
first repeat (0 when the library was cached: clear ``$TAREK_CACHE_DIR/lib`` to measure a new
build); start s = generating the loop's CasADi functions again and loading the cached library
(what a run adds to building the experiment once the library exists).
"""

from __future__ import annotations

import argparse
import time

from tarek.codegen.loop import ClosedLoop
from tarek.config.build import load_experiment

CASES = [
    ("ch7_pid_test1", "10 kHz plant / 1 kHz control", ["plant_step_s=1e-4", "control_rate_hz=1000"]),
    ("ch7_pid_test1", "10 kHz plant / 10 kHz control", ["plant_step_s=1e-4", "control_rate_hz=10000"]),
    ("ur5_pid", "5 kHz plant / 1 kHz control", []),
    ("ch7_smc", "10 kHz plant / 10 kHz control", []),
    ("ch7_smfc", "10 kHz plant / 10 kHz control", []),
    ("ur5_smfc", "5 kHz plant / 5 kHz control", []),
    ("ch9_tarek", "10 kHz, EKF 8 states", []),
    ("panda_tarek", "4 kHz plant / 1 kHz, EKF 57 states", []),
    ("panda_tarek_consistent", "4 kHz plant / 1 kHz, EKF 84 states", []),
]


def measure(config: str, overrides: list[str], repeat: int) -> tuple[float, float, int, float, float]:
    best, build = None, None
    for _ in range(repeat):
        experiment = load_experiment(config, overrides)
        result = experiment.run()
        build = result.build_time_s if build is None else build
        if best is None or result.wall_time_s < best[0]:
            best = (result.wall_time_s, experiment.config.duration, result.steps)
    wall, duration, steps = best
    experiment = load_experiment(config, overrides)
    start = time.perf_counter()
    if experiment.config.backend == "compiled":
        ClosedLoop(experiment.pipeline, experiment.plant)
    return duration / wall, 1e6 * wall / steps, steps, build, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--backend", choices=["compiled", "vm"], default="compiled")
    args = parser.parse_args()
    print(f"{'config':<23} {'rates':<36} {'RTF':>8} {'us/step':>9} {'steps':>7} {'build s':>8} {'start s':>8}")
    for config, label, overrides in CASES:
        rtf, us, steps, build, start = measure(config, [*overrides, f"backend={args.backend}"], args.repeat)
        print(f"{config:<23} {label:<36} {rtf:>8.2f} {us:>9.3f} {steps:>7} {build:>8.2f} {start:>8.2f}", flush=True)


if __name__ == "__main__":
    main()
