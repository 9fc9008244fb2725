"""The interface every controller implements."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, Literal

import casadi as ca
import numpy as np
from pydantic import AfterValidator

from tarek.blocks.layout import Signal, Tunable
from tarek.blocks.trajectories import JointTrajectory
from tarek.control.bounds import Region, Uncertainty, operating_region
from tarek.deprecation import deprecated
from tarek.dynamics.model import RobotModel
from tarek.spec import PerJoint, spec_field

__all__ = [
    "Controller",
    "Design",
    "Signal",
    "Tunable",
    "SLIDING_SURFACE",
    "TorqueLimit",
    "designed_arguments",
    "torque_limit_field",
]


def _positive_limits(value):
    if isinstance(value, list) and any(t <= 0 for t in value):
        raise ValueError("torque_limit_nm must be > 0")
    return value


#: a symmetric torque limit in a config: N m (one for all joints or one per joint), ``urdf`` (the
#: URDF's effort limits, by joint name) or ``None`` (none); :func:`torque_limit_field` declares it
TorqueLimit = Annotated[Literal["urdf"] | PerJoint | None, AfterValidator(_positive_limits)]


def torque_limit_field(what: str = "symmetric torque saturation of the controller's output") -> Any:
    """The ``torque_limit_nm`` field of a spec (a controller's or the plant's): a
    :data:`TorqueLimit`, default ``None``."""
    return spec_field(
        None, "N m", f"{what}: one number for all joints, one per joint, or urdf (the URDF's effort limits); null: none"
    )


#: the sliding surfaces of the sliding-mode laws
SLIDING_SURFACE = Signal("s", "rad/s", "sliding surface s = lambda e + e_dot")


@dataclass
class Design:
    """What building a controller from its config entry needs besides the entry: the model it
    controls, the control period (s), ``per_joint(key, values)`` (one value per joint, or a
    ConfigError naming the key), ``link(key)`` (a config's link key as tarek reads it), the
    motion it will track (trajectory over ``duration`` s, for the operating region) and the
    measurement noise's standard deviations (rad, rad/s: for ``gains: auto``).
    ``saturation``: the torque limit the controller's output meets (N m per joint: its own
    ``torque_limit_nm``, else the plant's), ``None`` without one (for anti-windup)."""

    model: RobotModel
    dt: float
    per_joint: Callable[[str, list], np.ndarray]
    link: Callable
    trajectory: JointTrajectory
    duration: float
    saturation: np.ndarray | None = None
    position_noise: np.ndarray | float = 0.0
    velocity_noise: np.ndarray | float = 0.0

    def uncertainty(self, bounds) -> Uncertainty:
        """The uncertainty set of a ``bounds:`` entry."""
        return Uncertainty(
            mass_error={self.link(k): v for k, v in bounds.mass_error_kg.items()},
            mass_error_fraction=bounds.mass_error_fraction,
            payload={self.link(k): v for k, v in bounds.payload_kg.items()},
            torque_bound=self.per_joint("bounds.torque_bound_nm", bounds.torque_bound_nm),
        )

    def region(self, margin: float) -> Region:
        return operating_region(self.trajectory, self.duration, margin)


class Controller(ABC):
    """A control law ``tau = law(state, q, v, q_ref, v_ref, a_ref)`` sampled every ``dt`` seconds,
    written once as CasADi expressions (:meth:`symbolic`) that run as generated code.

    Subclasses set ``n`` (joints), ``dt`` (s), :attr:`signals` (extra outputs, one value per
    joint, e.g. the sliding surfaces ``s``), :attr:`tunables` (the gains; :meth:`parameters` gives their values,
    runtime parameters of the generated code) and :attr:`state_size` (the running state, a flat
    vector starting at :meth:`initial_state_vector`), and implement :meth:`symbolic`. ``kind``
    is the controller's ``type:`` in a config and ``spec`` its schema there; ``from_spec`` builds
    it from a validated entry (:data:`tarek.control.CONTROLLERS` registers every kind).
    """

    kind: ClassVar[str]
    spec: ClassVar[type]

    @classmethod
    @abstractmethod
    def from_spec(cls, spec, design: Design) -> Controller:
        """The controller of a validated config entry ``spec``, designed on ``design``."""

    model: RobotModel  # the controller's model (its inertias are runtime parameters of the generated code)
    n: int
    dt: float
    signals: tuple[Signal, ...] = ()
    #: the name of the signal holding the sliding surfaces s, or ``None`` (a law without one)
    sliding_surface: ClassVar[str | None] = None
    tunables: tuple[Tunable, ...] = ()
    #: CasADi's scalar graph (SX, fastest code) or its matrix graph (MX: a law that reads a large
    #: parameter such as a lookup table, which SX would copy element by element every step).
    symbol_type = ca.SX

    @property
    def signal_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.signals)

    def parameters(self) -> dict[str, np.ndarray]:
        """The runtime parameters of :meth:`symbolic`: every tunable's name -> its values."""
        return {t.name: getattr(self, t.attribute) for t in self.tunables}

    @property
    def state_size(self) -> int:
        """Length of the running state (0: a law without memory)."""
        return 0

    def initial_state_vector(self) -> np.ndarray:
        return np.zeros(self.state_size)

    @abstractmethod
    def symbolic(self, p: dict, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        """(tau, x_next, signals) as CasADi expressions.

        ``p``: the slots of :meth:`parameters` as symbols; ``x``: the state vector (size
        ``state_size``); ``inverse_dynamics(q, v, a)``: the controller model's M a + N (symbolic);
        ``signals``: name -> expression of n values, one per entry of :attr:`signals`.
        """

    def describe(self) -> dict:
        """Parameters worth reporting in summary.json (JSON-serializable)."""
        return {}


def designed_arguments(args: tuple, lam, n_layer, dt, name: str) -> tuple:
    """(lam, n_layer, dt) of a ``designed(model, ...)`` call: the gains then the period as a keyword
    (``designed(model, lam, n_layer, dt=...)``), or the deprecated order with the period first
    (``designed(model, dt, lam, n_layer)``, also with lam and n_layer as keywords)."""
    if dt is None and args and (len(args) == 3 or (len(args) == 1 and lam is not None)):
        deprecated(f"{name}.designed(model, dt, lam, n_layer)", f"{name}.designed(model, lam, n_layer, dt=...)")
        dt, rest = args[0], list(args[1:])
        lam = rest.pop(0) if lam is None else lam
        n_layer = rest.pop(0) if n_layer is None else n_layer
    else:
        given = list(args)
        if len(given) > 2:
            raise TypeError(f"{name}.designed(model, lam, n_layer, dt=..., ...): the period and the rest are keywords")
        lam = given.pop(0) if given and lam is None else lam
        n_layer = given.pop(0) if given and n_layer is None else n_layer
    if lam is None or n_layer is None or dt is None:
        raise TypeError(f"{name}.designed needs lam, n_layer and dt")
    return lam, n_layer, dt
