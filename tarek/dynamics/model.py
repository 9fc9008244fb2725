"""Robot model: one Pinocchio ``Model`` with its own ``Data``, plus joint friction.

A :class:`RobotModel` is built from a URDF file or an example-robot-data name and
answers the dynamics questions every block of tarek asks: mass matrix, nonlinear
effects, gravity, inverse dynamics (RNEA), forward dynamics (ABA), the joint
torque regressor and the standard inertial parameters. Modified copies (other
link masses, a payload, friction) are new objects; the original is untouched.

Units are SI: rad, rad/s, rad/s^2, N m, kg, m. Vectors have one entry per joint
(``n = nq = nv``), in Pinocchio's joint order.

Friction is viscous plus Coulomb per joint (:mod:`tarek.dynamics.friction`): tarek adds it to
the nonlinear effects and the inverse dynamics and subtracts it from the torque before ABA.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from tarek.deprecation import deprecated
from tarek.dynamics.friction import add_friction, friction_torque, remove_friction
from tarek.dynamics.urdf import load_urdf
from tarek.errors import ModelError

__all__ = [
    "RobotModel",
    "PARAMETER_NAMES",
    "parameter_unit",
]

#: Names of Pinocchio's ten dynamic parameters of one body (``Inertia.toDynamicParameters``).
PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
_PARAMETER_UNITS = {"m": "kg", "mc": "kg m", "I": "kg m^2"}


def parameter_unit(name: str) -> str:
    """The unit of a standard (or base) inertial parameter named like ``mcx_2`` or ``Izz_1``: a
    base parameter has the unit of the standard parameter that leads it."""
    kind = name.split("_")[0]
    for prefix in ("mc", "m", "I"):
        if kind.startswith(prefix) and kind in PARAMETER_NAMES:
            return _PARAMETER_UNITS[prefix]
    raise ModelError(f"not an inertial parameter name: {name!r}")


def _finite_body(inertia: pin.Inertia) -> bool:
    """Whether a body's spatial inertia (about its joint: mass, first and second moments) is finite:
    a huge mass or scale (1e308 kg) overflows it, and the dynamics would have no numbers to work with."""
    return bool(np.all(np.isfinite(inertia.matrix())))


def _vector(value, n: int, name: str, what: str = "one per joint") -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (n,):
        raise ModelError(f"{name} must be a vector of {n} values ({what}), got shape {array.shape}")
    return array


class RobotModel:
    """A serial or tree arm of 1-DoF joints (revolute or prismatic), with friction.

    Parameters
    ----------
    model:
        The Pinocchio model. It is copied; ``RobotModel`` owns its ``Data``.
    name:
        A label for reports (the URDF file or example-robot-data name).
    viscous, coulomb:
        Friction coefficients per joint (N m s/rad and N m); default zero.
    """

    def __init__(self, model: pin.Model, name: str = "robot", viscous=None, coulomb=None):
        _check_arm(model, name)
        self.model = pin.Model(model)
        self.data = self.model.createData()
        self.name = name
        n = self.model.nv
        self.viscous = np.zeros(n) if viscous is None else _vector(viscous, n, "viscous friction")
        self.coulomb = np.zeros(n) if coulomb is None else _vector(coulomb, n, "Coulomb friction")
        if np.any(self.viscous < 0) or np.any(self.coulomb < 0):
            raise ModelError("friction coefficients must be >= 0")
        self.has_friction = bool(self.viscous.any() or self.coulomb.any())

    # ------------------------------------------------------------------ building
    @classmethod
    def load(
        cls,
        robot: str | Path,
        *,
        locked_joints: Sequence[str] = (),
        gravity: Sequence[float] | None = None,
        base_dir: str | Path | None = None,
        joints: Sequence[str] | None = None,
        locked_positions: Mapping[str, float] | None = None,
    ) -> RobotModel:
        """Build from a URDF path or an example-robot-data name.

        ``robot`` is tried first as a file (see :func:`~tarek.dynamics.urdf.resolve_urdf`); a string that
        names no file and does not end in ``.urdf`` is taken as an example-robot-data
        name. ``locked_joints`` are frozen at the robot's neutral configuration
        (e.g. the Panda's fingers), or at ``locked_positions`` (rad or m by joint name);
        ``joints`` instead names the joints that move, and every other one is locked.
        ``gravity`` is the gravity vector in the base frame (m/s^2); Pinocchio's default is
        (0, 0, -9.81).
        """
        model, label = load_urdf(
            robot, locked_joints=locked_joints, base_dir=base_dir, joints=joints, locked_positions=locked_positions
        )
        result = cls(model, name=label)
        if gravity is not None:
            result = result.with_gravity(gravity)
        return result

    def copy(self) -> RobotModel:
        """An independent copy (own Model and Data)."""
        return RobotModel(self.model, self.name, self.viscous.copy(), self.coulomb.copy())

    def with_link_masses(self, masses: Mapping[str | int, float]) -> RobotModel:
        """Copy with other masses for some links.

        Keys are joint names, link names or 1-based joint indices; the body moved by
        that joint keeps its centre of mass and its rotational inertia scales with
        the mass (uniform change of density). Point masses stay point masses.
        """
        out = self.copy()
        for key, mass in masses.items():
            j = out.joint_id(key)
            if not np.isfinite(mass) or mass <= 0:
                raise ModelError(f"mass of link {key!r} must be a positive number of kg, got {mass}")
            old = out.model.inertias[j]
            if old.mass <= 0:
                raise ModelError(f"link {key!r} has no mass to rescale; add a payload instead")
            new = pin.Inertia(mass, old.lever.copy(), old.inertia * (mass / old.mass))
            if not _finite_body(new):
                raise ModelError(f"mass {mass:g} kg of link {key!r} makes its inertia not a finite number")
            out.model.inertias[j] = new
        return out

    def with_mass_scale(self, scale: float) -> RobotModel:
        """Copy with every link's mass and rotational inertia multiplied by ``scale``."""
        if not np.isfinite(scale) or scale <= 0:
            raise ModelError(f"mass scale must be a positive number, got {scale}")
        out = self.copy()
        for j in range(1, out.model.njoints):
            old = out.model.inertias[j]
            new = pin.Inertia(old.mass * scale, old.lever.copy(), old.inertia * scale)
            if not _finite_body(new):
                raise ModelError(
                    f"mass scale {scale:g} makes the inertia of the link moved by {out.model.names[j]!r} "
                    f"not a finite number (mass {old.mass * scale:g} kg)"
                )
            out.model.inertias[j] = new
        return out

    def with_payload(self, link: str | int, mass: float, position: Sequence[float] | None = None) -> RobotModel:
        """Copy with a point mass added to a link (a negative mass removes one).

        ``position`` is the payload's position in the frame of the joint moving the
        link (m); by default the link's centre of mass, which for the dissertation's
        point-mass arm is the link's end (section 7.2.3: link 2 gains 2.3 kg).
        """
        out = self.copy()
        j = out.joint_id(link)
        old = out.model.inertias[j]
        where = old.lever.copy() if position is None else _vector(position, 3, "payload position")
        new = old + pin.Inertia(float(mass), where, np.zeros((3, 3)))
        if not _finite_body(new):
            raise ModelError(
                f"payload of {mass:g} kg on link {link!r} makes the body's inertia about its joint not a finite number"
            )
        if not new.mass > 0 or np.linalg.eigvalsh(new.inertia).min() < -1e-12 * max(1.0, new.mass):
            raise ModelError(f"payload of {mass} kg on link {link!r} leaves a non-physical body (mass {new.mass} kg)")
        out.model.inertias[j] = new
        return out

    def with_friction(self, viscous=None, coulomb=None) -> RobotModel:
        """Copy with viscous (N m s/rad) and Coulomb (N m) friction per joint."""
        n = self.n
        return RobotModel(
            self.model,
            self.name,
            self.viscous if viscous is None else np.broadcast_to(np.asarray(viscous, float), (n,)).copy(),
            self.coulomb if coulomb is None else np.broadcast_to(np.asarray(coulomb, float), (n,)).copy(),
        )

    def with_gravity(self, gravity: Sequence[float]) -> RobotModel:
        """Copy with the gravity vector ``gravity`` (m/s^2, base frame)."""
        g = _vector(gravity, 3, "gravity", "x, y, z in m/s^2, in the base frame")
        out = self.copy()
        out.model.gravity = pin.Motion(g, np.zeros(3))
        return out

    def set_gravity(self, gravity: Sequence[float]) -> None:
        """Deprecated (the one method that changed a model in place): :meth:`with_gravity`."""
        deprecated("RobotModel.set_gravity(g)", "robot = robot.with_gravity(g), a copy as every other change")
        g = _vector(gravity, 3, "gravity", "x, y, z in m/s^2, in the base frame")
        self.model.gravity = pin.Motion(g, np.zeros(3))

    # ------------------------------------------------------------------ description
    @property
    def n(self) -> int:
        """Number of joints (= nq = nv)."""
        return self.model.nv

    @property
    def gravity(self) -> np.ndarray:
        return self.model.gravity.linear.copy()

    @property
    def joint_names(self) -> list[str]:
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    @property
    def revolute(self) -> list[bool]:
        """Whether each joint turns (its position an angle, rad) rather than slides (m)."""
        kinds = [self.model.joints[j].shortname() for j in range(1, self.model.njoints)]
        return [not (kind.startswith("JointModelP") and kind != "JointModelPlanar") for kind in kinds]

    @property
    def link_masses(self) -> np.ndarray:
        """Mass moved by each joint's body (kg; fixed-joint children are merged in)."""
        return np.array([self.model.inertias[j].mass for j in range(1, self.model.njoints)])

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()

    @property
    def velocity_limit(self) -> np.ndarray:
        return self.model.velocityLimit.copy()

    @property
    def effort_limit(self) -> np.ndarray:
        return self.model.effortLimit.copy()

    def joint_id(self, key: str | int) -> int:
        """Pinocchio joint id (1..n) of a joint name, a link name or a 1-based index."""
        m = self.model
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            if 1 <= key <= self.n:
                return int(key)
            raise ModelError(f"joint index {key} out of range: {self.name} has joints 1..{self.n}")
        if isinstance(key, str):
            if m.existJointName(key):
                return m.getJointId(key)
            if m.existFrame(key):
                joint = m.frames[m.getFrameId(key)].parentJoint
                if joint > 0:
                    return joint
        links = [f.name for f in m.frames if f.type == pin.FrameType.BODY]
        raise ModelError(
            f"no joint or link {key!r} in {self.name}; joints: {', '.join(self.joint_names)}; "
            f"links: {', '.join(links)}; or a 1-based joint index"
        )

    def standard_parameters(self) -> np.ndarray:
        """The 10 dynamic parameters of each body, stacked (``PARAMETER_NAMES`` order)."""
        return np.concatenate([self.model.inertias[j].toDynamicParameters() for j in range(1, self.model.njoints)])

    def standard_parameter_names(self) -> list[str]:
        return [f"{p}_{j}" for j in range(1, self.model.njoints) for p in PARAMETER_NAMES]

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space inertia matrix M(q), symmetric (n x n)."""
        q = _vector(q, self.n, "q")
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def friction_torque(self, v) -> np.ndarray:
        """F(v) = viscous v + coulomb sign(v) (N m)."""
        v = _vector(v, self.n, "v")
        return friction_torque(self.viscous, self.coulomb, v)

    def coriolis(self, q, v) -> np.ndarray:
        """Coriolis and centrifugal torques C(q, v) v (N m), without gravity and friction."""
        q, v = _vector(q, self.n, "q"), _vector(v, self.n, "v")
        return pin.rnea(self.model, self.data, q, v, np.zeros(self.n)) - pin.computeGeneralizedGravity(
            self.model, self.data, q
        )

    def gravity_torque(self, q: ArrayLike) -> np.ndarray:
        """Gravity torques g(q) (N m)."""
        return pin.computeGeneralizedGravity(self.model, self.data, _vector(q, self.n, "q")).copy()

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> np.ndarray:
        """N(q, v) = C(q, v) v + g(q) + F(v) (N m), eq. (2.37)."""
        return self.inverse_dynamics(q, v, np.zeros(self.n))

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> np.ndarray:
        """tau = M(q) a + N(q, v) (RNEA plus friction), N m."""
        q, v, a = _vector(q, self.n, "q"), _vector(v, self.n, "v"), _vector(a, self.n, "a")
        return add_friction(pin.rnea(self.model, self.data, q, v, a), self.viscous, self.coulomb, v)

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """a = M(q)^-1 (tau - N(q, v)) (ABA with friction), rad/s^2."""
        q, v, tau = _vector(q, self.n, "q"), _vector(v, self.n, "v"), _vector(tau, self.n, "tau")
        return pin.aba(self.model, self.data, q, v, remove_friction(tau, self.viscous, self.coulomb, v)).copy()

    def regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> np.ndarray:
        """Joint torque regressor Y (n x 10 n): rigid-body torque = Y @ standard_parameters()."""
        q, v, a = _vector(q, self.n, "q"), _vector(v, self.n, "v"), _vector(a, self.n, "a")
        return pin.computeJointTorqueRegressor(self.model, self.data, q, v, a).copy()

    def random_states(self, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Random (q, v, a), each (count x n): q uniform within the joint limits
        (infinite limits taken as +-pi), v and a standard normal."""
        rng = np.random.default_rng(seed)
        lower, upper = self.position_limits
        lower = np.where(np.isfinite(lower) & (lower > -1e10), lower, -np.pi)
        upper = np.where(np.isfinite(upper) & (upper < 1e10), upper, np.pi)
        q = rng.uniform(lower, upper, size=(count, self.n))
        return q, rng.standard_normal((count, self.n)), rng.standard_normal((count, self.n))

    def describe(self) -> str:
        """A short human-readable description."""
        lines = [f"robot: {self.name}", f"joints ({self.n}): {', '.join(self.joint_names)}"]
        lines.append("link masses (kg): " + ", ".join(f"{m:.6g}" for m in self.link_masses))
        lines.append(f"total mass (kg): {float(np.sum(self.link_masses)):.6g}")
        lines.append("gravity (m/s^2): " + ", ".join(f"{g:.6g}" for g in self.gravity))
        if self.has_friction:
            lines.append(f"viscous friction: {self.viscous}, Coulomb friction: {self.coulomb}")
        return "\n".join([*lines, *self._limit_lines()])

    def _limit_lines(self) -> list[str]:
        """The URDF's limits per joint, in the config's units (deg, deg/s and N m for a revolute
        joint, m, m/s and N for a prismatic one); ``-`` where the URDF gives none (0 or unbounded)."""

        def shown(x: float, scale: float, zero_is_none: bool = True) -> str:
            x = float(x)
            none = not np.isfinite(x) or abs(x) > 1e10 or (zero_is_none and x == 0.0)
            return "-" if none else f"{x * scale:.4g}"

        lower, upper = self.position_limits
        rows = [("joint", "position", "velocity", "effort")]
        for j, (name, revolute) in enumerate(zip(self.joint_names, self.revolute, strict=True)):
            scale, units = (180.0 / np.pi, ("deg", "deg/s", "N m")) if revolute else (1.0, ("m", "m/s", "N"))
            low, high = shown(lower[j], scale, False), shown(upper[j], scale, False)
            position = "-" if low == high == "-" else f"{low} .. {high} {units[0]}"
            velocity, effort = shown(self.velocity_limit[j], scale), shown(self.effort_limit[j], 1.0)
            rows.append(
                (
                    name,
                    position,
                    velocity if velocity == "-" else f"{velocity} {units[1]}",
                    effort if effort == "-" else f"{effort} {units[2]}",
                )
            )
        widths = [max(len(row[k]) for row in rows) for k in range(3)]
        lines = ["joint limits (URDF):"]
        lines += [
            "  " + "  ".join(f"{cell:<{w}}" for cell, w in zip(row[:3], widths, strict=True)) + "  " + row[3]
            for row in rows
        ]
        return lines


def _check_arm(model: pin.Model, name: str) -> None:
    if model.nv == 0:
        raise ModelError(
            f"{name} has no moving joint; tarek controls arms with at least one revolute or prismatic joint"
        )
    bad = [
        f"{model.names[j]} ({model.joints[j].shortname()}, nq={model.joints[j].nq}, nv={model.joints[j].nv})"
        for j in range(1, model.njoints)
        if model.joints[j].nq != 1 or model.joints[j].nv != 1
    ]
    if bad or model.nq != model.nv:
        raise ModelError(
            f"{name} has joints tarek cannot use (each joint must be 1-DoF revolute or prismatic with nq = nv = 1): "
            f"{', '.join(bad)}. Lock floating, planar or spherical joints; a URDF's continuous joints load as revolute "
            "joints without position limits through RobotModel.load (tarek.dynamics.urdf.read_urdf), not from "
            "Pinocchio's own model of them (nq = 2, nv = 1)."
        )
