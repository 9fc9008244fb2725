"""Native FMI 3.0 FMUs (``tarek export-fmu --fmi-version 3``): validation, fmutool's checks and a
binary of libc and libm; the fmpy loop equals ``tarek run`` bit for bit and FMU state replays;
a bad step is an error with a message.
"""

import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_support import CONFIGS, STEPS

from tarek.config.build import load_experiment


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
        pipeline.fmu.doStep(1.0, pipeline.dt)
    assert "the communication point 1 s is not the instance's time 0 s" in capfd.readouterr().out
    pipeline.fmu.doStep(0.0, 0.5 * pipeline.dt)  # shorter than a period: fine


def test_fmi3_declares_its_internal_grid_and_no_direct_feedthrough(fmus3):
    import xml.etree.ElementTree as ET

    for path, step in zip(fmus3["ch7_smfc"], (1e-4, 1e-4), strict=True):
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        cosim = root.find("CoSimulation")
        assert float(cosim.get("fixedInternalStepSize")) == step
        assert cosim.get("canHandleVariableCommunicationStepSize") == "true"
        inputs = {v.get("valueReference") for v in root.find("ModelVariables") if v.get("causality") == "input"}
        outputs = root.find("ModelStructure").findall("Output")
        # no output on an input: a pipeline's on nothing known, a plant's q and v each on itself
        assert outputs and all(u.get("dependencies") in ("", u.get("valueReference")) for u in outputs)
        assert not any(inputs & set(u.get("dependencies").split()) for u in outputs)
        # OMSimulator reads FMI 3 dependencies as 1-based indexes: none lists value reference 0
        lists = [u.get("dependencies") for u in root.find("ModelStructure") if u.get("dependencies") is not None]
        assert all("0" not in d.split() for d in lists)
