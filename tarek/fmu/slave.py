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

#: SI unit definitions used in the modelDescription (name -> SI base-unit exponents).
UNITS = {
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "rad/s2": {"rad": "1", "s": "-2"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "1/s": {"s": "-1"},
    "1/s2": {"s": "-2"},
    "1/s3": {"s": "-3"},
    "N.m.s/rad": {"kg": "1", "m": "2", "s": "-1", "rad": "-1"},
    "rad2": {"rad": "2"},
    "N2.m2.s": {"kg": "2", "m": "4", "s": "-3"},
    "1": {},
}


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
        self.initialized = False
        self.time = 0.0

    # ------------------------------------------------------------ variables
    def _vector(self, name, array, causality, unit, description, count=None):
        """Register ``name[1..count]`` bound to the entries of a NumPy array."""
        count = self.n if count is None else count
        for i in range(count):
            getter = lambda a=array, i=i: float(a[i])  # noqa: E731
            setter = lambda value, a=array, i=i: a.__setitem__(i, value)  # noqa: E731
            kwargs = dict(causality=causality, description=f"{description} ({i + 1})", getter=getter, setter=setter)
            if causality == Fmi2Causality.output:
                kwargs["variability"] = Fmi2Variability.discrete if self.kind == "pipeline" else Fmi2Variability.continuous
            variable = Real(f"{name}[{i + 1}]", **kwargs)
            self.register_variable(variable, nested=False)
            self._units[variable.name] = unit
            index = variable.value_reference
            if causality == Fmi2Causality.input:
                self._inputs.append(index)
            elif causality == Fmi2Causality.output:
                self._outputs.append(index)

    def _parameter(self, name, array, unit, description, tunable=True, on_change=None, count=None):
        def setter_factory(i):
            def setter(value):
                array[i] = value
                if on_change is not None:
                    on_change()
            return setter

        count = self.n if count is None else count
        for i in range(count):
            variable = Real(
                f"{name}[{i + 1}]",
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
                description=f"{description} ({i + 1})",
                getter=lambda a=array, i=i: float(a[i]),
                setter=setter_factory(i),
            )
            self.register_variable(variable, nested=False)
            self._units[variable.name] = unit

    # ------------------------------------------------------------ FMI life cycle
    def exit_initialization_mode(self):
        self.initialized = True

    def _error(self, message: str) -> bool:
        self.log(message, Fmi2Status.error)
        return False

    def _check_step(self, current_time: float, step_size: float, period: float) -> str | None:
        if not self.initialized:
            return "doStep before initialization: call enterInitializationMode/exitInitializationMode first"
        if not (step_size > 0 and math.isfinite(step_size)):
            return f"step size must be a positive number of seconds, got {step_size}"
        ratio = step_size / period
        whole = round(ratio)
        if whole < 1 or abs(ratio - whole) > 1e-9 * ratio:
            return f"step size {step_size} s is not a whole number of periods of {period} s"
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
        self.q_meas = np.array(pipeline.trajectory(0.0)[0], float)
        self.q_ref, self.v_ref, self.a_ref = (np.array(x, float) for x in pipeline.trajectory(0.0))
        self.tau = np.zeros(n)
        self.use_reference_inputs = False
        self._vector("q_meas", self.q_meas, Fmi2Causality.input, "rad", "measured joint position")
        self.v_meas = np.zeros(n)
        if pipeline.estimator is None:  # without an estimator the controller uses measured velocities
            self._vector("v_meas", self.v_meas, Fmi2Causality.input, "rad/s", "measured joint velocity")
        for name, array, unit, what in (("q_ref", self.q_ref, "rad", "desired position"), ("v_ref", self.v_ref, "rad/s", "desired velocity"),
                                        ("a_ref", self.a_ref, "rad/s2", "desired acceleration")):
            self._vector(name, array, Fmi2Causality.input, unit, f"{what}, used when use_reference_inputs is true")
        self.register_variable(Boolean("use_reference_inputs", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       description="true: take q_ref, v_ref, a_ref from the inputs; false: evaluate the config's trajectory at the FMU time"))
        self._vector("tau", self.tau, Fmi2Causality.output, "N.m", "joint torque to hold until the next step")
        self._outputs_signals()
        self._tunables()

    def _outputs_signals(self):
        pipeline, n = self.pipeline, self.n
        self._signal_values = {}
        ekf = pipeline.estimator
        if ekf is not None:
            for name, unit, what, count in (("q_hat", "rad", "estimated joint position", n), ("v_hat", "rad/s", "estimated joint velocity", n),
                                            ("theta_hat", "1", f"estimated inertial parameter ({', '.join(ekf.param.names)})", ekf.p)):
                values = np.array(ekf.theta0 if name == "theta_hat" else np.zeros(n), float)
                self._signal_values[name] = values
                self._vector(name, values, Fmi2Causality.output, unit, what, count=count)
        if "s" in pipeline.signal_names:
            self._signal_values["s"] = np.zeros(n)
            self._vector("s", self._signal_values["s"], Fmi2Causality.output, "rad/s", "sliding surface s = lambda e + e_dot")

    def _tunables(self):
        controller = self.pipeline.controller
        refresh = getattr(controller, "refresh", None)
        specs = {
            "PIDComputedTorque": [("kp", "1/s2", "proportional gain"), ("kd", "1/s", "derivative gain"), ("ki", "1/s3", "integral gain")],
            "SlidingModeController": [("lam", "1/s", "sliding surface slope lambda"), ("n_layer", "rad/s", "boundary layer half-width n"),
                                      ("P", "N.m.s/rad", "proportional gain P (eq. 4.49)"), ("Q", "N.m", "switching gain Q (eq. 4.51)")],
            "SlidingModeFuzzyController": [("lam", "1/s", "sliding surface slope lambda"), ("n_layer", "rad/s", "phase-plane half-width n"),
                                           ("phi", "rad/s", "boundary layer phi (eq. 6.31)"), ("K", "rad/s2", "maximum fuzzy gain K_Fz|max"),
                                           ("G", "1", "gain factor G (eq. 6.47)")],
        }[type(controller).__name__]
        names = {"lam": "lambda", "n_layer": "n", "K": "K_Fz_max"}
        for attribute, unit, what in specs:
            self._parameter(names.get(attribute, attribute), getattr(controller, attribute), unit, what, on_change=refresh)
        ekf = self.pipeline.estimator
        if ekf is not None:
            self._parameter("R", ekf.R, "rad2", "EKF measurement noise variance", on_change=ekf.refresh)
            self._parameter("Q1", ekf.Q1, "N2.m2.s", "EKF torque noise spectral density", on_change=ekf.refresh)
            self._parameter("Q2", ekf.Q2, "1", "EKF parameter random-walk spectral density", on_change=ekf.refresh, count=ekf.p)
            self._parameter("theta_0", ekf.theta0, "1", f"EKF initial parameter estimate ({', '.join(ekf.param.names)})", tunable=False, count=ekf.p)

    def exit_initialization_mode(self):
        self.pipeline.reset()  # applies theta_0 to the controller's model
        super().exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self._check_step(current_time, step_size, self.pipeline.dt)
        # a sum is finite exactly when every (moderate) entry is: one cheap test per vector
        if problem is None and not math.isfinite(float(self.q_meas.sum() + self.v_meas.sum())):
            problem = f"non-finite input q_meas = {self.q_meas.tolist()} or v_meas = {self.v_meas.tolist()}"
        if problem is None and self.use_reference_inputs and not math.isfinite(float(self.q_ref.sum() + self.v_ref.sum() + self.a_ref.sum())):
            problem = "non-finite reference input"
        if problem is not None:
            return self._error(problem)
        reference = (self.q_ref.copy(), self.v_ref.copy(), self.a_ref.copy()) if self.use_reference_inputs else None
        tau = self.pipeline.step(current_time, self.q_meas.copy(), self.v_meas.copy(), reference)
        if not math.isfinite(float(tau.sum())):
            return self._error(f"the pipeline produced a non-finite torque at t = {current_time} s")
        self.tau[:] = tau
        signals = self.pipeline.signals
        for name, values in self._signal_values.items():
            values[:] = signals[name]
        self.time = current_time + step_size
        return True

    def _state(self):
        return {"pipeline": self.pipeline.get_state(), "tau": self.tau.copy(), "time": self.time,
                "signals": {k: v.copy() for k, v in self._signal_values.items()}}

    def _restore(self, state):
        self.pipeline.set_state(state["pipeline"])  # the next step sets the controller's model from it
        self.tau[:] = state["tau"]
        self.time = state["time"]
        for k, v in state["signals"].items():
            self._signal_values[k][:] = v


class PlantSlave(_TarekSlave):
    """The config's plant (exact model, RK4 sub-steps, events) as a co-simulation FMU."""

    kind = "plant"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.plant = self.experiment.plant
        q0, v0 = self.experiment.initial_state()  # None: on the trajectory at rest, as the simulator starts
        q0 = self.experiment.pipeline.trajectory(0.0)[0] if q0 is None else q0
        v0 = np.zeros(self.n) if v0 is None else v0
        self.q, self.v = np.array(q0, float), np.array(v0, float)
        self.tau = np.zeros(self.n)
        self._vector("tau", self.tau, Fmi2Causality.input, "N.m", "applied joint torque")
        self._vector("q", self.q, Fmi2Causality.output, "rad", "joint position")
        self._vector("v", self.v, Fmi2Causality.output, "rad/s", "joint velocity")

    def _output_dependencies(self, inputs: str) -> str:
        return ""  # q and v are states: no direct feedthrough from tau

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self._check_step(current_time, step_size, self.plant.h)
        if problem is None and not np.all(np.isfinite(self.tau)):
            problem = f"non-finite input tau = {self.tau.tolist()}"
        if problem is not None:
            return self._error(problem)
        first = int(round(current_time / self.plant.h))
        steps = int(round(step_size / self.plant.h))
        q, v = self.plant.advance(self.q.copy(), self.v.copy(), self.tau.copy(), first, steps)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return self._error(f"the plant state became non-finite during the step from t = {current_time} s")
        self.q[:], self.v[:] = q, v
        self.time = current_time + step_size
        return True

    def _state(self):
        return {"q": self.q.copy(), "v": self.v.copy(), "tau": self.tau.copy(), "time": self.time}

    def _restore(self, state):
        self.q[:], self.v[:], self.tau[:] = state["q"], state["v"], state["tau"]
        self.time = state["time"]
