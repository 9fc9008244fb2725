"""Speed of the SMC/SMFC gain design: an old commit against the working tree, side by side.

Usage: python benchmarks/bench_design.py OLD_TREE [--rounds 3] [--repeat 5] [--configs ...]
       [--mc-runs 200] [--mc-rounds 1] [--workers 2]

``OLD_TREE`` is a checkout of the commit to compare with (``git worktree add /tmp/old <commit>``);
its ``tarek`` is imported through ``PYTHONPATH`` by child processes of this same interpreter, the
working tree's by the others, alternating old and new in every round (the machine's load hits
both alike). Each child builds the config's pipeline once (its gains designed without the memo,
recording the design's inputs), then times the design ``--repeat`` times from those inputs:

* first s: the first design in the process (what ``tarek run`` waits for on a new design);
* best s: the best of the repeats;
* ratio: old / new of the best over all rounds.

Then the Monte Carlo over the controller's model: ``--mc-runs`` runs of ch7_smfc with
``controller_model.mass_scale`` uniform in [0.8, 1.2] (each run a new design: the memo never
has it) swept on ``--workers`` local workers: wall time old / new, and the CPU time of the sweep
(client and workers, user + system: what a loaded machine does not inflate as it does the wall
time). Each round draws a new seed, so neither side finds the previous round's designs in the
memo.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIGS = ["ch7_smfc", "ch7_smc", "ur5_smfc", "panda_smc", "xarm7_smfc"]
HERE = Path(__file__).resolve()


def _child_design(name: str, repeat: int) -> dict:
    from unittest import mock

    from tarek.config import find_config, load_config
    from tarek.config.build import build_pipeline, load_robot

    config, file = load_config(find_config(name))
    robot = load_robot(config, file)
    captured: list = []

    def capture(design, *args):
        start = time.perf_counter()
        gains = design(*args)
        captured.append((design, args, time.perf_counter() - start))
        return gains

    with mock.patch("tarek.control.smc.stored_gains", capture), mock.patch("tarek.control.smfc.stored_gains", capture):
        build_pipeline(config, file, robot)
    design, args, first = captured[0]
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        design(*args)
        times.append(time.perf_counter() - start)
    return {"first": first, "best": min(times)}


def _child_sweep(runs: int, seed: int, workers: int) -> dict:
    import resource

    from tarek.sweep import sweep

    def cpu() -> float:  # this process and its finished children (the local cluster's workers)
        both = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
        return sum(r.ru_utime + r.ru_stime for r in both)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep_ch7_smfc_mass_scale.yaml"
        path.write_text(
            "description: ch7_smfc on controller models of random mass scale (one gain design per run)\n"
            "experiment: ch7_smfc\n"
            f"random:\n  samples: {runs}\n  seed: {seed}\n"
            "  keys:\n    controller_model.mass_scale: {uniform: [0.8, 1.2]}\n"
        )
        start, cpu_start = time.perf_counter(), cpu()
        summary, _ = sweep(path, Path(tmp) / "out", workers=workers, plots=False, progress=False)
        wall, cpu_s = time.perf_counter() - start, cpu() - cpu_start
    session = summary["sessions"][-1]
    return {
        "wall": wall,
        "cpu": cpu_s,
        "sweep_wall": session["wall_time_s"],
        "status": summary["status"],
        "mean_run_s": summary.get("mean_run_time_s"),
    }


def _run(tree: Path | None, *args: str) -> dict:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    out = subprocess.run(
        [sys.executable, str(HERE), "--child", *args], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        raise SystemExit(f"child {args} ({'old' if tree else 'new'}) failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, nargs="?", help="checkout of the old commit")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--configs", nargs="*", default=CONFIGS)
    parser.add_argument("--mc-runs", type=int, default=200)
    parser.add_argument("--mc-rounds", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, *rest = args.child
        result = _child_design(rest[0], int(rest[1])) if kind == "design" else _child_sweep(*map(int, rest))
        print(json.dumps(result))
        return
    if args.old is None or not (args.old / "tarek").is_dir():
        parser.error("give the checkout of the old commit (a folder with tarek/)")
    old_tree = args.old.resolve()
    print("| config | old first s | new first s | old best s | new best s | old / new (best) |")
    print("|---|---|---|---|---|---|")
    for name in args.configs:
        best: dict[str, dict] = {"old": {}, "new": {}}
        for _ in range(args.rounds):
            for side, tree in (("old", old_tree), ("new", None)):
                r = _run(tree, "design", name, str(args.repeat))
                for key in ("first", "best"):
                    best[side][key] = min(best[side].get(key, float("inf")), r[key])
        o, n = best["old"], best["new"]
        print(
            f"| {name} | {o['first']:.3f} | {n['first']:.4f} | {o['best']:.3f} | {n['best']:.4f} | "
            f"{o['best'] / n['best']:.0f} |",
            flush=True,
        )
    if args.mc_runs:
        print("\n| Monte Carlo round | runs | workers | old wall s | new wall s | old / new | old CPU s | new CPU s |")
        print("|---|---|---|---|---|---|---|---|")
        for i in range(args.mc_rounds):
            seed = int.from_bytes(os.urandom(4), "little")
            old = _run(old_tree, "sweep", str(args.mc_runs), str(seed), str(args.workers))
            new = _run(None, "sweep", str(args.mc_runs), str(seed), str(args.workers))
            print(
                f"| {i + 1} | {args.mc_runs} | {args.workers} | {old['wall']:.1f} | {new['wall']:.1f} | "
                f"{old['wall'] / new['wall']:.1f} | {old['cpu']:.1f} | {new['cpu']:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
