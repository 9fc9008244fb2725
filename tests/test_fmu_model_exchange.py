"""The plant FMU as Model Exchange: the importer's solver integrates its derivatives (q' = v,
v' = ABA) and its event segments are time events. Checked against Pinocchio's ABA, against
finite differences (the declared dependencies) and, integrated by fmpy's CVODE with the torque
of a `tarek run` held over each control period, against that run."""

import ctypes
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model

from tarek.config.build import load_experiment
from tarek.fmu import build_fmu

# the payload of ch7_smc_payload moved to 0.2-0.5 s, so that a short run crosses both its events
PAYLOAD = ["events=[{type: payload, link: link2, mass_kg: 2.3, start_s: 0.2, end_s: 0.5}]", "duration=0.6"]


@pytest.fixture(scope="module")
def payload_plant(tmp_path_factory):
    """ch7_smc_payload with its payload at 0.2-0.5 s: the experiment, its run, and its plant FMUs
    (FMI 2 and 3)."""
    experiment = load_experiment("ch7_smc_payload", PAYLOAD)
    folder = tmp_path_factory.mktemp("me")
    fmus = {v: build_fmu(experiment, folder / f"plant{v}.fmu", plant=True, fmi_version=v) for v in (2, 3)}
    return experiment, experiment.run(), fmus


