"""The two FMU shells (pythonfmu ``Fmi2Slave``) around tarek's own objects.

* :class:`PipelineSlave` wraps the config's :class:`~tarek.pipeline.Pipeline` (estimator +
  controller): inputs ``q_meas[i]`` (and ``v_meas[i]`` when there is no estimator; ``q_ref[i]``,
  ``v_ref[i]``, ``a_ref[i]`` when the parameter ``use_reference_inputs`` is true), outputs ``tau[i]``, ``q_hat[i]``, ``v_hat[i]``,
  ``theta_hat[j]`` (with an estimator) and ``s[i]`` (sliding controllers).
* :class:`PlantSlave` wraps the config's :class:`~tarek.simulate.Plant` (exact model, RK4
  sub-steps, payload and disturbance events): input ``tau[i]``, outputs ``q[i]``, ``v[i]``.

Semantics of one ``doStep(t, h)`` of the pipeline: the measurement set before the step is the
sample at t; the outputs after it are the torque to hold on [t, t + h] and the estimates at t
(a sampled controller with zero-order hold, the simulator's step order). The plant's outputs
after ``doStep(t, h)`` are its state at t + h. Both read ``resources/fmu_config.yaml`` (the
resolved experiment config) and ``resources/fmu_spec.json``; the URDF is in ``resources/``.

Everything that can go wrong in a step (non-finite input, non-positive step, stepping before
initialization, a step that is not the control period) is reported as an FMI error with a
message in the FMU's log, not as an exception through the importer.
"""

from __future__ import annotations

import base64
import json
import math
import pickle
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
import yaml
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Real

__all__ = ["PipelineSlave", "PlantSlave"]

from .units import UNITS


def _finite(array: np.ndarray) -> bool:
    """Whether every entry is finite: a sum of floats is finite exactly when every (moderate) entry
    is, and summing the list is ~4x faster than any NumPy test on a vector this small."""
    return math.isfinite(sum(array.tolist()))


