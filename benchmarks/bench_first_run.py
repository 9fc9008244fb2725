"""The first ``tarek run`` on a new machine: an old commit against the working tree, from empty caches.

Usage: python benchmarks/bench_first_run.py OLD_TREE [--rounds 1] [--config ch9_tarek]

``OLD_TREE`` is a checkout of the commit to compare with (``git worktree add /tmp/old <commit>``);
its ``tarek`` is imported through ``PYTHONPATH`` by a child process of this same interpreter, the
working tree's by the other, alternating old and new in every round, each with a new empty
``TAREK_CACHE_DIR`` (the shared cache is never touched). A round runs ``tarek run CONFIG
--no-plots`` once per side and prints, from the time-stamped lines tarek writes to stderr:

* total s: process start to exit;
* generator s: the dynamics generator's build (its own "built in" line);
* loop C s: the generated loop's C compilation (the "compiled, built in" of the report);
* rest s: the remainder (imports, the generation of the arm's functions, the fuzzy table, the
  simulation, the outputs);
* CPU s: user + system time of the run and its compilers (what a loaded machine inflates less
  than the wall time; the build runs two compilers at a time, so on an idle 2-core machine the
  wall time of the generator is about half its CPU time).

Every build compiles the generator from nothing: a round takes minutes.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NEW_TREE = Path(__file__).resolve().parents[1]


def first_run(tree: Path, config: str) -> dict:
    """One ``tarek run`` of ``tree``'s code from an empty cache: the split of its time."""
    with tempfile.TemporaryDirectory(prefix="tarek-cache-") as cache, tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "TAREK_CACHE_DIR": cache, "PYTHONPATH": str(tree)}
        code = "import sys; from tarek.apps.cli import main; sys.exit(main())"
        cmd = [sys.executable, "-c", code, "run", config, "--no-plots", "--quiet", "--out", out]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        total = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: tarek run failed:\n{proc.stderr[-2000:]}")
    text = proc.stdout + proc.stderr
    generator = re.search(r"dynamics generator built in (\d+) s", text)
    loop = re.search(r"compiled, built in ([\d.]+) s", text)
    gen_s = float(generator.group(1)) if generator else 0.0
    loop_s = float(loop.group(1)) if loop else 0.0
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"total": total, "generator": gen_s, "loop": loop_s, "rest": total - gen_s - loop_s, "cpu": cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old_tree", type=Path)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--config", default="ch9_tarek")
    args = parser.parse_args()
    rows: dict[str, list[dict]] = {"old": [], "new": []}
    print(f"{'round':>5} {'side':>4} {'total s':>8} {'generator s':>12} {'loop C s':>9} {'rest s':>7} {'CPU s':>7}")
    for r in range(args.rounds):
        sides = [("new", NEW_TREE), ("old", args.old_tree)]
        for side, tree in sides if r % 2 == 0 else sides[::-1]:
            row = first_run(tree, args.config)
            rows[side].append(row)
            print(
                f"{r:>5} {side:>4} {row['total']:8.1f} {row['generator']:12.0f} {row['loop']:9.1f} "
                f"{row['rest']:7.1f} {row['cpu']:7.1f}",
                flush=True,
            )
    best = {side: min(rows[side], key=lambda row: row["total"]) for side in rows}
    print(
        f"best total old/new: {best['old']['total']:.1f} / {best['new']['total']:.1f} s = "
        f"{best['old']['total'] / best['new']['total']:.2f}x; CPU "
        f"{best['old']['cpu']:.0f} / {best['new']['cpu']:.0f} s = {best['old']['cpu'] / best['new']['cpu']:.2f}x"
    )


if __name__ == "__main__":
    main()
