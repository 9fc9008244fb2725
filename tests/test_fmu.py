"""FMU export and co-simulation.

Asserted: zero fmpy validation findings for pipeline and plant FMUs of ch7_smfc and
ch9_tarek; the documented variables with SI units; co-simulation with fmpy equals the
in-process run to 1e-9 relative on positions, torques and estimates (the FMUs wrap the Python
pipeline and plant while ``tarek run`` executes the generated loop: equal but for the last bits); rewinding to a saved (and to a serialized) FMU state
replays bit for bit; bad inputs give a non-OK FMI status and a log message, never a crash
(pythonfmu 0.7 reports a failed doStep as fmi2Discard and an exception as fmi2Fatal); a
tunable parameter set through FMI acts like the same config override in process.
"""

import concurrent.futures
import functools
import importlib
import math
import multiprocessing

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from tarek.experiment import load_experiment
from tarek.fmu import build_fmu, cosimulate
from tarek.fmu.cosim import FMUInstance

CONFIGS = ["ch7_smfc", "ch9_tarek"]


def isolated(test):
    """Run a test that loads FMU binaries in a fresh (spawned) process. pythonfmu executes the
    FMU's Python inside the importing interpreter and leaves it damaged: later garbage
    collections in unrelated tests crashed (seen on clean CI runs only)."""

    @functools.wraps(test)
    def wrapper(*args, **kwargs):
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
            pool.submit(_run_isolated, test.__module__, test.__name__, args, kwargs).result()

    return wrapper


def _run_isolated(module, name, args, kwargs):
    getattr(importlib.import_module(module), name).__wrapped__(*args, **kwargs)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    return {(c, plant): build_fmu(c, folder, plant=plant) for c in CONFIGS for plant in (False, True)}


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("plant", [False, True])
def test_fmus_validate_without_findings(fmus, config, plant):
    assert validate_fmu(str(fmus[config, plant])) == []


def _variables(path):
    from fmpy import read_model_description

    return {v.name: v for v in read_model_description(str(path)).modelVariables}


def test_pipeline_variables_and_units(fmus):
    v = _variables(fmus["ch9_tarek", False])
    for name in ["q_meas[1]", "q_meas[2]", "q_ref[2]", "v_ref[1]", "a_ref[2]"]:
        assert v[name].causality == "input"
    for name in ["tau[1]", "tau[2]", "q_hat[1]", "v_hat[2]", "theta_hat[1]", "theta_hat[4]", "s[2]"]:
        assert v[name].causality == "output"
    for name in ["lambda[1]", "n[2]", "phi[1]", "K_Fz_max[2]", "G[1]", "R[1]", "Q1[2]", "Q2[4]"]:
        assert v[name].causality == "parameter" and v[name].variability == "tunable" and v[name].description
    assert v["theta_0[3]"].variability == "fixed" and v["use_reference_inputs"].type == "Boolean"
    assert v["theta_hat[3]"].description == "estimated inertial parameter (p3)" and v["Q2[4]"].description.endswith("(p4)")
    assert v["tau[2]"].description.endswith("(2)")
    assert v["tau[1]"].unit == "N.m" and v["q_meas[1]"].unit == "rad" and v["a_ref[1]"].unit == "rad/s2"
    assert all(x.unit for x in v.values() if x.type == "Real")
    assert "v_meas[1]" in _variables(fmus["ch7_smfc", False])  # no estimator: measured velocities
    plant = _variables(fmus["ch7_smfc", True])
    assert {n for n, x in plant.items() if x.causality == "input"} == {"tau[1]", "tau[2]"}
    assert {n for n, x in plant.items() if x.causality == "output"} == {"q[1]", "q[2]", "v[1]", "v[2]"}


@pytest.mark.parametrize("config", CONFIGS)
def test_cosimulation_equals_in_process_run(config):  # cosimulate runs the FMUs in a child process
    overrides = ["duration=0.6"]
    cosim, _ = cosimulate(config, overrides)
    run = load_experiment(config, overrides).run()
    assert cosim.status == run.status == "ok" and cosim.steps == run.steps
    for a, b in ((cosim.q, run.q), (cosim.tau, run.tau)):
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max()
    if config == "ch9_tarek":
        a, b = cosim.signals["theta_hat"], run.signals["theta_hat"]
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max()


def _drive(fmu: FMUInstance, steps, start, z):
    s = fmu.slave
    q_meas, tau = fmu.refs("q_meas", 2), fmu.refs("tau", 2)
    out = []
    for k in range(start, start + steps):
        s.setReal(q_meas, z[k].tolist())
        s.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
        out.append(s.getReal(tau) + s.getReal(fmu.refs("theta_hat", 4)))
    return out


@isolated
def test_state_save_restore_and_serialization_replay_bit_for_bit(fmus):
    rng = np.random.default_rng(0)
    z = np.deg2rad(25.0) + 1e-4 * rng.standard_normal((80, 2))
    fmu = FMUInstance(fmus["ch9_tarek", False])
    try:
        _drive(fmu, 40, 0, z)
        state = fmu.slave.getFMUstate()
        blob = fmu.slave.serializeFMUstate(state)
        first = _drive(fmu, 40, 40, z)
        fmu.slave.setFMUstate(state)
        second = _drive(fmu, 40, 40, z)
        assert first == second
        # the serialized bytes restore it too (into the same instance: a second live instance of one
        # pythonfmu FMU in one process crashes in setReal, pythonfmu 0.7)
        fmu.slave.setFMUstate(fmu.slave.deSerializeFMUstate(blob))
        assert _drive(fmu, 40, 40, z) == first
    finally:
        fmu.close()