class _TarekSlave(Fmi2Slave):
    """Shared machinery: loading the experiment, indexed variables, units, FMI metadata."""

    kind = ""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        from tarek.config import validate
        from tarek.experiment import build

        folder = Path(self.resources)
        file = folder / "fmu_config.yaml"
        self.experiment = build(validate(yaml.safe_load(file.read_text()), file), file)
        self.n = self.experiment.plant_model.n
        self.author = "tarek"
        self.description = f"tarek {self.kind} FMU of {json.loads((folder / 'fmu_spec.json').read_text())['config']}"
        self._units: dict[str, str] = {}
        self._inputs: list[int] = []
        self._outputs: list[int] = []
        self._input_slots: dict[int, tuple[np.ndarray, int]] = {}  # value reference -> (array, index)
        self._output_slots: dict[int, tuple[str, int]] = {}  # value reference -> (name in self.now, index)
        self.now: dict[str, np.ndarray] = {}  # the outputs' arrays after the last step (fresh each step, never mutated)
        self._step_checked = None  # the last step size that passed _check_step
        self.initialized = False
        self.time = 0.0

    # ------------------------------------------------------------ variables
    def _register(self, name, index, causality, unit, description, getter, setter=None, label=None, **kwargs):
        """``name[index + 1]``, described as ``description (label)`` (label: the 1-based index by default)."""
        label = index + 1 if label is None else label
        variable = Real(f"{name}[{index + 1}]", causality=causality, description=f"{description} ({label})",
                        getter=getter, setter=setter, **kwargs)
        self.register_variable(variable, nested=False)
        self._units[variable.name] = unit
        return variable.value_reference

    def _input(self, name, array, unit, description):
        """Register the input ``name[1..n]`` written into the entries of a NumPy array."""
        for i in range(self.n):
            reference = self._register(name, i, Fmi2Causality.input, unit, description, lambda a=array, i=i: float(a[i]),
                                       lambda value, a=array, i=i: a.__setitem__(i, value))
            self._inputs.append(reference)
            self._input_slots[reference] = (array, i)

    def _output(self, name, unit, description, labels=None):
        """Register the output ``name[1..]`` (one per joint, or one per label) read from
        ``self.now[name]`` (the last step's arrays)."""
        variability = Fmi2Variability.discrete if self.kind == "pipeline" else Fmi2Variability.continuous
        for i in range(self.n if labels is None else len(labels)):
            reference = self._register(name, i, Fmi2Causality.output, unit, description,
                                       lambda name=name, i=i: float(self.now[name][i]), variability=variability,
                                       label=None if labels is None else labels[i])
            self._outputs.append(reference)
            self._output_slots[reference] = (name, i)

    def set_real(self, vrs, values):
        """Inputs go straight into their arrays; anything else through pythonfmu's per-variable setters."""
        slots = self._input_slots
        try:
            targets = [slots[vr] for vr in vrs]
        except KeyError:
            return super().set_real(vrs, values)
        for (array, i), value in zip(targets, values):
            array[i] = value

    def get_real(self, vrs):
        """Outputs straight from the last step's arrays; anything else through pythonfmu's getters."""
        slots, now = self._output_slots, self.now
        try:
            return [float(now[name][i]) for name, i in map(slots.__getitem__, vrs)]
        except KeyError:
            return super().get_real(vrs)

    def _parameter(self, name, array, unit, description, tunable=True, on_change=None, labels=None):
        def setter(value, i):
            array[i] = value
            if on_change is not None:
                on_change()

        variability = Fmi2Variability.tunable if tunable else Fmi2Variability.fixed
        for i in range(self.n if labels is None else len(labels)):
            self._register(name, i, Fmi2Causality.parameter, unit, description, lambda i=i: float(array[i]),
                           lambda value, i=i: setter(value, i), variability=variability, label=None if labels is None else labels[i])

    # ------------------------------------------------------------ FMI life cycle
    def exit_initialization_mode(self):
        self.initialized = True

    def _error(self, message: str) -> bool:
        self.log(message, Fmi2Status.error)
        return False

    def _check_step(self, current_time: float, step_size: float, period: float) -> str | None:
        if step_size == self._step_checked:  # passed before (so initialized): the common case, skip the arithmetic
            return None
        if not self.initialized:
            return "doStep before initialization: call enterInitializationMode/exitInitializationMode first"
        if not (step_size > 0 and math.isfinite(step_size)):
            return f"step size must be a positive number of seconds, got {step_size}"
        ratio = step_size / period
        whole = round(ratio)
        if whole < 1 or abs(ratio - whole) > 1e-9 * ratio:
            return f"step size {step_size} s is not a whole number of periods of {period} s"
        self._step_checked = step_size
        return None

    # ------------------------------------------------------------ state
    def _get_fmu_state(self):
        return {"blob": base64.b64encode(pickle.dumps(self._state())).decode("ascii")}

    def _set_fmu_state(self, state):
        self._restore(pickle.loads(base64.b64decode(state["blob"])))

    # ------------------------------------------------------------ metadata
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's description plus units, output dependencies and initial unknowns."""
        root = super().to_xml(model_options)
        units = Element("UnitDefinitions")
        for name in sorted(set(self._units.values())):
            SubElement(SubElement(units, "Unit", name=name), "BaseUnit", **UNITS[name])
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)  # right after CoSimulation
        for node in root.find("ModelVariables"):
            real = node.find("Real")
            if real is not None and node.get("name") in self._units:
                real.set("unit", self._units[node.get("name")])
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        dependencies = " ".join(str(i + 1) for i in self._inputs)
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        depends = self._output_dependencies(dependencies)
        for index in self._outputs:
            attrib = {"index": str(index + 1), "dependencies": depends}
            if depends:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in depends.split())
            SubElement(outputs, "Unknown", attrib)
            SubElement(initial, "Unknown", {"index": str(index + 1), "dependencies": ""})
        return root

    def _output_dependencies(self, inputs: str) -> str:
        return inputs


