"""Native FMI 2.0 FMUs (``tarek export-fmu``): the generated pipeline or plant with the
hand-written FMI wrapper, checked on their own and in fmpy.

Asserted: zero fmpy validation findings and fmutool's compliance; the binary links only libc and
libm and exports only fmi2* functions; the documented variables with SI units; pipeline and plant
FMUs coupled by a plain fmpy loop (also in a venv with only fmpy) equal ``tarek run`` bit for bit
(1e-12 relative asked); FMU state get/set and serialize/deserialize replay bit for bit; two
instances alive at once each give the run they give alone; 100 simulate_fmu calls with
gc.collect() give identical results; bad calls return fmi2Error with a logged message and the
instance is usable after fmi2Reset; the binary rebuilt from sources/ gives the same run; fmpy's
command line returns every communication step.
"""

import gc
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu
from fmu_support import CONFIGS, STEPS, cosimulate_fmus

from tarek.config.build import load_experiment
from tarek.fmu.cosim import FMUInstance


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
    rows = cosimulate_fmus(pipeline, plant, 0, STEPS)
    q, tau = rows[:, :2], rows[:, 4:]
    run = load_experiment(config).run()
    assert np.abs(q - run.q[:STEPS]).max() <= 1e-12 * np.abs(run.q).max()
    assert np.abs(tau - run.tau[:STEPS]).max() <= 1e-12 * np.abs(run.tau).max()


def test_state_get_set_and_serialization_replay_bit_for_bit(fmus):
    pipeline, plant = (FMUInstance(f) for f in fmus["ch9_tarek"])
    cosimulate_fmus(pipeline, plant, 0, 200)
    saved = [i.slave.getFMUstate() for i in (pipeline, plant)]
    blobs = [i.slave.serializeFMUstate(s) for i, s in zip((pipeline, plant), saved, strict=True)]
    tail = lambda: cosimulate_fmus(pipeline, plant, 200, 300)  # noqa: E731
    first = tail()
    for i, s in zip((pipeline, plant), saved, strict=True):
        i.slave.setFMUstate(s)
    second = tail()
    for i, b in zip((pipeline, plant), blobs, strict=True):
        i.slave.setFMUstate(i.slave.deSerializeFMUstate(b))
    third = tail()
    assert all(np.array_equal(a, b) and np.array_equal(a, c) for a, b, c in zip(first, second, third, strict=True))


def test_two_instances_at_once_each_give_their_own_run(fmus):
    alone = cosimulate_fmus(*(FMUInstance(f) for f in fmus["ch7_smfc"]), 0, 300)
    a = [FMUInstance(f, name="a") for f in fmus["ch7_smfc"]]
    b = [FMUInstance(f, name="b") for f in fmus["ch7_smfc"]]
    b[1].slave.setReal(b[1].refs("tau", 2), [0.0, 0.0])
    runs = {"a": [], "b": []}
    for k in range(300):  # stepped alternately
        for key, (pipeline, plant) in (("a", a), ("b", b)):
            runs[key].append(cosimulate_fmus(pipeline, plant, k, k + 1)[0])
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
        pipeline.slave.doStep(0.5, pipeline.dt)  # not where the instance is
    assert "the communication point 0.5 s is not the instance's time 0 s" in capfd.readouterr().out  # logger
    with pytest.raises(FMICallException):
        pipeline.slave.doStep(0.0, -pipeline.dt)
    assert "step size must be > 0" in capfd.readouterr().out
    pipeline.slave.setReal(pipeline.refs("q_meas", 1), [float("nan")])
    with pytest.raises(FMICallException):
        pipeline.slave.doStep(0.0, pipeline.dt)
    with pytest.raises(FMICallException):
        pipeline.slave.getReal([10_000])
    pipeline.slave.reset()
    pipeline.initialize()
    pipeline.slave.doStep(0.0, pipeline.dt)
    assert np.all(np.isfinite(pipeline.slave.getReal(pipeline.refs("tau", 2))))


