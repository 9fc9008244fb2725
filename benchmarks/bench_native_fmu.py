"""Speed and size of the native FMUs (tarek.fmu.native) from fmpy.

Usage: python benchmarks/bench_native_fmu.py [CONFIG ...]   (default: ch9_tarek ch7_smfc)

One exchange = fmi2SetReal of the measurement + fmi2DoStep + fmi2GetReal of tau, through fmpy's
FMI functions on ctypes buffers made once; best of 5 replays of 5000 steps from a saved FMU
state. Also: fmi2Instantiate time and the FMU's size.
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
import time

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tarek.fmu.native import build_native_fmu


def measure(config: str, folder: str, steps: int = 5000, repeat: int = 5) -> tuple[float, float, int]:
    path = build_native_fmu(config, folder)
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    start = time.perf_counter()
    fmu.instantiate()
    instantiate = time.perf_counter() - start
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    dt = float(md.defaultExperiment.stepSize)
    inputs = [vr[f"q_meas[{i}]"] for i in (1, 2)] + [vr[f"v_meas[{i}]"] for i in (1, 2) if f"v_meas[{i}]" in vr]
    outputs = [vr["tau[1]"], vr["tau[2]"]]
    vin, vout = (ctypes.c_uint * len(inputs))(*inputs), (ctypes.c_uint * 2)(*outputs)
    xin, xout = (ctypes.c_double * len(inputs))(*([0.43] * len(inputs))), (ctypes.c_double * 2)()
    saved = fmu.getFMUstate()
    best = float("inf")
    for _ in range(repeat):
        fmu.setFMUstate(saved)
        start = time.perf_counter()
        for k in range(steps):
            fmu.fmi2SetReal(fmu.component, vin, len(inputs), xin)
            fmu.fmi2DoStep(fmu.component, k * dt, dt, 1)
            fmu.fmi2GetReal(fmu.component, vout, 2, xout)
        best = min(best, (time.perf_counter() - start) / steps)
    fmu.terminate()
    fmu.freeInstance()
    return 1e6 * best, 1e3 * instantiate, os.path.getsize(path)


def main() -> None:
    configs = sys.argv[1:] or ["ch9_tarek", "ch7_smfc"]
    print(f"{'config':<12} {'exchange us':>12} {'instantiate ms':>15} {'size KB':>8}")
    with tempfile.TemporaryDirectory() as folder:
        for config in configs:
            us, ms, size = measure(config, folder)
            print(f"{config:<12} {us:>12.2f} {ms:>15.3f} {size // 1024:>8}", flush=True)


if __name__ == "__main__":
    main()
