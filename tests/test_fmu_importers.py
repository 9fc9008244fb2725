"""An importer nobody on the project wrote: libcosim (through libcosimpy) couples the pipeline and
plant FMUs with its fixed-step Jacobi algorithm and agrees with the same Jacobi scheme in fmpy.
"""

import subprocess

import numpy as np
import pytest

from tarek.fmu.cosim import FMUInstance


def _fmpy_jacobi(pipeline_fmu, plant_fmu, steps, dt):
    """A Jacobi master with fmpy: both FMUs step from the same communication point, then outputs
    are exchanged (libcosim's fixed-step algorithm), so the plant sees the torque one period late."""
    pipe, plant = FMUInstance(pipeline_fmu), FMUInstance(plant_fmu)
    try:
        q_out, v_out, tau_in = plant.refs("q", 2), plant.refs("v", 2), plant.refs("tau", 2)
        q_meas, v_meas, tau_out = pipe.refs("q_meas", 2), pipe.refs("v_meas", 2), pipe.refs("tau", 2)
        pipe.slave.setReal(q_meas, plant.slave.getReal(q_out))
        pipe.slave.setReal(v_meas, plant.slave.getReal(v_out))
        plant.slave.setReal(tau_in, pipe.slave.getReal(tau_out))
        rows = []
        for k in range(steps):
            pipe.slave.doStep(k * dt, dt)
            plant.slave.doStep(k * dt, dt)
            tau, q, v = pipe.slave.getReal(tau_out), plant.slave.getReal(q_out), plant.slave.getReal(v_out)
            pipe.slave.setReal(q_meas, q)
            pipe.slave.setReal(v_meas, v)
            plant.slave.setReal(tau_in, tau)
            rows.append(q + tau)
        return np.array(rows)
    finally:
        pipe.close()
        plant.close()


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
    same fixed-step Jacobi algorithm: equal to 1e-9 relative over 0.2 s (libcosim counts time in
    integer nanoseconds, so the pipeline evaluates its trajectory at times that differ in the last
    bits: seen 2e-12 relative). libcosim runs in its own process (its own C++ runtime)."""
    import json
    import sys

    pytest.importorskip("libcosimpy")
    pipeline_fmu, plant_fmu = fmus["ch7_smfc"]
    dt, steps = 1e-4, 2000
    expected = _fmpy_jacobi(pipeline_fmu, plant_fmu, steps, dt)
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
