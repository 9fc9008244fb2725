"""Trajectory-tracking controllers. Each is built once from an (estimated) robot model and
states its law as CasADi expressions; its running state is a flat vector held by the
pipeline, so that a run can be saved, restored and replayed."""

from tarek.control.base import Controller, Design
from tarek.control.pd_gravity import PDGravity
from tarek.control.pid import PIDComputedTorque
from tarek.control.smc import SlidingModeController
from tarek.control.smfc import SlidingModeFuzzyController

#: Every controller by its config ``type:``.
CONTROLLERS: dict[str, type[Controller]] = {
    c.kind: c for c in (PIDComputedTorque, PDGravity, SlidingModeController, SlidingModeFuzzyController)
}

__all__ = [
    "CONTROLLERS",
    "Controller",
    "Design",
    "PDGravity",
    "PIDComputedTorque",
    "SlidingModeController",
    "SlidingModeFuzzyController",
]