def test_a_plant_step_of_more_rk4_steps_than_an_int_counts_is_refused(fmus, capfd):
    """doStep(0, 2**31 h_p) once wrapped the step count around and returned OK having advanced
    the time by 214 748 s without integrating; now it is an error that says why, the time is
    not advanced, and reset recovers."""
    plant = FMUInstance(fmus["ch7_smfc"][1])
    q0 = plant.slave.getReal(plant.refs("q", 2))
    with pytest.raises(FMICallException):
        plant.slave.doStep(0.0, 2**31 * 1e-4)
    assert "is 2147483648 RK4 steps of 0.0001 s, more than one call takes (2147483647)" in capfd.readouterr().out
    assert plant.slave.getRealStatus(fmi2LastSuccessfulTime) == 0.0
    assert plant.slave.getReal(plant.refs("q", 2)) == q0
    plant.slave.reset()
    plant.initialize()
    plant.slave.doStep(0.0, 1e-3)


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


def _pair(fmus, config="ch7_smfc"):
    return [FMUInstance(f) for f in fmus[config]]


def test_a_t_plus_h_master_with_a_leftover_last_step_equals_the_grid_master(fmus):
    """Masters accumulate t += h and end with a leftover step of about 1e-12 s (OMSimulator): the
    same run as stepping at k * dt, bit for bit; a leftover step is accepted, and holds a sample
    only where a grid point lies in it."""
    grid = cosimulate_fmus(*_pair(fmus), 0, 300)
    pipeline, plant = _pair(fmus)
    dt, n = pipeline.dt, 2
    q_v, meas = plant.refs("q", n) + plant.refs("v", n), pipeline.refs("q_meas", n) + pipeline.refs("v_meas", n)
    rows, t = [], 0.0
    for _ in range(300):
        x = plant.slave.getReal(q_v)
        pipeline.slave.setReal(meas, x)
        pipeline.slave.doStep(t, dt)
        tau = pipeline.slave.getReal(pipeline.refs("tau", n))
        plant.slave.setReal(plant.refs("tau", n), tau)
        plant.slave.doStep(t, dt)
        rows.append(x + tau)
        t += dt
    assert np.array_equal(np.array(rows), grid)
    state = plant.slave.getReal(q_v)
    pipeline.slave.doStep(t, 1.3e-12)  # holds the sample at t = 300 T
    plant.slave.doStep(t, 1.3e-12)
    held = pipeline.slave.getReal(pipeline.refs("tau", n))
    pipeline.slave.doStep(t + 1.3e-12, 1.3e-12)  # holds none
    assert pipeline.slave.getReal(pipeline.refs("tau", n)) == held
    assert np.allclose(plant.slave.getReal(q_v), state, atol=1e-9)


_DRIFT_RUNNER = r"""
import sys
from tarek.fmu.cosim import FMUInstance

plant = FMUInstance(sys.argv[1])
t, h = 0.0, 1e-4
for _ in range(12000):  # as fmuCheck -h 1e-4: the time drifts about 1e-13 off the 1e-4 grid
    plant.slave.setReal(plant.refs("tau", 2), [1.0, -0.5])
    plant.slave.doStep(t, h)
    t += h
print("Q", *plant.slave.getReal(plant.refs("q", 2)))
"""


