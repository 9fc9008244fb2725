"""Speed of a sweep: runs per second, scaling from 1 to N workers, overhead per run.

Usage: python benchmarks/bench_sweep.py [SWEEP] [--workers 1 2]

Runs the sweep (default ``sweep_ch7_mass_mc``: 3000 runs of 6.28 s at 10 kHz) on a fresh
LocalCluster for each worker count, into a temporary folder (nothing is resumed), and reports:

* wall s: ``tarek sweep``'s time from the first task to the last row (cluster start, the
  client's build of each experiment's code and writing the table included);
* runs/s and the speed-up over the first worker count;
* per run, on its worker: run s (config to row: building the plant, the simulation, the
  summary), sim s (the simulation loop alone, ``wall_time_s`` of the summary) and their
  difference, the overhead a run adds beyond its simulation;
* sweep overhead: workers x wall / runs - run s, the time per run spent outside the runs
  (scheduling, transfers, cluster start, the client).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from tarek.sweep import sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", nargs="?", default="sweep_ch7_mass_mc")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    print("| workers | runs | wall s | runs/s | speed-up | run ms | sim ms | run overhead ms | sweep overhead ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    first = None
    for workers in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            summary, _ = sweep(args.sweep, Path(tmp) / "out", workers=workers, plots=False, progress=False)
        session = summary["sessions"][-1]
        rate = session["runs_per_s"]
        first = first or rate
        run, sim = summary["mean_run_time_s"], summary["mean_simulation_time_s"]
        outside = workers * session["wall_time_s"] / session["runs"] - run
        print(
            f"| {workers} | {session['runs']} | {session['wall_time_s']:.1f} | {rate:.1f} | "
            f"{rate / first:.2f} | {1e3 * run:.1f} | {1e3 * sim:.1f} | {1e3 * (run - sim):.1f} | {1e3 * outside:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
