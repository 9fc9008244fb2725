"""An importer nobody on the project wrote: libcosim (through libcosimpy) couples the pipeline and
plant FMUs with its fixed-step Jacobi algorithm and agrees with the same Jacobi scheme in fmpy.
"""

import subprocess

import numpy as np
import pytest

from tarek.fmu.cosim import jacobi

LIBCOSIM_MASTER = """
import json, sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
pipeline_fmu, plant_fmu, dt, steps = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
execution = CosimExecution.from_step_size(step_size=int(round(dt * 1e9)))  # nanoseconds
ip = execution.add_local_slave(CosimLocalSlave(fmu_path=pipeline_fmu, instance_name="pipeline"))
iq = execution.add_local_slave(CosimLocalSlave(fmu_path=plant_fmu, instance_name="plant"))
vp = {v.name.decode(): v.reference for v in execution.slave_variables(ip)}
vq = {v.name.decode(): v.reference for v in execution.slave_variables(iq)}
for i in (1, 2):
    execution.connect_real_variables(iq, vq[f"q[{i}]"], ip, vp[f"q_meas[{i}]"])
    execution.connect_real_variables(iq, vq[f"v[{i}]"], ip, vp[f"v_meas[{i}]"])
    execution.connect_real_variables(ip, vp[f"tau[{i}]"], iq, vq[f"tau[{i}]"])
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
rows = []
for _ in range(steps):
    assert execution.step(1)
    q = observer.last_real_values(iq, [vq["q[1]"], vq["q[2]"]])
    rows.append(q + observer.last_real_values(ip, [vp["tau[1]"], vp["tau[2]"]]))
print("ROWS " + json.dumps(rows), flush=True)
"""


def test_independent_importer_libcosim_agrees_with_fmpy(fmus):
    """libcosim (the Open Simulation Platform's C++ master, via libcosimpy) against fmpy running the
    same fixed-step Jacobi algorithm (tarek.fmu.cosim.jacobi): equal to 1e-9 relative over the
    whole 6.28 s run (libcosim counts time in integer nanoseconds, so the pipeline evaluates its
    trajectory at times that differ in the last bits). libcosim runs in its own process (its own
    C++ runtime). What the Jacobi order does to the run, against tarek run:
    benchmarks/bench_jacobi.py and docs/fmu.md."""
    import json
    import sys

    pytest.importorskip("libcosimpy")
    pipeline_fmu, plant_fmu = fmus["ch7_smfc"]
    dt, steps = 1e-4, 62800  # the whole run (6.28 s)
    expected = jacobi(pipeline_fmu, plant_fmu, steps, dt)
    run = subprocess.run(
        [
            sys.executable,
            "-c",
            LIBCOSIM_MASTER,
            str(pipeline_fmu.resolve()),
            str(plant_fmu.resolve()),
            str(dt),
            str(steps),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = [line for line in run.stdout.splitlines() if line.startswith("ROWS ")]
    assert lines, run.stdout[-2000:] + run.stderr[-2000:]
    got = np.array(json.loads(lines[0][5:]))
    assert got.shape == expected.shape
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()
    assert np.abs(got[-1, :2] - np.deg2rad(25.0)).max() < 0.1  # and it tracks (sanity)
