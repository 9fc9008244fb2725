"""``tarek bench-controller DIR``: the timing of an exported controller's step, as a measured
artifact: ``bench/bench.c`` (10^6 ``do_step`` calls on recorded inputs, each timed with
CLOCK_MONOTONIC) compiled with the build flags, run, and its figures written into the
manifest."""

from __future__ import annotations

import json
import platform
import subprocess
import tempfile
from pathlib import Path

from tarek.codegen.compiler import c_compiler, run_build
from tarek.errors import BuildError, ConfigError

__all__ = ["bench_controller", "cpu_model"]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def bench_controller(folder: str | Path) -> dict:
    """Compile and run the bench of the exported controller in ``folder``; its figures (p50, p99,
    p99.9, max in µs, whether memory was locked and SCHED_FIFO granted, the machine) are also
    written into ``manifest.json``'s ``timing``."""
    folder = Path(folder)
    manifest_path = folder / "manifest.json"
    if not manifest_path.is_file():
        raise ConfigError(f"{folder}: no manifest.json: give a folder written by tarek export-controller")
    manifest = json.loads(manifest_path.read_text())
    cc = c_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install gcc)")
    with tempfile.TemporaryDirectory(prefix="tarek_bench_") as tmp:
        exe = Path(tmp) / "bench"
        sources = [folder / "bench" / "bench.c", folder / "src" / "block.c", folder / "src" / "generated.c"]
        include = [f"-I{folder / 'include'}", f"-I{folder / 'src'}"]
        run_build([cc, *manifest["build_flags"], *include, *map(str, sources), "-o", str(exe), "-lm"], "the bench")
        done = subprocess.run([str(exe)], capture_output=True, text=True, check=True)
    timing = json.loads(done.stdout)
    timing["cpu"] = cpu_model()
    timing["notes"] = done.stderr.strip().splitlines()
    manifest["timing"] = timing
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    return timing
