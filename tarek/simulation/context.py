"""A pipeline's running state, apart from its definition (Drake's System/Context split).

A :class:`~tarek.simulation.pipeline.Pipeline` is a definition: its blocks, their layouts and the
generated step. Everything a run changes lives in a :class:`Context`: the state vector (laid
out by ``Pipeline.state_layout``: the filter's mean and covariance, the held torque, the
controller's integrators), the runtime parameters (a copy of the pipeline's defaults, so a run
may tune a gain without touching the pipeline) and the last step's record. A context can be
copied and restored, which is what reproducible runs and FMU state save/restore need.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tarek.blocks.layout import Layout
from tarek.codegen.parameters import ParameterLayout
from tarek.errors import ModelError

__all__ = ["Context"]


@dataclass(eq=False)
class Context:
    """State, parameters and last record of one run of a pipeline (see the module docstring)."""

    state_layout: Layout
    record_layout: Layout
    state: np.ndarray
    parameters: ParameterLayout
    record: np.ndarray

    def __post_init__(self):
        self.state = np.array(self.state, dtype=float)
        if self.state.shape != (self.state_layout.size,):
            raise ModelError(f"a pipeline state has {self.state_layout.size} values, got {self.state.size}")
        self.record = np.array(self.record, dtype=float)

    def copy(self) -> Context:
        """An independent copy (restore it to replay from this point)."""
        return Context(self.state_layout, self.record_layout, self.state, self.parameters.copy(), self.record)

    def set_parameter(self, name: str, values) -> None:
        """Change one runtime parameter (a gain, the filter's noise, ...) of this run only."""
        self.parameters.set(name, values)

    def part(self, name: str) -> np.ndarray:
        """One slot of the state (a view): ``estimator``, ``tau_held`` or ``controller``."""
        return self.state[self.state_layout.slice(name)]

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """The last step's record by name: q_ref, v_ref, tau and the blocks' signals (copies)."""
        return {name: values.copy() for name, values in self.record_layout.split(self.record).items()}
