"""Speed of closed-loop simulation: real-time factor and microseconds per control step.

Usage: python benchmarks/bench_sim.py [--repeat N]

RTF = simulated seconds / wall seconds of the control loop (building the experiment,
writing outputs and start-up are excluded); us/step = loop wall time / control steps
(each step: measurement, pipeline step, and all plant RK4 sub-steps of one period).
The best of N repeats is reported.
"""

from __future__ import annotations

import argparse

from tarek.experiment import load_experiment

CASES = [
    ("ch7_pid_test1", "10 kHz plant / 1 kHz control", ["plant_step_s=1e-4", "control_rate_hz=1000"]),
    ("ch7_pid_test1", "10 kHz plant / 10 kHz control", ["plant_step_s=1e-4", "control_rate_hz=10000"]),
    ("ur5_pid", "5 kHz plant / 1 kHz control", []),
    ("ch7_smc", "10 kHz plant / 10 kHz control", []),
    ("ch7_smfc", "10 kHz plant / 10 kHz control", []),
]


def measure(config: str, overrides: list[str], repeat: int) -> tuple[float, float, int]:
    best = None
    for _ in range(repeat):
        experiment = load_experiment(config, overrides)
        result = experiment.run()
        if best is None or result.wall_time_s < best[0]:
            best = (result.wall_time_s, experiment.config.duration, result.steps)
    wall, duration, steps = best
    return duration / wall, 1e6 * wall / steps, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'config':<16} {'rates':<32} {'RTF':>8} {'us/step':>9} {'steps':>7}")
    for config, label, overrides in CASES:
        rtf, us, steps = measure(config, overrides, args.repeat)
        print(f"{config:<16} {label:<32} {rtf:>8.2f} {us:>9.1f} {steps:>7}")


if __name__ == "__main__":
    main()
