"""Speed of the compiled closed loop: an old commit against the working tree, side by side.

Usage: python benchmarks/bench_loop.py [--old REV] [--rounds 5] [--repeat 3] [--configs ...]
       [--count-duration 0.05] [--no-count]

``--old`` (default: the merge base of ``HEAD`` and ``main``) is checked out into a temporary git
worktree (removed at the end); its ``tarek`` is imported through ``PYTHONPATH`` by child processes
of this same interpreter, the working tree's by the others, alternating old and new in every
round (the machine's load hits both alike). Each child builds its experiment once (compiling the
loop if the shared cache does not have it yet), then runs it ``--repeat`` times; the best loop
wall time of all rounds gives

* us/plant step: the loop's wall time over its plant (RK4) steps, control steps included;
* CPU us: the same with the loop's clock (``tarek.codegen.loop.time.perf_counter``) made this
  thread's CPU time for ``--repeat`` more runs: what other jobs' preemptions do not inflate;
* RTF: simulated seconds over loop wall seconds; old / new: ratios of the bests.

Then the instructions (``--no-count`` leaves them out): ``perf stat`` cannot count on every
machine (a container without hardware counters), so a child runs under ``valgrind
--tool=callgrind`` with instrumentation off until the loop's run (a tiny library of callgrind's
client requests, compiled here, turns it on around ``experiment.run()``), on a run of
``--count-duration`` simulated seconds; what the loop's library executed counts, with what its
calls into other libraries (libm) cost:

* instr/plant step: every instruction of the loop (control, RK4 steps, recording) over the plant steps;
* plant fn: the generated ``plant`` function's instructions per call (one RK4 step);
* libm %: the share of the loop's instructions spent in the C math library (glibc's sin/cos).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

CONFIGS = ["ch7_pid_test1", "ur5_pid", "ch7_smfc", "panda_smc"]
HERE = Path(__file__).resolve()
REPO = HERE.parents[1]

_CLIENT = """#include <valgrind/callgrind.h>
void bench_instrument_on(void) { CALLGRIND_START_INSTRUMENTATION; }
void bench_instrument_off(void) { CALLGRIND_STOP_INSTRUMENTATION; }
"""


def _plant_steps(experiment, result) -> int:
    return result.steps * int(round(experiment.pipeline.dt / experiment.plant.dt))


def _child_time(name: str, repeat: int) -> dict:
    import time
    import types

    import tarek.codegen.loop as loop_module
    from tarek.config.build import load_experiment

    experiment = load_experiment(name, ["backend=compiled"])
    experiment.run()  # builds (or loads) the loop
    wall = min(experiment.run().wall_time_s for _ in range(repeat))
    clock = loop_module.time
    loop_module.time = types.SimpleNamespace(perf_counter=time.thread_time)  # type: ignore[assignment]
    try:  # the loop's clock made this thread's CPU time: a loaded machine's preemptions left out
        result = min((experiment.run() for _ in range(repeat)), key=lambda r: r.wall_time_s)
    finally:
        loop_module.time = clock
    return {
        "wall": wall,
        "cpu": result.wall_time_s,
        "plant_steps": _plant_steps(experiment, result),
        "duration": experiment.config.duration,
    }


def _child_count(name: str, duration: float, client: str) -> dict:
    import ctypes

    from tarek.config.build import load_experiment

    experiment = load_experiment(name, ["backend=compiled", f"duration={duration}"])
    experiment.run()
    lib = ctypes.CDLL(client)
    lib.bench_instrument_on()
    result = experiment.run()
    lib.bench_instrument_off()
    return {"plant_steps": _plant_steps(experiment, result)}


def _env(tree: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _child(tree: Path, args: list[str], prefix: tuple[str, ...] = ()) -> dict:
    cmd = [*prefix, sys.executable, str(HERE), "--child", *args]
    out = subprocess.run(cmd, env=_env(tree), capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"child {args} in {tree} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _callgrind_costs(path: Path, target: str) -> tuple[int, int, dict[str, int]]:
    """Instructions of a callgrind profile: executed in the object file named ``target`` (its own,
    then what its functions' calls into other objects cost, libm's among them: the ``calls=``
    lines of the format, inclusive) and inclusive per function name."""
    names: dict[str, dict[str, str]] = {"ob": {}, "fn": {}}
    own = called = libm = 0
    inclusive: dict[str, int] = {}
    ob = fn = callee_ob = ""
    after_call = False
    for line in path.read_text().splitlines():
        key, eq, value = line.partition("=")
        if eq and key in ("ob", "cob", "fn", "cfn", "fl", "fi", "fe", "cfi", "cfl"):
            kind = key.lstrip("c") if key in ("cob", "cfn") else key
            m = re.match(r"\((\d+)\)\s*(.*)", value)
            name = value
            if m and kind in names:
                name = names[kind].setdefault(m.group(1), m.group(2)) or names[kind][m.group(1)]
            if key == "ob":
                ob = callee_ob = name
            elif key == "cob":
                callee_ob = name
            elif key == "fn":
                fn = name
            continue
        if key == "calls" and eq:
            after_call = True
            continue
        parts = line.split()
        if len(parts) >= 2 and re.match(r"^[+*-]?\d*$", parts[0]) and parts[1].isdigit():
            cost = int(parts[1])
            inclusive[fn] = inclusive.get(fn, 0) + cost
            if Path(ob).name == target:
                if not after_call:
                    own += cost
                elif Path(callee_ob).name != target:
                    called += cost
                    libm += cost if Path(callee_ob).name.startswith("libm.") else 0
            if after_call:
                callee_ob, after_call = ob, False
    return own + called, libm, inclusive


def _count(tree: Path, name: str, duration: float, client: str, tmp: Path) -> dict:
    """Instructions of the loop per plant step, of one call of ``plant``, and libm's share."""
    out = tmp / "callgrind.out"
    prefix = ("valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}")
    steps = _child(tree, ["count", name, str(duration), client], prefix)["plant_steps"]
    total, libm, inclusive = _callgrind_costs(out, "loop.so")
    out.unlink()
    return {"loop": total / steps, "plant": inclusive.get("plant", 0) / steps, "libm": 100.0 * libm / total}


