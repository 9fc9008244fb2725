"""Trajectory-tracking controllers. Each is built once from an (estimated) robot model and
keeps its running state in a separate object (``initial_state()``), so that a run can be
saved, restored and replayed."""

from .base import Controller
from .pid import PIDComputedTorque, PIDState
from .smc import SlidingModeController
from .smfc import SlidingModeFuzzyController

__all__ = ["Controller", "PIDComputedTorque", "PIDState", "SlidingModeController", "SlidingModeFuzzyController"]
