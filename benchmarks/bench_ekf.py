"""Speed of the TAREK pipeline stepped from Python: one ``Pipeline.step`` call per sample.

Usage: python benchmarks/bench_ekf.py [--repeat N]

``Pipeline.step`` is one call of the generated step (filter predict + update, controller,
saturation), as the FMU and a user's own loop make it; timed over the measurements of a
recorded run (best of N), against the same step inside the compiled closed loop
(``tarek run``; its µs per control step include the plant's RK4 sub-steps).
"""

from __future__ import annotations

import argparse
import time

from tarek.config.build import load_experiment

CASES = ["ch9_tarek", "panda_tarek", "panda_tarek_consistent"]


def step_us(config: str, repeat: int, steps: int = 3000) -> tuple[float, float, int]:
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'config':<23} {'Pipeline.step us':>17} {'in the loop us':>15}")
    for config in CASES:
        step, loop, _ = step_us(config, args.repeat)
        print(f"{config:<23} {step:>17.1f} {loop:>15.1f}", flush=True)


if __name__ == "__main__":
    main()
