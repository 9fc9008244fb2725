"""Speed of a sweep: runs per second, scaling from 1 to N workers, overhead per run.

Usage: python benchmarks/bench_sweep.py [SWEEP] [--workers 1 2] [--old OLD_TREE] [--rounds 1]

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

With ``--old`` (a checkout of the commit to compare with: ``git worktree add /tmp/old <commit>``)
each worker count runs ``--rounds`` times on the old tree (its ``tarek`` imported through
``PYTHONPATH`` in a child process of this interpreter) and on the working tree, alternating, so
that a loaded machine slows both alike; compare their ratios, not their times.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve()


def _measure(name: str, workers: int) -> dict:
    from tarek.sweep import sweep

    with tempfile.TemporaryDirectory() as tmp:
        summary, _ = sweep(name, Path(tmp) / "out", workers=workers, plots=False, progress=False)
    session = summary["sessions"][-1]
    return {
        "runs": session["runs"],
        "wall": session["wall_time_s"],
        "rate": session["runs_per_s"],
        "run": summary["mean_run_time_s"],
        "sim": summary["mean_simulation_time_s"],
    }


def _child(tree: Path | None, name: str, workers: int) -> dict:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    out = subprocess.run(
        [sys.executable, str(HERE), name, "--child", str(workers)], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        raise SystemExit(f"the sweep on {tree or 'the working tree'} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", nargs="?", default="sweep_ch7_mass_mc")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--old", type=Path, help="checkout of the old commit, run alternating with the working tree")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        print(json.dumps(_measure(args.sweep, args.child)))
        return
    if args.old is not None and not (args.old / "tarek").is_dir():
        parser.error("--old: give the checkout of the old commit (a folder with tarek/)")
    sides = [("old", args.old.resolve()), ("new", None)] if args.old is not None else [("", None)]
    print(
        "| tree | workers | runs | wall s | runs/s | speed-up | run ms | sim ms | run overhead ms | sweep overhead ms |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    first: dict[str, float] = {}
    for workers in args.workers:
        for _ in range(args.rounds):
            for side, tree in sides:
                m = _child(tree, args.sweep, workers) if args.old is not None else _measure(args.sweep, workers)
                first.setdefault(side, m["rate"])
                outside = workers * m["wall"] / m["runs"] - m["run"]
                print(
                    f"| {side} | {workers} | {m['runs']} | {m['wall']:.1f} | {m['rate']:.1f} | "
                    f"{m['rate'] / first[side]:.2f} | {1e3 * m['run']:.1f} | {1e3 * m['sim']:.1f} | "
                    f"{1e3 * (m['run'] - m['sim']):.1f} | {1e3 * outside:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