class _Model:
    """A Model Exchange instance of a plant FMU (FMI 2 or 3) through fmpy's low-level classes."""

    def __init__(self, path, version):
        self.description = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        cls = FMU2Model if version == 2 else FMU3Model
        guid = self.description.guid if version == 2 else self.description.instantiationToken
        self.fmu = cls(
            guid=guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=self.description.modelExchange.modelIdentifier,
            instanceName="me",
        )
        self.version = version
        self.fmu.instantiate()
        self.nx = self.description.numberOfContinuousStates

    def refs(self, name, n):
        return [self.vr[f"{name}[{i + 1}]"] for i in range(n)]

    def get(self, refs):
        return np.array(self.fmu.getReal(refs) if self.version == 2 else self.fmu.getFloat64(refs))

    def set(self, refs, values):
        values = [float(x) for x in values]
        return self.fmu.setReal(refs, values) if self.version == 2 else self.fmu.setFloat64(refs, values)

    def start(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def update(self):
        """The event iteration: (next event time defined, next event time)."""
        info = self.fmu.newDiscreteStates() if self.version == 2 else self.fmu.updateDiscreteStates()
        return info[4], info[5]

    def derivatives(self):
        dx = (ctypes.c_double * self.nx)()
        if self.version == 2:
            self.fmu.getDerivatives(dx, self.nx)
        else:
            self.fmu.getContinuousStateDerivatives(dx, self.nx)
        return np.array(dx)


@pytest.mark.parametrize("version", [2, 3])
def test_the_derivatives_are_pinocchio_s_forward_dynamics_with_the_segment_s_payload(payload_plant, version):
    """At random states, torques and times (before, during and after the payload), the FMU's
    derivatives and its der(...) variables equal v and RobotModel.forward_dynamics (pin.aba) of
    the model in force, to 1e-9 relative."""
    experiment, _, fmus = payload_plant
    plant, n = experiment.plant, experiment.plant.n
    model = _Model(fmus[version], version)
    assert model.nx == 2 * n
    rng = np.random.default_rng(3)
    q, v, tau = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
    model.set(model.refs("q", n) + model.refs("v", n), np.concatenate([q, v]))  # start values (initial exact)
    model.set(model.refs("tau", n), tau)
    model.start()
    assert model.update() == (True, pytest.approx(0.2))
    model.fmu.enterContinuousTimeMode()
    for t in (0.1, 0.3, 0.55):
        if t > 0.2:  # the solver reached the event time: event mode, then on
            model.fmu.enterEventMode()
            model.fmu.setTime(0.2 if t < 0.5 else 0.5)
            defined, next_time = model.update()
            expected = (True, pytest.approx(0.5)) if t < 0.5 else (False, None)
            assert (defined, next_time if defined else None) == expected
            model.fmu.enterContinuousTimeMode()
        q, v, tau = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
        model.fmu.setTime(t)
        x = (ctypes.c_double * (2 * n))(*q, *v)
        model.fmu.setContinuousStates(x, 2 * n)
        model.set(model.refs("tau", n), tau)
        robot, _ = plant.segment(int(round(t / plant.dt)))
        expected = np.concatenate([v, robot.forward_dynamics(q, v, tau)])
        np.testing.assert_allclose(model.derivatives(), expected, rtol=1e-9, atol=1e-9)
        declared = model.get([model.vr[f"der({name}[{i + 1}])"] for name in ("q", "v") for i in range(n)])
        np.testing.assert_allclose(declared, expected, rtol=1e-9, atol=1e-9)
    model.fmu.terminate()
    model.fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_cvode_on_the_model_exchange_plant_reproduces_tarek_run(payload_plant, version):
    """fmpy's CVODE (rtol 1e-13) integrating the ME plant, with the run's torque held over each
    control period (an input discontinuity at each of the 6000 samples) and the payload's two
    time events, gives the run's joint positions at every control instant to 5e-8 rad.

    Measured, the largest difference over the run: 8.3e-6, 1.3e-7 and 1.7e-8 rad at rtol 1e-10,
    1e-12 and 1e-13, growing steadily in time with no jump at the events: CVODE's tolerance is
    the limit. The run's plant (RK4 at 1e-4 s) is within 2e-13 rad of SciPy's DOP853 at rtol
    1e-13 on ch7_pid_test1."""
    experiment, run, fmus = payload_plant
    n, dt = experiment.plant.n, experiment.pipeline.dt
    t = run.t
    rows = [(t[j + s], *run.tau[j]) for j in range(len(t) - 1) for s in (0, 1)]  # zero-order hold
    inputs = np.array(rows, dtype=[("time", float)] + [(f"tau[{i + 1}]", float) for i in range(n)])
    names = [f"q[{i + 1}]" for i in range(n)]
    result = simulate_fmu(
        str(fmus[version]),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-13,
        stop_time=float(t[-1]),
        output_interval=dt,
        input=inputs,
        output=names,
    )
    q = np.column_stack([np.interp(t, result["time"], result[name]) for name in names])
    assert np.abs(q - run.q).max() < 5e-8


def test_the_declared_dependencies_are_the_derivatives_finite_difference_pattern(payload_plant):
    """Every derivative depends on exactly the states and inputs the modelDescription lists: a
    central difference (1e-6) of each derivative in each known is nonzero (> 1e-9) where declared
    and zero where not."""
    experiment, _, fmus = payload_plant
    n = experiment.plant.n
    model = _Model(fmus[2], 2)
    model.start()
    model.update()
    model.fmu.enterContinuousTimeMode()
    with zipfile.ZipFile(fmus[2]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    names = [v.get("name") for v in root.find("ModelVariables")]
    declared = {
        names[int(u.get("index")) - 1]: {names[int(k) - 1] for k in u.get("dependencies").split()}
        for u in root.find("ModelStructure/Derivatives")
    }
    knowns = [f"{name}[{i + 1}]" for name in ("q", "v", "tau") for i in range(n)]
    base = np.array([0.4, -0.7, 1.1, -0.5, 3.0, -2.0])

    def derivatives(values):
        model.fmu.setContinuousStates((ctypes.c_double * (2 * n))(*values[: 2 * n]), 2 * n)
        model.set(model.refs("tau", n), values[2 * n :])
        return model.derivatives()

    found = {f"der({names[model.vr[s]]})": set() for s in ("q[1]", "q[2]", "v[1]", "v[2]")}
    for j, known in enumerate(knowns):
        step = np.zeros(len(base))
        step[j] = 1e-6
        slope = (derivatives(base + step) - derivatives(base - step)) / 2e-6
        for i, name in enumerate(found):
            if abs(slope[i]) > 1e-9:
                found[name].add(known)
    assert found == declared
    assert declared["der(q[1])"] == {"v[1]"} and declared["der(v[1])"] == set(knowns)


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_calls_out_of_their_mode_are_errors(payload_plant, version, capfd):
    """SetContinuousStates before continuous-time mode, and a Model Exchange function on a
    co-simulation instance, are errors with a message; the pipeline FMU refuses Model Exchange."""
    _, _, fmus = payload_plant
    model = _Model(fmus[version], version)
    model.start()  # event mode
    with pytest.raises(FMICallException):
        model.fmu.setContinuousStates((ctypes.c_double * model.nx)(), model.nx)
    illegal = f"fmi{version}SetContinuousStates: Illegal call sequence (the instance is in event mode)"
    assert illegal in capfd.readouterr().out
    model.fmu.reset()
    model.start()
    model.fmu.enterContinuousTimeMode()
    with pytest.raises(FMICallException):  # a wrong number of states
        model.fmu.setContinuousStates((ctypes.c_double * 3)(), 3)
    assert "continuous states: this FMU has 4, not 3" in capfd.readouterr().out
    if version == 2:
        description = read_model_description(str(fmus[2]))
        slave = FMU2Slave(
            guid=description.guid,
            unzipDirectory=extract(str(fmus[2])),
            modelIdentifier=description.coSimulation.modelIdentifier,
        )
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        get_derivatives = slave.dll.fmi2GetDerivatives
        get_derivatives.restype = ctypes.c_int
        get_derivatives.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
        assert get_derivatives(slave.component, (ctypes.c_double * 4)(), 4) == 3  # fmi2Error
        assert "a Model Exchange function, and this instance is co-simulation" in capfd.readouterr().out


def test_the_pipeline_fmu_declares_and_accepts_co_simulation_only(tmp_path, capfd):
    """A sampled controller has no continuous states: no ModelExchange element, and a Model
    Exchange instantiation is refused with a message."""
    path = build_fmu("ch7_pid_test1", tmp_path)
    description = read_model_description(str(path))
    assert description.modelExchange is None and description.coSimulation is not None
    fmu = FMU2Model(
        guid=description.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=description.coSimulation.modelIdentifier,
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate()
    assert "co-simulation FMU only" in capfd.readouterr().out


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_calls_in_the_wrong_mode_are_illegal_call_sequences(payload_plant, version, capfd):
    """Reference-FMUs' masks for Model Exchange: each call below, in the mode it is made in, is an
    error with "Illegal call sequence" and its function's name; the calls in the right mode work."""
    _, _, fmus = payload_plant
    model = _Model(fmus[version], version)
    fmu, name = model.fmu, f"fmi{version}"
    x = (ctypes.c_double * model.nx)()
    update = fmu.newDiscreteStates if version == 2 else fmu.updateDiscreteStates
    wrong = [  # (call, function name) in the instantiated state
        (fmu.enterContinuousTimeMode, "EnterContinuousTimeMode"),
        (lambda: fmu.setTime(0.1), "SetTime"),
        (update, "NewDiscreteStates" if version == 2 else "UpdateDiscreteStates"),
        (lambda: model.derivatives(), "GetDerivatives" if version == 2 else "GetContinuousStateDerivatives"),
    ]
    for call, function in wrong:
        with pytest.raises(FMICallException):
            call()
        assert f"{name}{function}: Illegal call sequence (the instance is instantiated)" in capfd.readouterr().out
    model.start()  # event mode
    for call, function in [(lambda: fmu.completedIntegratorStep(), "CompletedIntegratorStep")]:
        with pytest.raises(FMICallException):
            call()
        assert f"{name}{function}: Illegal call sequence (the instance is in event mode)" in capfd.readouterr().out
    fmu.enterContinuousTimeMode()
    with pytest.raises(FMICallException):
        update()
    assert "Illegal call sequence (the instance is in continuous-time mode)" in capfd.readouterr().out
    fmu.setContinuousStates(x, model.nx)
    fmu.completedIntegratorStep()
    fmu.enterEventMode()
    update()
    fmu.terminate()
    with pytest.raises(FMICallException):
        fmu.enterEventMode()
    assert "Illegal call sequence (the instance is terminated)" in capfd.readouterr().out
