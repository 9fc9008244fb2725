"""``tarek cosim``: co-simulate a config's pipeline FMU and plant FMU with fmpy.

The master is :meth:`tarek.experiment.Experiment.run` (i.e. :func:`tarek.simulate.simulate`) itself, given two adapters that forward to
the FMUs: one step order, written once. The communication step is the control period; the
plant FMU sub-steps internally. The pipeline FMU receives the references as inputs
(``use_reference_inputs = true``), so the co-simulation equals ``tarek run`` to round-off.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..experiment import load_experiment
from .build import build_fmu

__all__ = ["FMUInstance", "cosimulate", "release"]


class FMUInstance:
    """An fmpy FMU2Slave with variables by name (``q[1]`` ...), instantiated and initialized."""

    def __init__(self, path: Path, parameters: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.description = read_model_description(str(path))
        self.folder = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        identifier = self.description.coSimulation.modelIdentifier
        # pythonfmu imports the slave module into this (Python) process; a module cached from an
        # earlier instance of the same FMU makes its class lookup fail, so import it afresh
        sys.modules.pop(identifier, None)
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.folder,
                               modelIdentifier=identifier, instanceName=path.stem)
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in (parameters or {}).items():
            if isinstance(value, bool):
                self.slave.setBoolean([self.vr[name]], [value])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])
        self.slave.exitInitializationMode()

    def refs(self, name: str, count: int) -> list[int]:
        return [self.vr[f"{name}[{i + 1}]"] for i in range(count)]

    def close(self) -> None:
        release(self.slave)
        shutil.rmtree(self.folder, ignore_errors=True)


def release(slave) -> None:
    """Terminate an fmpy FMU2Slave of a pythonfmu FMU, but neither free the instance nor unload
    its library. pythonfmu runs the slave in *this* interpreter: unloading leaves objects that
    point into the library, and freeing corrupts memory that a later garbage collection touches
    (segmentation faults seen in the test suite with pythonfmu 0.7). The instance lives until the
    process exits, a few hundred kB per co-simulation."""
    slave.terminate()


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
        self._inputs = [r for name in ("q_meas", "v_meas", "q_ref", "v_ref", "a_ref") if name != "v_meas" or self._measured_velocity
                        for r in fmu.refs(name, n)]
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


def cosimulate(config: str | Path, overrides: list[str] = (), fmu_folder: Path | None = None, progress: bool = False):
    """Export both FMUs of ``config`` and co-simulate them; returns (result, experiment).

    The FMUs run in a spawned child process: pythonfmu executes their Python inside the
    importing interpreter and leaves it damaged (later garbage collections crash), so this
    process only receives the result. As with any spawned process, a script that calls this
    must guard its entry point (``if __name__ == "__main__":``), or the child re-runs it."""
    experiment = load_experiment(config, list(overrides))
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        result = pool.submit(_cosimulate_here, str(experiment.file), list(overrides),
                             None if fmu_folder is None else str(fmu_folder), progress).result()
    return result, experiment


def _cosimulate_here(config: str, overrides: list[str], fmu_folder: str | None, progress: bool):
    experiment = load_experiment(config, overrides)
    c = experiment.config
    with tempfile.TemporaryDirectory(prefix="tarek_cosim_") as tmp:
        folder = Path(tmp) if fmu_folder is None else Path(fmu_folder)
        pipeline_fmu = build_fmu(experiment.file, folder, plant=False, overrides=list(overrides))
        plant_fmu = build_fmu(experiment.file, folder, plant=True, overrides=list(overrides))
        pipe = FMUInstance(pipeline_fmu, {"use_reference_inputs": True})
        plant = FMUInstance(plant_fmu)
        try:
            result = experiment.run(progress, plant=_PlantAdapter(plant, experiment.plant_model.n, c.plant_step_s),
                                    pipeline=_PipelineAdapter(pipe, experiment.pipeline))
            result.backend = c.backend  # what the FMUs' steps ran on (the master loop is this Python loop)
            return result
        finally:
            pipe.close()
            plant.close()