@isolated
def test_bad_inputs_give_fmi_status_and_log(fmus, tmp_path):
    import os
    import sys

    log_file = tmp_path / "fmu.log"  # the FMU's log is printed by fmpy: send this process's output there
    fd = os.open(log_file, os.O_WRONLY | os.O_CREAT)
    os.dup2(fd, 1)
    os.dup2(fd, 2)

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = fmus["ch9_tarek", False]
    description = read_model_description(str(path))
    sys.modules.pop(description.coSimulation.modelIdentifier, None)  # see FMUInstance
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="bad")
    slave.instantiate(loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    with pytest.raises(FMICallException, match="status 2"):
        slave.doStep(0.0, 1e-4)  # before initialization
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([vr["q_meas[1]"]], [math.nan])
    with pytest.raises(FMICallException, match="status 2"):
        slave.doStep(0.0, 1e-4)
    slave.setReal([vr["q_meas[1]"]], [0.4])
    with pytest.raises(FMICallException, match="status 2"):
        slave.doStep(0.0, -1e-4)
    with pytest.raises(FMICallException, match="status 2"):
        slave.doStep(0.0, 1.5e-4)  # not a whole number of control periods
    slave.doStep(0.0, 1e-4)  # the instance still works
    assert math.isfinite(slave.getReal([vr["tau[1]"]])[0])
    with pytest.raises(FMICallException):
        slave.setReal([10_000], [1.0])  # no such variable (pythonfmu: fmi2Fatal, the importer lives on)
    sys.stdout.flush()
    log = log_file.read_text()
    assert "doStep before initialization" in log and "non-finite input q_meas" in log and "positive number of seconds" in log
    # a fatal status ends the instance; it is neither freed nor unloaded (see tarek.fmu.cosim.release)


@isolated
def test_tunable_parameter_acts_like_a_config_override(tmp_path):
    path = build_fmu("ch7_pid_test1", tmp_path)
    fmu = FMUInstance(path, {"kp[1]": 150.0, "kp[2]": 150.0, "use_reference_inputs": False})
    try:
        pipeline = load_experiment("ch7_pid_test1", ["controller.kp=150"]).pipeline
        q = np.deg2rad([25.0, 24.0])
        s = fmu.slave
        for k in range(20):
            t = k * 1e-3
            s.setReal(fmu.refs("q_meas", 2), (q + 1e-3 * k).tolist())
            s.setReal(fmu.refs("v_meas", 2), [0.01, -0.02])
            s.doStep(t, 1e-3)
            expected = pipeline.step(t, q + 1e-3 * k, np.array([0.01, -0.02]))
            assert s.getReal(fmu.refs("tau", 2)) == pytest.approx(expected.tolist(), rel=1e-12, abs=1e-12)
    finally:
        fmu.close()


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
import gc, json, sys

gc.disable()  # libcosim steps the Python FMUs from its worker threads; a collection there crashes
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
    rows.append(observer.last_real_values(iq, [vq["q[1]"], vq["q[2]"]]) + observer.last_real_values(ip, [vp["tau[1]"], vp["tau[2]"]]))
print("ROWS " + json.dumps(rows), flush=True)
"""


@isolated
def test_independent_importer_libcosim_agrees_with_fmpy(fmus):
    """libcosim (the Open Simulation Platform's C++ master, via libcosimpy) against fmpy running the
    same fixed-step Jacobi algorithm: equal to 1e-9 relative over 0.2 s (libcosim counts time in
    integer nanoseconds, so the pipeline evaluates its trajectory at times that differ in the last
    bits: seen 2e-12 relative). libcosim runs in its own process: it calls the Python FMUs from
    worker threads and tears them down in ways that upset a long-lived host interpreter."""
    import json
    import subprocess
    import sys

    pytest.importorskip("libcosimpy")
    pipeline_fmu, plant_fmu = fmus["ch7_smfc", False], fmus["ch7_smfc", True]
    dt, steps = 1e-4, 2000
    expected = _fmpy_jacobi(pipeline_fmu, plant_fmu, steps, dt)
    run = subprocess.run([sys.executable, "-c", LIBCOSIM_MASTER, str(pipeline_fmu.resolve()), str(plant_fmu.resolve()), str(dt), str(steps)],
                         capture_output=True, text=True, timeout=300)
    lines = [line for line in run.stdout.splitlines() if line.startswith("ROWS ")]
    assert lines, run.stdout[-2000:] + run.stderr[-2000:]
    got = np.array(json.loads(lines[0][5:]))
    assert got.shape == expected.shape
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()
    assert np.abs(got[-1, :2] - np.deg2rad(25.0)).max() < 0.1  # and it tracks (sanity)


def test_example_master_loop_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "examples" / "fmpy_loop.py"
    run = subprocess.run([sys.executable, str(script), "ch7_smfc", "--duration", "0.05", "--folder", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "ch7_smfc: 500 steps of 0.0001 s; final q" in run.stdout
