"""An experiment: a plant, a pipeline and how to run them, as Python objects.

``Experiment(plant, pipeline, duration, ...)`` is the whole experiment (the Python API: no YAML
involved); :func:`tarek.config.build.load_experiment` makes one from a config.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tarek.blocks import trajectories as tr
from tarek.deprecation import deprecated
from tarek.dynamics.base_parameters import BaseParameters, base_parameters
from tarek.dynamics.model import RobotModel
from tarek.errors import ConfigError, ModelError
from tarek.estimation import Estimator
from tarek.simulation.mujoco_plant import MujocoPlant
from tarek.simulation.pipeline import Pipeline
from tarek.simulation.plant import Plant
from tarek.simulation.result import SimulationResult
from tarek.simulation.simulate import simulate

if TYPE_CHECKING:  # the config an experiment was built from, carried along (tarek.config builds it)
    from tarek.config import ExperimentConfig

__all__ = ["Experiment"]


@dataclass(eq=False)
class Experiment:
    """Everything one run needs: the plant (the true arm and its events), the pipeline, the
    duration (s), the initial state (``None``: on the trajectory at rest), the measurement noise
    standard deviations (rad, rad/s; one value or one per joint), the noise seed and the
    divergence limit on |q - q_ref| (rad). ``config`` and ``file`` are set when it was built from
    a config (``tarek run`` writes them back); an experiment made from objects has neither."""

    plant: Plant | MujocoPlant
    pipeline: Pipeline
    duration: float
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    position_noise: np.ndarray | float = 0.0
    velocity_noise: np.ndarray | float = 0.0
    seed: int = 0
    max_position_error: float = np.inf
    name: str = "experiment"
    config: ExperimentConfig | None = None
    file: Path | None = None

    def __post_init__(self):
        if self.plant.n != self.pipeline.n:
            raise ModelError(f"the plant has {self.plant.n} joints, the pipeline {self.pipeline.n}")
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise ModelError(f"duration must be a positive number of seconds, got {self.duration}")

    @property
    def plant_model(self) -> RobotModel:
        """The true arm (without its payloads)."""
        return self.plant.robot

    @property
    def controller_model(self) -> RobotModel:
        """The controller's model (the filter's, at theta_0, when there is an estimator)."""
        return self.pipeline.controller.model

    @property
    def robot(self) -> str:
        """What the arm was loaded from: the config's ``robot:`` or the model's name."""
        return self.config.robot if self.config is not None else self.plant_model.name

    @property
    def control_rate_hz(self) -> float:
        return self.config.control_rate_hz if self.config is not None else 1.0 / self.pipeline.dt

    @cached_property
    def plant_base(self) -> tuple[BaseParameters, np.ndarray]:
        """The plant's base parameters: their definition and their true values (computed once)."""
        base = base_parameters(self.plant_model)
        return base, base.from_standard(self.plant_model.standard_parameters())

    @property
    def estimator(self) -> Estimator:
        """The pipeline's estimator (an error for an experiment without one)."""
        if self.pipeline.estimator is None:
            raise ConfigError(f"{self.file or self.name}: this experiment has no estimator")
        return self.pipeline.estimator

    def theta_true(self) -> np.ndarray:
        """The estimator's parameters of the plant (what theta_hat should reach)."""
        return self.estimator.param.of_model(self.plant_model)

    def base_parameter_error(self, theta: np.ndarray) -> float:
        """|B theta_std(theta) - B theta_std,true| / |B theta_std,true|: an estimate's distance from the
        plant in the identifiable (base) parameters, comparable across parametrizations."""
        base, true = self.plant_base
        with np.errstate(over="ignore", invalid="ignore"):  # a huge estimate: an infinite error, said below
            estimate = base.from_standard(self.estimator.param.standard(theta))
            difference = estimate - true
        return _norm_ratio(difference, true)

    def excitation(self, trajectory: tr.JointTrajectory, duration: float) -> float:
        """The condition number of the plant's base regressor along ``trajectory`` over ``duration`` s."""
        from tarek.dynamics.regressor import trajectory_condition_number

        return trajectory_condition_number(self.plant_model, self.plant_base[0], trajectory, duration)

    def initial_state(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(q0, v0) in rad and rad/s; ``None``: on the trajectory at rest."""
        return self.q0, self.v0

    def run(self, progress: bool = False, plant=None, pipeline=None, interruptible: bool = False) -> SimulationResult:
        """Simulate the closed loop (a fresh run every call); ``plant`` and ``pipeline`` may be
        replaced by objects with the same interface (the co-simulation passes adapters to the FMUs);
        ``interruptible``: Ctrl-C ends the run with what was computed (:func:`tarek.simulation.simulate.simulate`)."""
        return simulate(
            self.plant if plant is None else plant,
            self.pipeline if pipeline is None else pipeline,
            self.duration,
            q0=self.q0,
            v0=self.v0,
            position_noise=self.position_noise,
            velocity_noise=self.velocity_noise,
            seed=self.seed,
            max_position_error=self.max_position_error,
            progress=progress,
            interruptible=interruptible,
        )

    def summary(self, result: SimulationResult) -> Any:
        """Deprecated: ``tarek.run(experiment).summary``, or ``tarek.summarize(result, experiment)``."""
        from tarek.outputs.metrics import summarize  # the deprecated spelling's one import upwards

        deprecated("Experiment.summary(result)", "tarek.run(experiment).summary or tarek.summarize(result, experiment)")
        return summarize(result, self)


def _norm_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """|a| / |b| computed without overflow or underflow (each scaled by the largest entry of both):
    inf when ``a`` is not finite, nan when ``b`` is zero or not finite (no relative error then)."""
    if not np.all(np.isfinite(b)):
        return float("nan")
    if not np.all(np.isfinite(a)):
        return float("inf")
    scale = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)))
    size = float(np.linalg.norm(b / scale)) if scale > 0 else 0.0
    return float(np.linalg.norm(a / scale)) / size if size > 0 else float("nan")
