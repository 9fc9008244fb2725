"""Native FMI 2.0 FMUs (``tarek export-fmu``): the generated pipeline or plant with the
hand-written FMI wrapper.

Asserted: zero fmpy validation findings and fmutool's compliance; the binary links only libc and
libm and exports only fmi2* functions; the documented variables with SI units; pipeline and plant
FMUs coupled by a plain fmpy loop (also in a venv with only fmpy) equal ``tarek run`` bit for bit
(1e-12 relative asked); ``tarek cosim`` equals ``tarek run`` bit for bit; FMU state get/set and
serialize/deserialize replay bit for bit; two instances alive at once each give the run they give
alone; 100 simulate_fmu calls with gc.collect() give identical results; bad calls return fmi2Error
with a logged message and the instance is usable after fmi2Reset; the binary rebuilt from sources/
gives the same run; a tunable parameter acts like the same config override; libcosim agrees with
fmpy.
"""

import gc
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from tarek.experiment import load_experiment
from tarek.fmu import build_fmu, cosimulate
from tarek.fmu.cosim import FMUInstance

CONFIGS = ["ch7_smfc", "ch9_tarek"]
STEPS = 1500


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    return {c: (build_fmu(c, folder), build_fmu(c, folder, plant=True)) for c in CONFIGS}


def _cosimulate(pipeline, plant, k0, k1, n=2):
    """A plain fmpy loop over steps k0..k1-1: rows of the plant's q, v and the pipeline's tau."""
    q_v = plant.refs("q", n) + plant.refs("v", n)
    meas = pipeline.refs("q_meas", n) + (pipeline.refs("v_meas", n) if "v_meas[1]" in pipeline.vr else [])
    tau_out, tau_in = pipeline.refs("tau", n), plant.refs("tau", n)
    rows = []
    for k in range(k0, k1):
        x = plant.slave.getReal(q_v)
        pipeline.slave.setReal(meas, x[: len(meas)])
        pipeline.slave.doStep(k * pipeline.dt, pipeline.dt)
        tau = pipeline.slave.getReal(tau_out)
        plant.slave.setReal(tau_in, tau)
        plant.slave.doStep(k * pipeline.dt, pipeline.dt)
        rows.append(x + tau)
    return np.array(rows)


@pytest.mark.parametrize("config", CONFIGS)
def test_validation_and_a_binary_of_libc_and_libm_exporting_fmi_only(config, fmus, tmp_path):
    for fmu in fmus[config]:
        assert validate_fmu(str(fmu)) == []
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            binary = next(n for n in names if n.startswith("binaries/linux64/") and n.endswith(".so"))
            z.extract(binary, tmp_path)
            assert any(n.startswith("sources/") and n.endswith("fmi2.c") for n in names)
        so = tmp_path / binary
        libraries = {
            line.split()[0]
            for line in subprocess.run(["ldd", str(so)], capture_output=True, text=True).stdout.splitlines()
        }
        assert libraries <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}
        exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout.split(
            "\n"
        )
        assert all(line.split()[-1].startswith("fmi2") for line in exported if line.strip())
        description = read_model_description(str(fmu))
        assert float(description.defaultExperiment.stepSize) == load_experiment(config).pipeline.dt


@pytest.mark.parametrize("config", CONFIGS)
def test_fmutool_check_reports_compliance(config, fmus):
    """fmu-manipulation-toolbox's conformity and semantic checks of the FMI 2.0 standard."""
    import shutil

    fmutool = shutil.which("fmutool")
    assert fmutool is not None, "fmutool missing: install the test extra (pip install -e '.[test]')"
    for fmu in fmus[config]:
        out = subprocess.run([fmutool, "-input", str(fmu), "-check"], capture_output=True, text=True)
        text = out.stdout + out.stderr
        assert "compliant with FMI-2.0" in text and "No semantic error" in text, text[-2000:]


