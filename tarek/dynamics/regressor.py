"""The stacked base regressor of an arm and how well a motion excites it.

For samples k = 1..N of (q, v, a) the rigid-body torques are linear in the base parameters,
``tau_k = Y_b(q_k, v_k, a_k) theta_b`` (:mod:`tarek.dynamics.base_parameters`). Stacked, they
give ``W`` of shape (N n, p) (row ``k n + j`` is joint j at sample k), optionally followed by the
per-joint terms of :class:`JointTerms`, one column per joint and kind, kind by kind: friction
``viscous_j`` (v_j, N m s/rad) and ``coulomb_j`` (sign v_j, or the smooth tanh(v_j / v_c),
N m), a Stribeck excess ``stribeck_j`` (exp(-(v_j / v_s)^2) sign v_j, N m), a constant torque
``offset_j`` (1, N m) and the rotor inertia ``armature_j`` (a_j, kg m^2).

The condition number cond(W) (largest over smallest singular value) says how well a motion
excites the parameters: identification (:mod:`tarek.identification`) fits them from it, the
exciting trajectories minimize it, and a run's summary reports it for the filter's trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tarek.dynamics.base_parameters import BaseParameters
from tarek.dynamics.model import RobotModel
from tarek.errors import DataError

__all__ = ["JointTerms", "friction_names", "stacked_regressor", "condition_number", "trajectory_condition_number"]


@dataclass(frozen=True)
class JointTerms:
    """The per-joint terms identified besides the base parameters (see the module docstring):
    ``friction`` (viscous and Coulomb), the Coulomb law (``sign``, or ``tanh`` with velocity
    scale ``coulomb_speed`` rad/s), a ``stribeck`` excess (velocity scale ``stribeck_speed``),
    torque ``offsets`` and ``armature``."""

    friction: bool = False
    coulomb: str = "sign"
    coulomb_speed: float = 0.01
    stribeck: bool = False
    stribeck_speed: float = 0.05
    offsets: bool = False
    armature: bool = False

    @classmethod
    def of(cls, terms: bool | JointTerms) -> JointTerms:
        """``terms``, or the viscous and Coulomb friction a bool asks for."""
        return terms if isinstance(terms, JointTerms) else cls(friction=bool(terms))

    @property
    def kinds(self) -> list[str]:
        """The kinds, in column order."""
        out = ["viscous", "coulomb"] if self.friction else []
        return (
            out
            + ["stribeck"] * (self.friction and self.stribeck)
            + ["offset"] * self.offsets
            + ["armature"] * self.armature
        )

    def names(self, n: int) -> list[str]:
        """``<kind>_<joint>`` (1-based), kind by kind."""
        return [f"{kind}_{j}" for kind in self.kinds for j in range(1, n + 1)]

    def nonnegative(self, n: int) -> np.ndarray:
        """Which terms a physical arm has >= 0 (all but the offsets)."""
        return np.repeat(np.array([kind != "offset" for kind in self.kinds], dtype=bool), n)

    def columns(self, v: np.ndarray, a: np.ndarray) -> list[np.ndarray]:
        """One (N x n) block per kind: the torque of a unit coefficient."""
        blocks = {
            "viscous": lambda: v,
            "coulomb": lambda: np.sign(v) if self.coulomb == "sign" else np.tanh(v / self.coulomb_speed),
            "stribeck": lambda: np.exp(-((v / self.stribeck_speed) ** 2)) * np.sign(v),
            "offset": lambda: np.ones_like(v),
            "armature": lambda: a,
        }
        return [blocks[kind]() for kind in self.kinds]


def friction_names(n: int) -> list[str]:
    """Names of the friction parameters: ``viscous_1..n`` then ``coulomb_1..n``."""
    return JointTerms(friction=True).names(n)


def stacked_regressor(
    robot: RobotModel, base: BaseParameters, q, v, a, friction: bool | JointTerms = False
) -> np.ndarray:
    """The stacked base regressor ``W`` (N n x p) of samples q, v, a (each N x n, SI units),
    with the joint terms' columns appended (``friction``: a :class:`JointTerms`, or True for
    viscous and Coulomb friction)."""
    terms = JointTerms.of(friction)
    q, v, a = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, a))
    N, n = q.shape
    if n != robot.n or v.shape != q.shape or a.shape != q.shape:
        raise DataError(
            f"q, v, a must each be (samples x {robot.n}) for {robot.name}, got {q.shape}, {v.shape}, {a.shape}"
        )
    p_b = base.count
    blocks = terms.columns(v, a)
    W = np.zeros((N * n, p_b + n * len(blocks)))
    model, data, columns = robot.model, robot.data, base.independent
    regressor = pin.computeJointTorqueRegressor
    for k in range(N):
        W[k * n : (k + 1) * n, :p_b] = regressor(model, data, q[k], v[k], a[k])[:, columns]
    rows = np.arange(N)[:, None] * n + np.arange(n)[None, :]
    for b, block in enumerate(blocks):
        W[rows, p_b + b * n + np.arange(n)] = block
    return W


def condition_number(robot: RobotModel, base: BaseParameters, q, v, a, friction: bool | JointTerms = False) -> float:
    """cond(W) of the stacked base regressor at samples q, v, a (N x n each): the ratio of
    its largest to its smallest singular value (inf when rank-deficient, and when the regressor
    is not finite numbers: a motion so large that the dynamics overflow identifies nothing)."""
    W = stacked_regressor(robot, base, q, v, a, friction)
    if not np.all(np.isfinite(W)):
        return float("inf")
    s = np.linalg.svd(W, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def trajectory_condition_number(
    robot: RobotModel,
    base: BaseParameters,
    trajectory,
    duration: float,
    samples: int = 200,
    friction: bool | JointTerms = False,
) -> float:
    """cond(W) of a trajectory (callable t -> q, v, a) sampled at ``samples`` instants of [0, duration)."""
    q, v, a = trajectory(np.linspace(0.0, duration, samples, endpoint=False))
    return condition_number(robot, base, q, v, a, friction)
