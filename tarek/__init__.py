"""tarek: robust and adaptive trajectory-tracking control of robot arms.

Physics comes from Pinocchio (URDF or example-robot-data), controllers follow the
dissertation "Design of Adaptive Sliding Mode Fuzzy Control for Robot Manipulator
Based on Extended Kalman Filter" (2000), with its errata corrected.

The Python API (an experiment from objects, no YAML; see ``examples/walkthrough.py``)::

    robot = tarek.RobotModel.load("ur5")
    trajectory = tarek.JointTrajectory([tarek.Fourier(0.25, cos=(0.2,))] * robot.n)
    pid = tarek.PIDComputedTorque(robot, kp=100, kd=20, ki=500, dt=1e-3)
    experiment = tarek.Experiment(tarek.Plant(robot, dt=2e-4), tarek.Pipeline(pid, trajectory), duration=3.0)
    result = experiment.run()            # a SimulationResult; result.table() is a pyarrow Table
    summary = experiment.summary(result)  # what summary.json holds

The names below are imported on first use, so ``import tarek`` stays light.
"""

import sys
from importlib import import_module
from typing import TYPE_CHECKING

from tarek.deprecation import OldModules
from tarek.dynamics.model import RobotModel
from tarek.errors import BuildError, ConfigError, DataError, FuzzyError, ModelError, TarekError

if TYPE_CHECKING:  # the same names for type checkers and IDEs (tests/test_api.py: they agree with _API)
    from tarek.blocks.layout import Layout, Slot
    from tarek.blocks.status import RunStatus
    from tarek.blocks.trajectories import (
        Chirp,
        Constant,
        Difficult,
        ExponentialChirp,
        Fourier,
        JointTrajectory,
        Quintic,
        Ramp,
        Step,
        TrapezoidalWaypoints,
        Waypoints,
    )
    from tarek.config.build import load_experiment
    from tarek.control import PDGravity, PIDComputedTorque, SlidingModeController, SlidingModeFuzzyController
    from tarek.control.bounds import Uncertainty, operating_region
    from tarek.deploy.bench import bench_controller
    from tarek.deploy.export import export_controller
    from tarek.estimation import PARAMETRIZATIONS, ExtendedKalmanFilter
    from tarek.fmu.build import build_fmu
    from tarek.fmu.cosim import cosimulate
    from tarek.outputs.metrics import summarize
    from tarek.outputs.run import Run, run
    from tarek.outputs.summary import Summary
    from tarek.simulation.context import Context
    from tarek.simulation.experiment import Experiment
    from tarek.simulation.mujoco_plant import MujocoPlant
    from tarek.simulation.pipeline import Pipeline
    from tarek.simulation.plant import DisturbanceEvent, PayloadEvent, Plant
    from tarek.simulation.result import SimulationResult
    from tarek.simulation.simulate import simulate

#: public name -> the module that defines it (imported on first use)
_API = {
    "Context": "simulation.context",
    "Experiment": "simulation.experiment",
    "load_experiment": "config.build",
    "Pipeline": "simulation.pipeline",
    "Plant": "simulation.plant",
    "MujocoPlant": "simulation.mujoco_plant",
    "PayloadEvent": "simulation.plant",
    "DisturbanceEvent": "simulation.plant",
    "SimulationResult": "simulation.result",
    "simulate": "simulation.simulate",
    "RunStatus": "blocks.status",
    "Layout": "blocks.layout",
    "Slot": "blocks.layout",
    "PIDComputedTorque": "control",
    "PDGravity": "control",
    "SlidingModeController": "control",
    "SlidingModeFuzzyController": "control",
    "Uncertainty": "control.bounds",
    "operating_region": "control.bounds",
    "ExtendedKalmanFilter": "estimation",
    "PARAMETRIZATIONS": "estimation",
    "JointTrajectory": "blocks.trajectories",
    "Constant": "blocks.trajectories",
    "Difficult": "blocks.trajectories",
    "Fourier": "blocks.trajectories",
    "Quintic": "blocks.trajectories",
    "Step": "blocks.trajectories",
    "Ramp": "blocks.trajectories",
    "Waypoints": "blocks.trajectories",
    "TrapezoidalWaypoints": "blocks.trajectories",
    "Chirp": "blocks.trajectories",
    "ExponentialChirp": "blocks.trajectories",
    "build_fmu": "fmu.build",
    "export_controller": "deploy.export",
    "bench_controller": "deploy.bench",
    "cosimulate": "fmu.cosim",
    "run": "outputs.run",
    "Run": "outputs.run",
    "summarize": "outputs.metrics",
    "Summary": "outputs.summary",
}

__all__ = ["RobotModel", "TarekError", "ConfigError", "ModelError", "FuzzyError", "DataError", "BuildError", *_API]
__version__ = "0.1.0"

# the module paths of before the layers import for one more release, with a warning (tarek/deprecation.py)
if not any(isinstance(finder, OldModules) for finder in sys.meta_path):
    sys.meta_path.append(OldModules())


def __getattr__(name: str):
    if name in _API:
        value = getattr(import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tarek' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
