"""``tarek cosim``: co-simulate a config's pipeline FMU and plant FMU (FMI 2 or 3) with fmpy.

The master is :meth:`tarek.simulation.experiment.Experiment.run` (i.e.
:func:`tarek.simulation.simulate.simulate`) itself, given two adapters that forward to the FMUs:
one step order, written once. The communication step is the control period; the plant FMU
sub-steps internally. The pipeline FMU receives the references as inputs
(``use_reference_inputs = true``); the co-simulation equals ``tarek run`` bit for bit (tested).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from tarek.blocks.layout import pipeline_input_layout
from tarek.config.build import load_experiment
from tarek.fmu.build import build_fmu
from tarek.outputs.run import Run
from tarek.simulation.experiment import Experiment

__all__ = ["FMUInstance", "cosimulate", "jacobi"]


class FMUInstance:
    """An fmpy FMU2Slave or FMU3Slave (by the FMU's fmiVersion) with variables by name (``q[1]``
    ...), instantiated and, unless ``initialize=False``, initialized with ``parameters`` (name ->
    value) set first. ``dt`` is the FMU's DefaultExperiment step size; :meth:`set_reals`,
    :meth:`get_reals` and :meth:`do_step` are the same calls in both versions."""

    def __init__(self, path: Path, parameters: dict | None = None, initialize: bool = True, name: str | None = None):
        from fmpy import extract, read_model_description

        path = Path(path)
        self.description = read_model_description(str(path))
        self.version = int(self.description.fmiVersion.split(".")[0])
        self.folder = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.dt = float(self.description.defaultExperiment.stepSize)
        identifier = self.description.coSimulation.modelIdentifier
        if self.version == 2:
            from fmpy.fmi2 import FMU2Slave as Slave
        else:
            from fmpy.fmi3 import FMU3Slave as Slave
        self.slave = Slave(
            guid=self.description.guid,
            unzipDirectory=self.folder,
            modelIdentifier=identifier,
            instanceName=name or path.stem,
        )
        self.slave.instantiate()
        if initialize:
            self.initialize(parameters)

    def initialize(self, parameters: dict | None = None) -> FMUInstance:
        if self.version == 2:
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
        else:
            self.slave.enterInitializationMode(startTime=0.0)
        for name, value in (parameters or {}).items():
            if isinstance(value, bool):
                self.slave.setBoolean([self.vr[name]], [value])
            else:
                self.set_reals([self.vr[name]], [float(value)])
        self.slave.exitInitializationMode()
        return self

    def set_reals(self, refs: list[int], values: list[float]) -> None:
        (self.slave.setReal if self.version == 2 else self.slave.setFloat64)(refs, values)

    def get_reals(self, refs: list[int]) -> list[float]:
        return (self.slave.getReal if self.version == 2 else self.slave.getFloat64)(refs)

    def do_step(self, t: float, h: float) -> None:
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def refs(self, name: str, count: int) -> list[int]:
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


class _PlantAdapter:
    """What :func:`simulate` needs of a plant, forwarded to the plant FMU (one setReal, one doStep,
    one getReal per control period)."""

    def __init__(self, fmu: FMUInstance, plant):
        self.fmu, self.n, self.dt = fmu, plant.n, plant.dt
        self.state = plant.state_layout
        self._tau = fmu.refs("tau", self.n)
        self._state = [r for slot in self.state for r in fmu.refs(slot.name, slot.size)]

    def stepper(self, backend: str | None = None) -> Callable[..., tuple[np.ndarray, np.ndarray]]:
        return self.advance

    def advance(self, q, v, tau, first_step: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        fmu = self.fmu
        fmu.set_reals(self._tau, tau.tolist())
        fmu.do_step(first_step * self.dt, steps * self.dt)
        state = self.state.split(np.array(fmu.get_reals(self._state)))
        return state["q"], state["v"]


class _FMUContext:
    """The run state of a pipeline FMU lives in the FMU: here only the last step's outputs."""

    def __init__(self, signals: dict[str, np.ndarray]):
        self.signals = signals


