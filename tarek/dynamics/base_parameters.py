"""Base (identifiable) inertial parameters from Pinocchio's joint torque regressor.

Gautier & Khalil's numerical method: stack the standard regressor ``Y(q, v, a)``
(n x 10 N) over random states into ``W``, find its independent columns (a
rank-revealing orthogonalization, i.e. the QR decomposition taken column by column
in a fixed, readable order), and express every dependent column as a linear combination of
the independent ones, ``W_d = W_b K``. Then for every state

    Y theta = Y_b theta_b,   theta_b = theta_independent + K theta_dependent = B theta,

where ``Y_b`` are the independent columns of ``Y`` (the base regressor) and ``B``
(n_b x 10 N) maps standard to base parameters. Each base parameter is named
after its independent standard parameter (e.g. ``Izz_1``); ``expressions`` spell
out the grouping (e.g. ``Izz_1 + 0.140625 m_2``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError

__all__ = ["BaseParameters", "base_parameters", "change_of_basis", "independent_columns"]


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable parameters of one robot model.

    Attributes
    ----------
    independent: indices (into the standard parameters) of the base columns, ascending.
    projection: ``B`` with ``theta_b = B @ theta_standard`` (n_b x 10 N).
    names: one name per base parameter.
    expressions: each base parameter as a combination of standard parameters.
    """

    independent: np.ndarray
    projection: np.ndarray
    names: list[str]
    expressions: list[str]

    @property
    def count(self) -> int:
        return len(self.independent)

    def from_standard(self, theta: np.ndarray) -> np.ndarray:
        """Base parameters of the standard parameters ``theta`` (10 N)."""
        return self.projection @ theta

    def regressor(self, robot: RobotModel, q, v, a) -> np.ndarray:
        """Base regressor Y_b (n x n_b): rigid-body torque = Y_b @ theta_b."""
        return robot.regressor(q, v, a)[:, self.independent]


def base_parameters(
    robot: RobotModel,
    samples: int | None = None,
    seed: int = 0,
    rtol: float = 1e-9,
    joints: Sequence[int] | None = None,
) -> BaseParameters:
    """Compute the base parameters of ``robot`` (see module docstring).

    ``samples`` random states (default: enough for 5 rows per standard parameter)
    are drawn by :meth:`RobotModel.random_states`; a column is independent when the
    part of it not explained by the columns kept before exceeds ``rtol`` of its norm.
    ``joints`` (0-based): only these joints' torques are observed (the others still move the
    arm): the parameters identifiable from those rows of the regressor.
    """
    n_std = 10 * robot.n
    samples = samples or max(20, (5 * n_std) // robot.n)
    W = _stacked_regressor(robot, samples, seed)
    if joints is not None:
        observed = np.zeros(robot.n, dtype=bool)
        observed[list(joints)] = True
        W = W[np.tile(observed, samples)]
    independent = independent_columns(W, _preferred_order(robot.n), rtol)
    if independent.size == 0:
        raise ModelError(f"{robot.name}: the regressor is zero; no inertial parameter affects the joint torques")
    rank = independent.size
    dependent = np.setdiff1d(np.arange(n_std), independent)
    K = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)[0]
    K[np.abs(K) < 1e-10 * max(1.0, np.abs(K).max(initial=0.0))] = 0.0
    projection = np.zeros((rank, n_std))
    projection[np.arange(rank), independent] = 1.0
    projection[:, dependent] = K
    std_names = robot.standard_parameter_names()
    names = [std_names[i] for i in independent]
    expressions = [_expression(row, std_names) for row in projection]
    return BaseParameters(independent, projection, names, expressions)


def change_of_basis(
    robot: RobotModel,
    base: BaseParameters,
    other_regressor: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    samples: int = 50,
    seed: int = 1,
) -> np.ndarray:
    """Matrix ``T`` with ``p = T @ theta_b`` for another parametrization ``p`` of the
    same dynamics, given its regressor ``Y_p(q, v, a)`` (``tau = Y_p p``).

    Raises :class:`ModelError` when ``Y_p`` does not span the same dynamics.
    """
    q, v, a = robot.random_states(samples, seed)
    Yb = np.vstack([base.regressor(robot, *s) for s in zip(q, v, a, strict=True)])
    Yp = np.vstack([np.asarray(other_regressor(*s), dtype=float) for s in zip(q, v, a, strict=True)])
    if Yp.shape[1] != base.count:
        raise ModelError(f"the other parametrization has {Yp.shape[1]} parameters, the base set {base.count}")
    T, *_ = np.linalg.lstsq(Yp, Yb, rcond=None)
    if np.linalg.norm(Yp @ T - Yb) > 1e-8 * max(1.0, float(np.linalg.norm(Yb))):
        raise ModelError("the other parametrization does not describe the same dynamics as the base parameters")
    return T


def _preferred_order(n_joints: int) -> list[int]:
    """Column order for the greedy choice: joint by joint from the base, inertias
    before first moments before the mass, so that (as in Khalil's grouping rules)
    a link's inertia absorbs the masses and moments of the links it carries."""
    per_body = [4, 5, 7, 6, 8, 9, 1, 2, 3, 0]  # Ixx Ixy Ixz Iyy Iyz Izz mcx mcy mcz m
    return [10 * j + k for j in range(n_joints) for k in per_body]


def independent_columns(W: np.ndarray, order: list[int], rtol: float = 1e-9) -> np.ndarray:
    """Columns of ``W``, taken greedily in ``order``, that add to the span of those
    already kept: the part of a column orthogonal to the kept ones must exceed
    ``rtol`` times the column's norm (modified Gram-Schmidt, re-orthogonalized)."""
    basis: list[np.ndarray] = []
    kept = []
    largest = np.linalg.norm(W, axis=0).max(initial=0.0)
    for index in order:
        column = W[:, index]
        norm = np.linalg.norm(column)
        if norm <= rtol * largest:  # zero, or only rounding noise (e.g. the Panda's mcz_2 at 1e-17)
            continue
        residual = column / norm
        for _ in range(2):
            for b in basis:
                residual = residual - (b @ residual) * b
        size = np.linalg.norm(residual)
        if size > rtol:
            basis.append(residual / size)
            kept.append(index)
    return np.array(sorted(kept), dtype=int)


def _stacked_regressor(robot: RobotModel, samples: int, seed: int) -> np.ndarray:
    q, v, a = robot.random_states(samples, seed)
    return np.vstack([robot.regressor(*s) for s in zip(q, v, a, strict=True)])


def _expression(row: np.ndarray, names: list[str]) -> str:
    terms = []
    for coefficient, name in zip(row, names, strict=True):
        if coefficient == 0:
            continue
        text = f"{coefficient:.6g}"
        terms.append(name if text == "1" else f"-{name}" if text == "-1" else f"{text} {name}")
    return " + ".join(terms).replace("+ -", "- ")