@pytest.mark.parametrize("config", CONFIGS)
def test_fmpy_loop_equals_tarek_run(config, fmus):
    pipeline, plant = (FMUInstance(f) for f in fmus[config])
    rows = _cosimulate(pipeline, plant, 0, STEPS)
    q, tau = rows[:, :2], rows[:, 4:]
    run = load_experiment(config).run()
    assert np.abs(q - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
    assert np.abs(tau - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()


def test_state_get_set_and_serialization_replay_bit_for_bit(fmus):
    pipeline, plant = (FMUInstance(f) for f in fmus["ch9_tarek"])
    _cosimulate(pipeline, plant, 0, 200)
    saved = [i.slave.getFMUstate() for i in (pipeline, plant)]
    blobs = [i.slave.serializeFMUstate(s) for i, s in zip((pipeline, plant), saved, strict=True)]
    tail = lambda: _cosimulate(pipeline, plant, 200, 300)  # noqa: E731
    first = tail()
    for i, s in zip((pipeline, plant), saved, strict=True):
        i.slave.setFMUstate(s)
    second = tail()
    for i, b in zip((pipeline, plant), blobs, strict=True):
        i.slave.setFMUstate(i.slave.deSerializeFMUstate(b))
    third = tail()
    assert all(np.array_equal(a, b) and np.array_equal(a, c) for a, b, c in zip(first, second, third, strict=True))


def test_two_instances_at_once_each_give_their_own_run(fmus):
    alone = _cosimulate(*(FMUInstance(f) for f in fmus["ch7_smfc"]), 0, 300)
    a = [FMUInstance(f, name="a") for f in fmus["ch7_smfc"]]
    b = [FMUInstance(f, name="b") for f in fmus["ch7_smfc"]]
    b[1].slave.setReal(b[1].refs("tau", 2), [0.0, 0.0])
    runs = {"a": [], "b": []}
    for k in range(300):  # stepped alternately
        for key, (pipeline, plant) in (("a", a), ("b", b)):
            runs[key].append(_cosimulate(pipeline, plant, k, k + 1)[0])
    assert np.array_equal(np.array(runs["a"]), alone) and np.array_equal(np.array(runs["b"]), alone)


def test_simulate_fmu_a_hundred_times_with_garbage_collection(fmus):
    path = str(fmus["ch7_smfc"][0])
    first = simulate_fmu(path, stop_time=0.01)
    for _ in range(100):
        again = simulate_fmu(path, stop_time=0.01)
        gc.collect()
        assert np.array_equal(again, first)
    assert len(first) == 101  # every communication step of the default step size, and t = 0


def test_bad_calls_are_errors_with_a_message_and_reset_recovers(fmus, capfd):
    pipeline = FMUInstance(fmus["ch7_smfc"][0], initialize=False)
    with pytest.raises(FMICallException):
        pipeline.slave.doStep(0.0, pipeline.dt)  # before initialization
    pipeline.initialize()
    with pytest.raises(FMICallException):
        pipeline.slave.doStep(0.0, 1.5 * pipeline.dt)  # not a whole number of periods
    assert "is not a whole number of control periods" in capfd.readouterr().out  # through the logger
    pipeline.slave.setReal(pipeline.refs("q_meas", 1), [float("nan")])
    with pytest.raises(FMICallException):
        pipeline.slave.doStep(0.0, pipeline.dt)
    with pytest.raises(FMICallException):
        pipeline.slave.getReal([10_000])
    pipeline.slave.reset()
    pipeline.initialize()
    pipeline.slave.doStep(0.0, pipeline.dt)
    assert np.all(np.isfinite(pipeline.slave.getReal(pipeline.refs("tau", 2))))


def test_binary_rebuilt_from_sources_gives_the_same_run(fmus, tmp_path):
    pipeline_fmu = fmus["ch7_smfc"][0]
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(pipeline_fmu) as z:
        z.extractall(folder)
    so = next((folder / "binaries" / "linux64").glob("*.so"))
    reference = FMUInstance(pipeline_fmu)
    so.unlink()
    sources = sorted(str(p) for p in (folder / "sources").glob("*.c"))
    subprocess.run(
        [
            "cc",
            "-shared",
            "-fPIC",
            "-fvisibility=hidden",
            "-DTAREK_EXPORT=",
            f"-I{folder / 'sources'}",
            *sources,
            "-o",
            str(so),
            "-lm",
        ],
        check=True,
    )
    rebuilt_fmu = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt_fmu, "w") as z:
        for p in folder.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(folder).as_posix())
    rebuilt = FMUInstance(rebuilt_fmu)
    meas = reference.refs("q_meas", 2) + reference.refs("v_meas", 2)
    for k in range(100):
        for i in (reference, rebuilt):
            i.slave.setReal(meas, [0.43 + 1e-4 * k, 0.43, 0.01, -0.02])
            i.slave.doStep(k * i.dt, i.dt)
        assert reference.slave.getReal(reference.refs("tau", 2)) == rebuilt.slave.getReal(rebuilt.refs("tau", 2))


