"""``tarek cosim``: co-simulate a config's pipeline FMU and plant FMU with fmpy.

The master is :meth:`tarek.experiment.Experiment.run` (i.e. :func:`tarek.simulate.simulate`) itself, given
two adapters that forward to
the FMUs: one step order, written once. The communication step is the control period; the
plant FMU sub-steps internally. The pipeline FMU receives the references as inputs
(``use_reference_inputs = true``); the co-simulation equals ``tarek run`` bit for bit (tested).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..experiment import Experiment, load_experiment
from ..simulate import SimulationResult
from .build import build_fmu

__all__ = ["FMUInstance", "cosimulate"]


class FMUInstance:
    """An fmpy FMU2Slave with variables by name (``q[1]`` ...), instantiated and, unless
    ``initialize=False``, initialized with ``parameters`` (name -> value) set first. ``dt`` is the
    FMU's DefaultExperiment step size."""

    def __init__(self, path: Path, parameters: dict | None = None, initialize: bool = True, name: str | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        path = Path(path)
        self.description = read_model_description(str(path))
        self.folder = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.dt = float(self.description.defaultExperiment.stepSize)
        identifier = self.description.coSimulation.modelIdentifier
        self.slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self.folder,
            modelIdentifier=identifier,
            instanceName=name or path.stem,
        )
        self.slave.instantiate()
        if initialize:
            self.initialize(parameters)

    def initialize(self, parameters: dict | None = None) -> FMUInstance:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in (parameters or {}).items():
            if isinstance(value, bool):
                self.slave.setBoolean([self.vr[name]], [value])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])
        self.slave.exitInitializationMode()
        return self

    def refs(self, name: str, count: int) -> list[int]:
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


class _PlantAdapter:
    """What :func:`simulate` needs of a plant, forwarded to the plant FMU (one setReal, one doStep,
    one getReal per control period)."""

    def __init__(self, fmu: FMUInstance, n: int, h: float):
        self.fmu, self.n, self.h = fmu, n, h
        self._tau, self._state = fmu.refs("tau", n), fmu.refs("q", n) + fmu.refs("v", n)

    def advance(self, q, v, tau, first_step, steps):
        s = self.fmu.slave
        s.setReal(self._tau, tau.tolist())
        s.doStep(currentCommunicationPoint=first_step * self.h, communicationStepSize=steps * self.h)
        state = np.array(s.getReal(self._state))
        return state[: self.n], state[self.n :]


class _PipelineAdapter:
    """What :func:`simulate` needs of a pipeline, forwarded to the pipeline FMU (one setReal of
    all inputs, one doStep, one getReal of all outputs per step)."""

    def __init__(self, fmu: FMUInstance, pipeline):
        self.fmu, self.n, self.dt = fmu, pipeline.n, pipeline.dt
        self.trajectory, self.signal_names = pipeline.trajectory, pipeline.signal_names
        n = self.n
        self._measured_velocity = pipeline.estimator is None
        self._inputs = [
            r
            for name in ("q_meas", "v_meas", "q_ref", "v_ref", "a_ref")
            if name != "v_meas" or self._measured_velocity
            for r in fmu.refs(name, n)
        ]
        counts = {"theta_hat": pipeline.estimator.p if pipeline.estimator is not None else 0}
        self._layout = [(name, counts.get(name, n)) for name in self.signal_names if name != "nis"]  # after tau
        self._outputs = fmu.refs("tau", n) + [r for name, count in self._layout for r in fmu.refs(name, count)]
        self.signals: dict[str, np.ndarray] = {}
        if "nis" in self.signal_names:
            self.signals["nis"] = np.array([np.nan])  # not an FMU output

    def step(self, t, q_meas, v_meas, reference):
        s = self.fmu.slave
        inputs = [q_meas, v_meas, *reference] if self._measured_velocity else [q_meas, *reference]
        s.setReal(self._inputs, np.concatenate(inputs).tolist())
        s.doStep(currentCommunicationPoint=t, communicationStepSize=self.dt)
        values, start = np.array(s.getReal(self._outputs)), self.n
        for name, count in self._layout:
            self.signals[name] = values[start : start + count]
            start += count
        return values[: self.n]


def cosimulate(
    config: str | Path, overrides: Sequence[str] = (), fmu_folder: Path | None = None, progress: bool = False
) -> tuple[SimulationResult, Experiment]:
    """Export both FMUs of ``config`` and co-simulate them; returns (result, experiment)."""
    experiment = load_experiment(config, list(overrides))
    c = experiment.config
    with tempfile.TemporaryDirectory(prefix="tarek_cosim_") as tmp:
        folder = Path(tmp) if fmu_folder is None else Path(fmu_folder)
        pipeline_fmu = build_fmu(experiment.file, folder, plant=False, overrides=list(overrides))
        plant_fmu = build_fmu(experiment.file, folder, plant=True, overrides=list(overrides))
        pipe = FMUInstance(pipeline_fmu, {"use_reference_inputs": True})
        plant = FMUInstance(plant_fmu)
        try:
            result = experiment.run(
                progress,
                plant=_PlantAdapter(plant, experiment.plant_model.n, c.plant_step_s),
                pipeline=_PipelineAdapter(pipe, experiment.pipeline),
            )
        finally:
            pipe.close()
            plant.close()
    return result, experiment
