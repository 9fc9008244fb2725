"""Speed of the extended Kalman filter and of the TAREK loop.

Usage: python benchmarks/bench_ekf.py [--repeat N]

The Python filter (what Pipeline.step and the pythonfmu FMUs run; `tarek run` executes the
generated one, see bench_sim.py). EKF step = predict over one control period + measurement
update, timed on a recorded
run (best of N); RTF = simulated seconds per wall second of the whole closed loop.
"""

from __future__ import annotations

import argparse
import time

from tarek.experiment import load_experiment


CASES = [
    ("ch9_tarek", "ch9_tarek", []),
    ("panda_tarek", "panda_tarek", []),
    ("panda_tarek_consistent", "panda_tarek_consistent", []),
]


def ekf_step_us(config: str, overrides: list[str], repeat: int, steps: int = 3000) -> tuple[float, int]:
    rate = load_experiment(config, overrides).config.control_rate_hz
    experiment = load_experiment(config, [*overrides, f"duration={steps / rate}"])
    result = experiment.run()
    ekf = experiment.pipeline.estimator
    best = float("inf")
    for _ in range(repeat):
        state = ekf.initial_state(result.q_meas[0])
        start = time.perf_counter()
        for k in range(1, result.steps):
            ekf.step(state, result.q_meas[k], result.tau[k - 1])
        best = min(best, (time.perf_counter() - start) / (result.steps - 1))
    return 1e6 * best, state.x.size


def rtf(config: str, overrides: list[str], repeat: int) -> float:
    best = 0.0
    for _ in range(repeat):
        experiment = load_experiment(config, overrides)
        result = experiment.run()
        best = max(best, experiment.config.duration / result.wall_time_s)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for label, config, overrides in CASES:
        us, size = ekf_step_us(config, overrides, args.repeat)
        print(f"{label:<23} EKF step ({size} states): {us:7.1f} us   closed loop RTF: {rtf(config, overrides, args.repeat):5.2f}")


if __name__ == "__main__":
    main()