_PLAIN_LOOP = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

def load(path):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plain")
    fmu.instantiate(); fmu.setupExperiment(startTime=0.0); fmu.enterInitializationMode(); fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, float(md.defaultExperiment.stepSize)

pipeline, pvr, dt = load(sys.argv[1])
plant, qvr, _ = load(sys.argv[2])
n, steps = 2, int(sys.argv[3])
state = [qvr["q[%d]" % i] for i in (1, 2)] + [qvr["v[%d]" % i] for i in (1, 2)]
meas = [pvr["q_meas[%d]" % i] for i in (1, 2)] + [pvr["v_meas[%d]" % i] for i in (1, 2) if "v_meas[%d]" % i in pvr]
q, tau = [], []
for k in range(steps):
    x = plant.getReal(state)
    q.append(x[:n])
    pipeline.setReal(meas, x[:len(meas)])
    pipeline.doStep(k * dt, dt)
    tau.append(pipeline.getReal([pvr["tau[1]"], pvr["tau[2]"]]))
    plant.setReal([qvr["tau[1]"], qvr["tau[2]"]], tau[-1])
    plant.doStep(k * dt, dt)
print(json.dumps({"q": q, "tau": tau}))
"""


@pytest.mark.slow
def test_the_fmus_run_where_only_fmpy_is_installed(fmus, tmp_path):
    """A fresh virtual environment with fmpy alone (no tarek, Pinocchio or CasADi) couples the
    pipeline and plant FMUs of both configs with a plain fmpy loop: equal to tarek run (1e-12)."""
    import json
    import sys

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = str(venv / "bin" / "python")
    subprocess.run([python, "-m", "pip", "install", "--quiet", "fmpy"], check=True)
    for module in ("tarek", "pinocchio", "casadi"):
        assert subprocess.run([python, "-c", f"import {module}"], capture_output=True).returncode != 0
    script = tmp_path / "plain_loop.py"
    script.write_text(_PLAIN_LOOP)
    for config in CONFIGS:
        pipeline, plant = fmus[config]
        out = subprocess.run(
            [python, str(script), str(pipeline), str(plant), str(STEPS)],
            capture_output=True,
            text=True,
            check=True,
            cwd=tmp_path,
        )
        result = json.loads(out.stdout)
        run = load_experiment(config).run()
        assert np.abs(np.array(result["q"]) - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
        assert np.abs(np.array(result["tau"]) - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()


def _variables(path):
    from fmpy import read_model_description

    return {v.name: v for v in read_model_description(str(path)).modelVariables}


def test_pipeline_variables_and_units(fmus):
    v = _variables(fmus["ch9_tarek"][0])
    for name in ["q_meas[1]", "q_meas[2]", "q_ref[2]", "v_ref[1]", "a_ref[2]"]:
        assert v[name].causality == "input"
    for name in ["tau[1]", "tau[2]", "q_hat[1]", "v_hat[2]", "theta_hat[1]", "theta_hat[4]", "s[2]"]:
        assert v[name].causality == "output"
    for name in ["lambda[1]", "n[2]", "phi[1]", "K_Fz_max[2]", "G[1]", "R[1]", "Q1[2]", "Q2[4]"]:
        assert v[name].causality == "parameter" and v[name].variability == "tunable" and v[name].description
    assert v["theta_0[3]"].variability == "fixed" and v["use_reference_inputs"].type == "Boolean"
    assert v["theta_hat[3]"].description == "estimated inertial parameter (p3)" and v["Q2[4]"].description.endswith(
        "(p4)"
    )
    assert v["tau[2]"].description.endswith("(2)")
    assert v["tau[1]"].unit == "N.m" and v["q_meas[1]"].unit == "rad" and v["a_ref[1]"].unit == "rad/s2"
    assert all(x.unit for x in v.values() if x.type == "Real")
    assert "v_meas[1]" in _variables(fmus["ch7_smfc"][0])  # no estimator: measured velocities
    plant = _variables(fmus["ch7_smfc"][1])
    assert {n for n, x in plant.items() if x.causality == "input"} == {"tau[1]", "tau[2]"}
    assert {n for n, x in plant.items() if x.causality == "output"} == {"q[1]", "q[2]", "v[1]", "v[2]"}


@pytest.mark.parametrize("config", CONFIGS)
def test_cosimulation_equals_in_process_run(config):
    overrides = ["duration=0.6"]
    cosim, _ = cosimulate(config, overrides)
    run = load_experiment(config, overrides).run()
    assert cosim.status == run.status == "ok" and cosim.steps == run.steps
    assert np.array_equal(cosim.q, run.q) and np.array_equal(cosim.tau, run.tau)  # bit for bit
    if config == "ch9_tarek":
        assert np.array_equal(cosim.signals["theta_hat"], run.signals["theta_hat"])


def test_tunable_parameter_acts_like_a_config_override(tmp_path):
    path = build_fmu("ch7_pid_test1", tmp_path)
    fmu = FMUInstance(path, {"kp[1]": 150.0, "kp[2]": 150.0, "use_reference_inputs": False})
    try:
        pipeline = load_experiment("ch7_pid_test1", ["controller.kp=150"]).pipeline
        context = pipeline.new_context()
        q = np.deg2rad([25.0, 24.0])
        s = fmu.slave
        for k in range(20):
            t = k * 1e-3
            s.setReal(fmu.refs("q_meas", 2), (q + 1e-3 * k).tolist())
            s.setReal(fmu.refs("v_meas", 2), [0.01, -0.02])
            s.doStep(t, 1e-3)
            expected = pipeline.step(context, t, q + 1e-3 * k, np.array([0.01, -0.02]))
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
    import subprocess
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


def test_example_master_loop_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "examples" / "fmpy_loop.py"
    run = subprocess.run(
        [sys.executable, str(script), "ch7_smfc", "--duration", "0.05", "--folder", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    import ast
    import re

    found = re.search(r"ch7_smfc: 500 steps of 0.0001 s; final q = (\[.*?\]) rad, tau = (\[.*?\]) N m", run.stdout)
    assert found, run.stdout
    q, tau = (ast.literal_eval(group) for group in found.groups())
    # the same loop in process: row 500 holds q after the 500th step, row 499 the last torque (the whole
    # config's run: a shorter duration would design the SMFC's gains for a smaller region)
    result = load_experiment("ch7_smfc").run()
    assert q == [round(x, 6) for x in result.q[500]]
    assert tau == [round(x, 4) for x in result.tau[499]]


def test_fmpy_command_line_returns_every_communication_step(fmus, tmp_path):
    """``fmpy simulate FMU --stop-time 0.02``: the DefaultExperiment step (the control period)
    gives every communication step, 0 to 0.02 s."""
    import shutil

    out = tmp_path / "out.csv"
    fmpy = shutil.which("fmpy")
    assert fmpy is not None
    subprocess.run(
        [fmpy, "simulate", str(fmus["ch9_tarek"][0]), "--stop-time", "0.02", "--output-file", str(out)],
        check=True,
        capture_output=True,
    )
    time = np.loadtxt(out, delimiter=",", skiprows=1, usecols=0)
    assert np.allclose(time, np.arange(201) * 1e-4)


# ---------------------------------------------------------------- FMI 3.0
@pytest.fixture(scope="module")
def fmus3(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu3")
    return {c: (build_fmu(c, folder, fmi_version=3), build_fmu(c, folder, plant=True, fmi_version=3)) for c in CONFIGS}


class _FMI3:
    """An fmpy FMU3Slave, instantiated and initialized, with variables by name."""

    def __init__(self, path):
        from fmpy import extract
        from fmpy.fmi3 import FMU3Slave

        description = read_model_description(str(path))
        self.fmu = FMU3Slave(
            guid=description.guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName="fmi3",
        )
        self.fmu.instantiate()
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.dt = float(description.defaultExperiment.stepSize)

    def refs(self, name, count):
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]


@pytest.mark.parametrize("config", CONFIGS)
def test_fmi3_fmus_validate_check_and_link_only_libc_and_libm(config, fmus3, tmp_path):
    import shutil

    for fmu in fmus3[config]:
        assert validate_fmu(str(fmu)) == []
        out = subprocess.run([shutil.which("fmutool"), "-input", str(fmu), "-check"], capture_output=True, text=True)
        assert "compliant with FMI-3.0" in out.stdout + out.stderr and "No semantic error" in out.stdout + out.stderr
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            assert "sources/buildDescription.xml" in names
            binary = next(n for n in names if n.startswith("binaries/x86_64-linux/") and n.endswith(".so"))
            z.extract(binary, tmp_path)
        so = str(tmp_path / binary)
        libraries = {
            line.split()[0] for line in subprocess.run(["ldd", so], capture_output=True, text=True).stdout.splitlines()
        }
        assert libraries <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}
        exported = subprocess.run(["nm", "-D", "--defined-only", so], capture_output=True, text=True).stdout.split("\n")
        assert all(line.split()[-1].startswith("fmi3") for line in exported if line.strip())


@pytest.mark.parametrize("config", CONFIGS)
def test_fmi3_loop_equals_tarek_run_and_state_replays(config, fmus3):
    pipeline, plant = (_FMI3(f) for f in fmus3[config])
    meas = pipeline.refs("q_meas", 2) + (pipeline.refs("v_meas", 2) if "v_meas[1]" in pipeline.vr else [])
    state = plant.refs("q", 2) + plant.refs("v", 2)

    def loop(k0, k1):
        rows = []
        for k in range(k0, k1):
            x = plant.fmu.getFloat64(state)
            pipeline.fmu.setFloat64(meas, x[: len(meas)])
            pipeline.fmu.doStep(k * pipeline.dt, pipeline.dt)
            tau = pipeline.fmu.getFloat64(pipeline.refs("tau", 2))
            plant.fmu.setFloat64(plant.refs("tau", 2), tau)
            plant.fmu.doStep(k * pipeline.dt, pipeline.dt)
            rows.append(x[:2] + tau)
        return np.array(rows)

    rows = loop(0, STEPS)
    run = load_experiment(config).run()
    assert np.abs(rows[:, :2] - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
    assert np.abs(rows[:, 2:] - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()
    saved = [i.fmu.getFMUState() for i in (pipeline, plant)]
    blobs = [i.fmu.serializeFMUState(s) for i, s in zip((pipeline, plant), saved, strict=True)]
    first = loop(STEPS, STEPS + 100)
    for i, s in zip((pipeline, plant), saved, strict=True):
        i.fmu.setFMUState(s)
    second = loop(STEPS, STEPS + 100)
    for i, b in zip((pipeline, plant), blobs, strict=True):
        i.fmu.setFMUState(i.fmu.deserializeFMUState(b))
    assert np.array_equal(first, second) and np.array_equal(first, loop(STEPS, STEPS + 100))


def test_fmi3_bad_step_is_an_error_with_a_message(fmus3, capfd):
    pipeline = _FMI3(fmus3["ch7_smfc"][0])
    with pytest.raises(FMICallException):
        pipeline.fmu.doStep(0.0, 0.5 * pipeline.dt)
    assert "is not a whole number of control periods" in capfd.readouterr().out