def _old_tree(rev: str, tmp: Path) -> Path:
    tree = tmp / "old"
    subprocess.run(
        ["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), rev], check=True, capture_output=True
    )
    return tree


def _client_library(tmp: Path) -> str:
    source, lib = tmp / "client.c", tmp / "client.so"
    source.write_text(_CLIENT)
    subprocess.run(["cc", "-O1", "-shared", "-fPIC", "-o", str(lib), str(source)], check=True)
    return str(lib)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", help="the commit to compare with (default: merge base of HEAD and main)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--configs", nargs="*", default=CONFIGS)
    parser.add_argument("--count-duration", type=float, default=0.05, help="simulated seconds of the counted run")
    parser.add_argument("--no-count", action="store_true", help="leave out the instruction counts (valgrind)")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, name, *rest = args.child
        result = _child_time(name, int(rest[0])) if kind == "time" else _child_count(name, float(rest[0]), rest[1])
        print(json.dumps(result))
        return
    rev = (
        args.old
        or subprocess.run(
            ["git", "-C", str(REPO), "merge-base", "HEAD", "main"], capture_output=True, text=True, check=True
        ).stdout.strip()
    )
    count = not args.no_count and shutil.which("valgrind") is not None
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # a killed benchmark still removes its worktree
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        old = _old_tree(rev, tmp)
        try:
            sides = (("old", old), ("new", REPO))
            print(f"old: {rev[:12]}  new: working tree of {REPO.name}")
            print(
                "| config | old us/plant step | new us/plant step | old / new | old CPU us | new CPU us | "
                "old / new CPU | old RTF | new RTF |"
            )
            print("|---|---|---|---|---|---|---|---|---|")
            for name in args.configs:
                best: dict[str, dict] = {}
                for _ in range(args.rounds):
                    for side, tree in sides:
                        r = _child(tree, ["time", name, str(args.repeat)])
                        kept = best.setdefault(side, r)
                        kept["wall"], kept["cpu"] = min(kept["wall"], r["wall"]), min(kept["cpu"], r["cpu"])
                o, n = (best[s] for s in ("old", "new"))
                uo, un, co, cn = (1e6 * r[k] / r["plant_steps"] for k in ("wall", "cpu") for r in (o, n))
                print(
                    f"| {name} | {uo:.3f} | {un:.3f} | {uo / un:.2f} | {co:.3f} | {cn:.3f} | {co / cn:.2f} | "
                    f"{o['duration'] / o['wall']:.0f} | {n['duration'] / n['wall']:.0f} |",
                    flush=True,
                )
            if count:
                client = _client_library(tmp)
                print(
                    "\n| config | old instr/plant step | new instr/plant step | old / new | old plant fn | "
                    "new plant fn | old libm % | new libm % |"
                )
                print("|---|---|---|---|---|---|---|---|")
                for name in args.configs:
                    o, n = (_count(tree, name, args.count_duration, client, tmp) for _, tree in sides)
                    print(
                        f"| {name} | {o['loop']:.0f} | {n['loop']:.0f} | {o['loop'] / n['loop']:.2f} | "
                        f"{o['plant']:.0f} | {n['plant']:.0f} | {o['libm']:.0f} | {n['libm']:.0f} |",
                        flush=True,
                    )
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(old)], capture_output=True)


if __name__ == "__main__":
    main()