class PipelineSlave(_TarekSlave):
    """The config's pipeline as a co-simulation FMU (see the module docstring)."""

    kind = "pipeline"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        pipeline = self.experiment.pipeline
        self.pipeline = pipeline
        n = self.n
        # the measurement (q_meas, v_meas) and the reference inputs, each one buffer checked as a whole
        self._measurement = np.concatenate([pipeline.trajectory(0.0)[0], np.zeros(n)])
        self.q_meas, self.v_meas = self._measurement[:n], self._measurement[n:]
        self._reference = np.concatenate(pipeline.trajectory(0.0))
        self.q_ref, self.v_ref, self.a_ref = self._reference[:n], self._reference[n : 2 * n], self._reference[2 * n :]
        self.use_reference_inputs = False
        self._input("q_meas", self.q_meas, "rad", "measured joint position")
        if pipeline.estimator is None:  # without an estimator the controller uses measured velocities
            self._input("v_meas", self.v_meas, "rad/s", "measured joint velocity")
        for name, array, unit, what in (("q_ref", self.q_ref, "rad", "desired position"), ("v_ref", self.v_ref, "rad/s", "desired velocity"),
                                        ("a_ref", self.a_ref, "rad/s2", "desired acceleration")):
            self._input(name, array, unit, f"{what}, used when use_reference_inputs is true")
        self.register_variable(Boolean("use_reference_inputs", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       description="true: take q_ref, v_ref, a_ref from the inputs; false: evaluate the config's trajectory at the FMU time"))
        self.now = {"tau": np.zeros(n)}
        self._output("tau", "N.m", "joint torque to hold until the next step")
        ekf = pipeline.estimator
        if ekf is not None:
            self.now.update(q_hat=np.zeros(n), v_hat=np.zeros(n), theta_hat=ekf.theta0.copy())
            self._output("q_hat", "rad", "estimated joint position")
            self._output("v_hat", "rad/s", "estimated joint velocity")
            self._output("theta_hat", "1", "estimated inertial parameter", labels=ekf.param.names)
        if "s" in pipeline.signal_names:
            self.now["s"] = np.zeros(n)
            self._output("s", "rad/s", "sliding surface s = lambda e + e_dot")
        self._tunables()

    def _tunables(self):
        """The controller's tunables, the filter's noise and its initial estimate: each an FMU
        parameter whose array goes to the pipeline's runtime parameter of the same name."""
        pipeline = self.pipeline
        specs = [(t.name, t.unit, t.description, True, None) for t in pipeline.controller.tunables]
        ekf = pipeline.estimator
        if ekf is not None:
            names = ekf.param.names
            specs += [("R", "rad2", "EKF measurement noise variance", True, None),
                      ("Q1", "N2.m2.s", "EKF torque noise spectral density", True, None),
                      ("Q2", "1", "EKF parameter random-walk spectral density", True, names),
                      ("theta_0", "1", "EKF initial parameter estimate", False, names)]
        for name, unit, what, tunable, labels in specs:
            array = pipeline.parameters[name]
            self._parameter(name, array, unit, what, tunable=tunable, labels=labels,
                            on_change=lambda name=name, array=array: pipeline.set_parameter(name, array))

    def exit_initialization_mode(self):
        self.pipeline.reset()
        super().exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self._check_step(current_time, step_size, self.pipeline.dt)
        if problem is None and not _finite(self._measurement):
            problem = f"non-finite input q_meas = {self.q_meas.tolist()} or v_meas = {self.v_meas.tolist()}"
        if problem is None and self.use_reference_inputs and not _finite(self._reference):
            problem = f"non-finite reference input q_ref, v_ref, a_ref = {self._reference.tolist()}"
        if problem is not None:
            return self._error(problem)
        reference = (self.q_ref.copy(), self.v_ref.copy(), self.a_ref.copy()) if self.use_reference_inputs else None
        tau = self.pipeline.step(current_time, self.q_meas.copy(), self.v_meas.copy(), reference)
        if not _finite(tau):
            return self._error(f"the pipeline produced a non-finite torque at t = {current_time} s")
        self.now = {**self.pipeline.signals, "tau": tau}  # the pipeline's fresh arrays of this step
        self.time = current_time + step_size
        return True

    def _state(self):
        return {"pipeline": self.pipeline.get_state(), "now": self.now, "time": self.time}

    def _restore(self, state):
        self.pipeline.set_state(state["pipeline"])
        self.now = dict(state["now"])
        self.time = state["time"]


class PlantSlave(_TarekSlave):
    """The config's plant (exact model, RK4 sub-steps, events) as a co-simulation FMU."""

    kind = "plant"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plant = self.experiment.plant
        q0, v0 = self.experiment.initial_state()  # None: on the trajectory at rest, as the simulator starts
        q0 = self.experiment.pipeline.trajectory(0.0)[0] if q0 is None else q0
        v0 = np.zeros(self.n) if v0 is None else v0
        self.now = {"q": np.array(q0, float), "v": np.array(v0, float)}
        self.tau = np.zeros(self.n)
        self._input("tau", self.tau, "N.m", "applied joint torque")
        self._output("q", "rad", "joint position")
        self._output("v", "rad/s", "joint velocity")

    def _output_dependencies(self, inputs: str) -> str:
        return ""  # q and v are states: no direct feedthrough from tau

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self._check_step(current_time, step_size, self.plant.h)
        if problem is None and not _finite(self.tau):
            problem = f"non-finite input tau = {self.tau.tolist()}"
        if problem is not None:
            return self._error(problem)
        first = int(round(current_time / self.plant.h))
        steps = int(round(step_size / self.plant.h))
        q, v = self.plant.advance(self.now["q"], self.now["v"], self.tau.copy(), first, steps)
        if not (_finite(q) and _finite(v)):
            return self._error(f"the plant state became non-finite during the step from t = {current_time} s")
        self.now = {"q": q, "v": v}
        self.time = current_time + step_size
        return True

    def _state(self):
        return {"now": self.now, "tau": self.tau.copy(), "time": self.time}

    def _restore(self, state):
        self.now = dict(state["now"])
        self.tau[:] = state["tau"]
        self.time = state["time"]