class _PipelineAdapter:
    """What :func:`simulate` needs of a pipeline, forwarded to the pipeline FMU (one setReal of
    all inputs, one doStep, one getReal of all outputs per step). Its signals are the record's
    slots the FMU exports (tau, the estimator's and the controller's); the others are NaN during
    the run and removed from its result."""

    def __init__(self, fmu: FMUInstance, pipeline):
        self.fmu, self.n, self.dt = fmu, pipeline.n, pipeline.dt
        self.trajectory, self.signal_names = pipeline.trajectory, pipeline.signal_names
        self.record = pipeline.record_layout
        estimator = pipeline.estimator
        self._measured_velocity = estimator is None
        inputs = pipeline_input_layout(self.n)
        self._inputs = [
            r for slot in inputs if slot.name != "v_meas" or self._measured_velocity
            for r in fmu.refs(slot.name, slot.size)
        ]  # fmt: skip
        missing = self.unexported(pipeline)
        self._outputs = [(s.name, fmu.refs(s.name, s.size)) for s in self.record if s.name not in missing]
        self._refs = [r for _, refs in self._outputs for r in refs]
        self._missing = {slot.name: np.full(slot.size, np.nan) for slot in self.record if slot.name in missing}

    @staticmethod
    def unexported(pipeline) -> set[str]:
        """The record's signals a pipeline FMU does not export (the EKF's nis)."""
        estimator = pipeline.estimator
        exported = {"tau", *pipeline.controller.signal_names, *(() if estimator is None else estimator.fmu_signals)}
        return {slot.name for slot in pipeline.record_layout if slot.name not in exported}

    def new_context(self) -> _FMUContext:
        return _FMUContext(dict(self._missing))

    def stepper(self, backend: str | None = None) -> _PipelineAdapter:
        return self

    def advance(self, context: _FMUContext, t, q_meas, v_meas, reference) -> np.ndarray:
        fmu = self.fmu
        inputs = [q_meas, v_meas, *reference] if self._measured_velocity else [q_meas, *reference]
        fmu.set_reals(self._inputs, np.concatenate(inputs).tolist())
        fmu.do_step(t, self.dt)
        values, start = np.array(fmu.get_reals(self._refs)), 0
        for name, refs in self._outputs:
            context.signals[name] = values[start : start + len(refs)]
            start += len(refs)
        return context.signals["tau"]


def cosimulate(
    config: str | Path | Experiment,
    overrides: Sequence[str] = (),
    fmu_folder: Path | None = None,
    progress: bool = False,
    fmi_version: int = 2,
) -> Run:
    """Export both FMUs of ``config`` (a config file or name with ``overrides``, or an
    :class:`Experiment`) as FMI ``fmi_version`` (2 or 3) into ``fmu_folder`` (default: a temporary
    folder, removed) and co-simulate them; returns the :class:`~tarek.outputs.run.Run` (experiment,
    result, summary). The result's ``backend`` says what ran: ``fmu-fmi2`` or ``fmu-fmi3`` (the
    FMUs' generated C, stepped through fmpy)."""
    experiment = config if isinstance(config, Experiment) else load_experiment(config, list(overrides))
    with tempfile.TemporaryDirectory(prefix="tarek_cosim_") as tmp:
        folder = Path(tmp) if fmu_folder is None else Path(fmu_folder)
        pipeline_fmu = build_fmu(experiment, folder, plant=False, fmi_version=fmi_version)
        plant_fmu = build_fmu(experiment, folder, plant=True, fmi_version=fmi_version)
        pipe = FMUInstance(pipeline_fmu, {"use_reference_inputs": True})
        plant = FMUInstance(plant_fmu)
        try:
            result = experiment.run(
                progress,
                plant=_PlantAdapter(plant, experiment.plant),
                pipeline=_PipelineAdapter(pipe, experiment.pipeline),
            )
            for name in _PipelineAdapter.unexported(experiment.pipeline):  # not NaN columns: absent
                result.signals.pop(name, None)
            result.backend = f"fmu-fmi{fmi_version}"
        finally:
            pipe.close()
            plant.close()
    return Run.of(experiment, result)


def jacobi(pipeline_fmu: Path, plant_fmu: Path, steps: int, dt: float) -> np.ndarray:
    """A Jacobi master (libcosim's and OMSimulator's fixed-step algorithm) over ``steps``
    communication steps of ``dt``: both FMUs step from the same communication point, then the
    outputs are exchanged, so the plant gets each torque one period late. Rows: the plant's q
    after each step, then the pipeline's torque (a pipeline with measured velocities: q_meas and
    v_meas are connected; with an estimator only q_meas)."""
    pipe, plant = FMUInstance(pipeline_fmu), FMUInstance(plant_fmu)
    try:
        n = sum(1 for name in plant.vr if name.startswith("q["))
        q_out, v_out, tau_in = plant.refs("q", n), plant.refs("v", n), plant.refs("tau", n)
        velocity = "v_meas[1]" in pipe.vr
        meas = pipe.refs("q_meas", n) + (pipe.refs("v_meas", n) if velocity else [])
        state = q_out + (v_out if velocity else [])
        tau_out = pipe.refs("tau", n)
        pipe.set_reals(meas, plant.get_reals(state))
        plant.set_reals(tau_in, pipe.get_reals(tau_out))
        rows = []
        for k in range(steps):
            pipe.do_step(k * dt, dt)
            plant.do_step(k * dt, dt)
            tau, x = pipe.get_reals(tau_out), plant.get_reals(state)
            pipe.set_reals(meas, x)
            plant.set_reals(tau_in, tau)
            rows.append(x[:n] + tau)
        return np.array(rows)
    finally:
        pipe.close()
        plant.close()