def test_a_plant_stepped_by_an_accumulating_master_never_hangs(fmus):
    """fmuCheck -h 1e-4 adds h to its time: at t = 1.0568999999999 the plant's whole-step
    branch counted 0 steps and looped forever inside doStep. Now the 12 000 steps finish (a
    subprocess with a time limit, so that a hang fails the test) and end where a k * h master
    ends, to 1e-9 rad."""
    run = subprocess.run(
        [sys.executable, "-c", _DRIFT_RUNNER, str(fmus["ch7_smfc"][1])], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    drifted = np.array(run.stdout.split("Q", 1)[1].split(), dtype=float)
    plant = FMUInstance(fmus["ch7_smfc"][1])
    for k in range(12000):
        plant.slave.setReal(plant.refs("tau", 2), [1.0, -0.5])
        plant.slave.doStep(k * 1e-4, 1e-4)
    np.testing.assert_allclose(drifted, plant.slave.getReal(plant.refs("q", 2)), rtol=0, atol=1e-9)


def test_steps_that_are_not_whole_periods_sample_on_the_controllers_grid(fmus):
    """doStep(0, 1.5 T) takes the samples at 0 and T (the inputs held), as two steps of T do; the
    next doStep(1.5 T, 1.5 T) takes the one at 2 T. The plant integrates to any point: 2.5 + 2.5
    plant steps end where 5 whole steps do, to RK4's accuracy."""
    pipeline_fmu, plant_fmu = fmus["ch7_smfc"]
    a, b = FMUInstance(pipeline_fmu), FMUInstance(pipeline_fmu)
    T, meas, tau = a.dt, a.refs("q_meas", 2), a.refs("tau", 2)
    for fmu in (a, b):
        fmu.slave.setReal(meas, [0.45, 0.41])
    a.slave.doStep(0.0, 1.5 * T)
    b.slave.doStep(0.0, T)
    b.slave.doStep(T, T)
    assert a.slave.getReal(tau) == b.slave.getReal(tau)
    a.slave.doStep(1.5 * T, 1.5 * T)
    b.slave.doStep(2 * T, T)
    assert a.slave.getReal(tau) == b.slave.getReal(tau)
    whole, parts = FMUInstance(plant_fmu), FMUInstance(plant_fmu)
    h = 1e-4  # the ch7 plant step
    state = whole.refs("q", 2) + whole.refs("v", 2)
    for fmu in (whole, parts):
        fmu.slave.setReal(fmu.refs("tau", 2), [20.0, 4.0])
    whole.slave.doStep(0.0, 5 * h)
    parts.slave.doStep(0.0, 2.5 * h)
    parts.slave.doStep(2.5 * h, 2.5 * h)
    x, y = np.array(whole.slave.getReal(state)), np.array(parts.slave.getReal(state))
    assert not np.array_equal(x, y) and np.abs(x - y).max() < 1e-12


def test_the_compliance_checker_s_default_step_runs(fmus):
    """FMUComplianceChecker's default communication step is stop / 500 (here 125.6 control
    periods): every step is taken, the outputs stay finite and the run ends at the stop time."""
    for path in fmus["ch9_tarek"]:
        result = simulate_fmu(str(path), stop_time=6.28, output_interval=6.28 / 500)
        assert len(result) == 501 and result["time"][-1] == pytest.approx(6.28)
        assert all(np.isfinite(result[name]).all() for name in result.dtype.names)


def test_no_output_is_declared_to_depend_directly_on_an_input_and_none_does(fmus, tmp_path):
    """The pipeline's torque changes at its samples in doStep: setting q_meas and reading tau
    without a doStep gives the old value, so the outputs declare no dependencies (an honest
    declaration also lets OMSimulator load the FMI 3 pair: its 1-based reading of FMI 3
    dependencies no longer meets value reference 0)."""
    import xml.etree.ElementTree as ET

    for path in fmus["ch9_tarek"]:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        variables = list(root.find("ModelVariables"))
        inputs = {str(i + 1) for i, v in enumerate(variables) if v.get("causality") == "input"}
        outputs = list(root.find("ModelStructure/Outputs"))
        assert outputs and all(not inputs & set(u.get("dependencies").split()) for u in outputs)
        # a pipeline's outputs depend on nothing known; a plant's q and v each on itself (a state)
        assert all(u.get("dependencies") in ("", u.get("index")) for u in outputs)
    pipeline = FMUInstance(fmus["ch9_tarek"][0])
    pipeline.slave.setReal(pipeline.refs("q_meas", 2), [0.4, 0.4])
    pipeline.slave.doStep(0.0, pipeline.dt)
    before = pipeline.slave.getReal(pipeline.refs("tau", 2))
    pipeline.slave.setReal(pipeline.refs("q_meas", 2), [0.1, -0.3])
    assert pipeline.slave.getReal(pipeline.refs("tau", 2)) == before
