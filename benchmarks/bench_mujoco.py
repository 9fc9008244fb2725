"""tarek's closed loop on a MuJoCo plant against MuJoCo's own C loop, the same model side by side.

Usage: python benchmarks/bench_mujoco.py [--repeat N] [--duration S]

For each case, the same ``mjModel`` (the one tarek's plant simulates: loaded by
``tarek.dynamics.mujoco_model``, with the config's timestep and integrator, saved as MJB) runs

- in **MuJoCo's own loop**: ``benchmarks/mujoco_loop.c``, compiled here against the ``mujoco``
  wheel's headers and ``libmujoco``: ``mj_step`` with a trivial PD controller written in C, its
  torque held for the same number of plant steps as tarek's control period;
- in **tarek's loop**: ``tarek run`` of the config with ``plant.engine: mujoco``, the generated
  pipeline (trajectory, controller, filter) and ``mj_step`` in one compiled call.

Both are timed around the loop alone (no building, loading or writing), alternating, best of N
(default 5). Reported: microseconds per plant step of each, and tarek's added time as a
fraction of MuJoCo's own step. The issue's target: at most +50 % for PID.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

CASES = [
    ("PID", "ch7_pid_mujoco", []),
    ("SMC", "ch7_smc_mujoco", []),
    ("SMFC", "ch7_smfc_mujoco", []),
    ("TAREK (EKF 8 states + SMFC)", "ch9_tarek_mujoco", []),
    ("PID, UR5 URDF in MuJoCo", "ur5_pid", ["plant.engine=mujoco", "plant.model=ur5", "plant.integrator=RK4"]),
]
LOOP_C = Path(__file__).with_name("mujoco_loop.c")


def mujoco_loop(folder: Path) -> Path:
    """MuJoCo's own loop, compiled against the wheel."""
    from tarek.codegen.compiler import c_compiler
    from tarek.simulation.mujoco_plant import mujoco_library

    wheel, include, library = mujoco_library()
    binary = folder / "mujoco_loop"
    cc = c_compiler() or "cc"
    command = [cc, "-O3", "-march=native", f"-I{include}", str(LOOP_C), "-o", str(binary)]
    subprocess.run([*command, f"-L{wheel}", f"-l:{library}", f"-Wl,-rpath,{wheel}", "-lm"], check=True)
    return binary


def main() -> None:
    import mujoco

    from tarek.config.build import load_experiment

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds of each run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        loop = mujoco_loop(folder)
        print(f"{'case':<30} {'model':<28} {'steps':>7} {'MuJoCo us':>10} {'tarek us':>9} {'added':>7}")
        for label, config, sets in CASES:
            overrides = [*sets, f"duration={args.duration}"]
            experiment = load_experiment(config, overrides)
            plant = experiment.plant
            substeps = round(1.0 / (experiment.config.control_rate_hz * plant.dt))
            model_file = folder / f"{config}.mjb"
            mujoco.mj_saveModel(plant.model, str(model_file), None)
            best_mujoco = best_tarek = float("inf")
            steps = 0
            for _ in range(args.repeat):
                result = load_experiment(config, overrides).run()
                steps = result.steps * substeps
                best_tarek = min(best_tarek, 1e6 * result.wall_time_s / steps)
                out = subprocess.run(
                    [str(loop), str(model_file), str(steps), str(substeps), "50", "5", "1"],
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout
                best_mujoco = min(best_mujoco, float(out.split()[0]) / 1e3)
            added = best_tarek / best_mujoco - 1.0
            print(
                f"{label:<30} {plant.model_path.name:<28} {steps:>7} {best_mujoco:>10.3f} {best_tarek:>9.3f} "
                f"{added:>+7.0%}",
                flush=True,
            )


if __name__ == "__main__":
    main()
