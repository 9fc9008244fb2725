"""Native FMI 2.0 FMUs (tarek.fmu.native): generated pipeline/plant + the hand-written wrapper.

Asserted: zero fmpy validation findings and fmutool's compliance; the binary links only libc and libm and exports only
fmi2* functions; pipeline and plant FMUs coupled by a plain fmpy loop equal ``tarek run`` bit for
bit (tolerance 1e-12 relative asked); FMU state get/set and serialize/deserialize replay bit for
bit; two instances alive at once each give the run they give alone; 100 simulate_fmu calls with
gc.collect() give identical results; bad calls return fmi2Error with a logged message and the
instance is usable after fmi2Reset; the binary rebuilt from sources/ gives the same run.
"""

import gc
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from tarek.experiment import load_experiment
from tarek.fmu.native import build_native_fmu

CONFIGS = ["ch7_smfc", "ch9_tarek"]
STEPS = 1500


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("native")
    return {c: (build_native_fmu(c, folder), build_native_fmu(c, folder, plant=True)) for c in CONFIGS}


class Instance:
    def __init__(self, path, name="x", log=None):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, callbacks=None)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dt = float(self.md.defaultExperiment.stepSize)

    def start(self):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def refs(self, name, count):
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]


def _cosimulate(pipeline, plant, steps, n=2):
    q_v = plant.refs("q", n) + plant.refs("v", n)
    meas = pipeline.refs("q_meas", n) + (pipeline.refs("v_meas", n) if "v_meas[1]" in pipeline.vr else [])
    tau_out, tau_in = pipeline.refs("tau", n), plant.refs("tau", n)
    q, tau = [], []
    for k in range(steps):
        x = plant.fmu.getReal(q_v)
        q.append(x[:n])
        pipeline.fmu.setReal(meas, x[: len(meas)])
        pipeline.fmu.doStep(k * pipeline.dt, pipeline.dt)
        tau.append(pipeline.fmu.getReal(tau_out))
        plant.fmu.setReal(tau_in, tau[-1])
        plant.fmu.doStep(k * pipeline.dt, pipeline.dt)
    return np.array(q), np.array(tau)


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
        libraries = {line.split()[0] for line in subprocess.run(["ldd", str(so)], capture_output=True, text=True).stdout.splitlines()}
        assert libraries <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}
        exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout.split("\n")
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
    pipeline, plant = (Instance(f).start() for f in fmus[config])
    q, tau = _cosimulate(pipeline, plant, STEPS)
    run = load_experiment(config).run()
    assert np.abs(q - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
    assert np.abs(tau - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()


def test_state_get_set_and_serialization_replay_bit_for_bit(fmus):
    pipeline, plant = (Instance(f).start() for f in fmus["ch9_tarek"])
    _cosimulate(pipeline, plant, 200)
    saved = [i.fmu.getFMUstate() for i in (pipeline, plant)]
    blobs = [i.fmu.serializeFMUstate(s) for i, s in zip((pipeline, plant), saved)]
    tail = lambda: _cosimulate_from(pipeline, plant, 200, 300)  # noqa: E731
    first = tail()
    for i, s in zip((pipeline, plant), saved):
        i.fmu.setFMUstate(s)
    second = tail()
    for i, b in zip((pipeline, plant), blobs):
        i.fmu.setFMUstate(i.fmu.deSerializeFMUstate(b))
    third = tail()
    assert all(np.array_equal(a, b) and np.array_equal(a, c) for a, b, c in zip(first, second, third))


def _cosimulate_from(pipeline, plant, k0, k1, n=2):
    q_v = plant.refs("q", n) + plant.refs("v", n)
    meas = pipeline.refs("q_meas", n) + (pipeline.refs("v_meas", n) if "v_meas[1]" in pipeline.vr else [])
    out = []
    for k in range(k0, k1):
        x = plant.fmu.getReal(q_v)
        pipeline.fmu.setReal(meas, x[: len(meas)])
        pipeline.fmu.doStep(k * pipeline.dt, pipeline.dt)
        tau = pipeline.fmu.getReal(pipeline.refs("tau", n))
        plant.fmu.setReal(plant.refs("tau", n), tau)
        plant.fmu.doStep(k * pipeline.dt, pipeline.dt)
        out.append(np.array(x + tau))
    return out


def test_two_instances_at_once_each_give_their_own_run(fmus):
    alone = _cosimulate(*(Instance(f).start() for f in fmus["ch7_smfc"]), 300)
    a = [Instance(f, "a").start() for f in fmus["ch7_smfc"]]
    b = [Instance(f, "b").start() for f in fmus["ch7_smfc"]]
    b[1].fmu.setReal(b[1].refs("tau", 2), [0.0, 0.0])
    runs = {"a": [], "b": []}
    for k in range(300):  # stepped alternately
        for key, (pipeline, plant) in (("a", a), ("b", b)):
            runs[key].append(_cosimulate_from(pipeline, plant, k, k + 1)[0])
    assert np.array_equal(np.array(runs["a"])[:, :2], alone[0]) and np.array_equal(np.array(runs["b"])[:, :2], alone[0])


def test_simulate_fmu_a_hundred_times_with_garbage_collection(fmus):
    path = str(fmus["ch7_smfc"][0])
    first = simulate_fmu(path, stop_time=0.01)
    for _ in range(100):
        again = simulate_fmu(path, stop_time=0.01)
        gc.collect()
        assert np.array_equal(again, first)
    assert len(first) == 101  # every communication step of the default step size, and t = 0


def test_bad_calls_are_errors_with_a_message_and_reset_recovers(fmus, capfd):
    pipeline = Instance(fmus["ch7_smfc"][0])
    with pytest.raises(FMICallException):
        pipeline.fmu.doStep(0.0, pipeline.dt)  # before initialization
    pipeline.start()
    with pytest.raises(FMICallException):
        pipeline.fmu.doStep(0.0, 1.5 * pipeline.dt)  # not a whole number of periods
    assert "is not a whole number of control periods" in capfd.readouterr().out  # through the logger
    pipeline.fmu.setReal(pipeline.refs("q_meas", 1), [float("nan")])
    with pytest.raises(FMICallException):
        pipeline.fmu.doStep(0.0, pipeline.dt)
    with pytest.raises(FMICallException):
        pipeline.fmu.getReal([10_000])
    pipeline.fmu.reset()
    pipeline.start()
    pipeline.fmu.doStep(0.0, pipeline.dt)
    assert np.all(np.isfinite(pipeline.fmu.getReal(pipeline.refs("tau", 2))))


def test_binary_rebuilt_from_sources_gives_the_same_run(fmus, tmp_path):
    pipeline_fmu = fmus["ch7_smfc"][0]
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(pipeline_fmu) as z:
        z.extractall(folder)
    so = next((folder / "binaries" / "linux64").glob("*.so"))
    reference = Instance(pipeline_fmu).start()
    so.unlink()
    sources = sorted(str(p) for p in (folder / "sources").glob("*.c"))
    subprocess.run(["cc", "-shared", "-fPIC", "-fvisibility=hidden", "-DTAREK_EXPORT=", f"-I{folder / 'sources'}", *sources,
                    "-o", str(so), "-lm"], check=True)
    rebuilt_fmu = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt_fmu, "w") as z:
        for p in folder.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(folder).as_posix())
    rebuilt = Instance(rebuilt_fmu).start()
    meas = reference.refs("q_meas", 2) + reference.refs("v_meas", 2)
    for k in range(100):
        for i in (reference, rebuilt):
            i.fmu.setReal(meas, [0.43 + 1e-4 * k, 0.43, 0.01, -0.02])
            i.fmu.doStep(k * i.dt, i.dt)
        assert reference.fmu.getReal(reference.refs("tau", 2)) == rebuilt.fmu.getReal(rebuilt.refs("tau", 2))


_PLAIN_LOOP = r'''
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
'''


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
        out = subprocess.run([python, str(script), str(pipeline), str(plant), str(STEPS)], capture_output=True, text=True,
                             check=True, cwd=tmp_path)
        result = json.loads(out.stdout)
        run = load_experiment(config).run()
        assert np.abs(np.array(result["q"]) - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
        assert np.abs(np.array(result["tau"]) - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()
