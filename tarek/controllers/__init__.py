"""Trajectory-tracking controllers. Each is built once from an (estimated) robot model and
states its law as CasADi expressions; its running state is a flat vector held by the
pipeline, so that a run can be saved, restored and replayed."""

from .base import Controller
from .pid import PIDComputedTorque
from .smc import SlidingModeController
from .smfc import SlidingModeFuzzyController

__all__ = ["Controller", "PIDComputedTorque", "SlidingModeController", "SlidingModeFuzzyController"]
