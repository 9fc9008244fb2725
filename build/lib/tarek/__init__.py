"""tarek: robust and adaptive trajectory-tracking control of robot arms.

Physics comes from Pinocchio (URDF or example-robot-data), controllers follow the
dissertation "Design of Adaptive Sliding Mode Fuzzy Control for Robot Manipulator
Based on Extended Kalman Filter" (2000), with its errata corrected.

The Python API (an experiment from objects, no YAML; see ``examples/walkthrough.py``)::

    robot = tarek.RobotModel.load("ur5")
    trajectory = tarek.JointTrajectory([tarek.Fourier(0.25, cos=(0.2,))] * robot.n)
    pid = tarek.PIDComputedTorque(robot, kp=100, kd=20, ki=500, dt=1e-3)
    experiment = tarek.Experiment(tarek.Plant(robot, h=2e-4), tarek.Pipeline(pid, trajectory), duration=3.0)
    result = experiment.run()            # a SimulationResult; result.table() is a pyarrow Table
    summary = experiment.summary(result)  # what summary.json holds

The names below are imported on first use, so ``import tarek`` stays light.
"""

from importlib import import_module

from .errors import BuildError, ConfigError, DataError, FuzzyError, ModelError, TarekError
from .model import RobotModel

#: public name -> the module that defines it
_API = {
    "Context": "context",
    "Experiment": "experiment",
    "load_experiment": "experiment",
    "Pipeline": "pipeline",
    "Plant": "simulate",
    "PayloadEvent": "simulate",
    "DisturbanceEvent": "simulate",
    "SimulationResult": "simulate",
    "simulate": "simulate",
    "RunStatus": "layout",
    "Layout": "layout",
    "Slot": "layout",
    "PIDComputedTorque": "controllers",
    "SlidingModeController": "controllers",
    "SlidingModeFuzzyController": "controllers",
    "Uncertainty": "controllers.bounds",
    "operating_region": "controllers.bounds",
    "ExtendedKalmanFilter": "estimation",
    "PARAMETRIZATIONS": "estimation",
    "JointTrajectory": "trajectories",
    "Constant": "trajectories",
    "Difficult": "trajectories",
    "Fourier": "trajectories",
    "Quintic": "trajectories",
    "build_fmu": "fmu.build",
    "cosimulate": "fmu.cosim",
}

__all__ = ["RobotModel", "TarekError", "ConfigError", "ModelError", "FuzzyError", "DataError", "BuildError", *_API]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _API:
        value = getattr(import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tarek' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
