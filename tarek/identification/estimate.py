"""Least-squares estimation of the base parameters (and joint friction) from stacked data.

For samples k = 1..N of (q, v, a, tau) the rigid-body torques are linear in the base
parameters, ``tau_k = Y_b(q_k, v_k, a_k) theta_b`` (:mod:`tarek.dynamics.base_parameters`).
Stacking the samples gives the overdetermined system ``y = W theta`` with

* ``W`` of shape (N n, p): row ``k n + j`` is joint j at sample k (sample-major);
* ``y = tau.reshape(-1)`` (N m);
* optionally joint terms after the p_b base columns (:class:`~tarek.dynamics.regressor.JointTerms`), one column per
  joint and kind, kind by kind: friction ``viscous_j`` (v_j, N m s/rad) and ``coulomb_j``
  (sign v_j, or the smooth tanh(v_j / v_c), N m), a Stribeck excess ``stribeck_j``
  (exp(-(v_j / v_s)^2) sign v_j, N m: static minus Coulomb friction), a constant torque
  ``offset_j`` (1, N m) and the rotor inertia ``armature_j`` (a_j, kg m^2: I_a q'' per joint).

Ordinary least squares (OLS) solves ``min ||y - W theta||``; its covariance is
``sigma^2 (W^T W)^-1`` with ``sigma^2 = ||r||^2 / (N n - p)``. Weighted least squares
(WLS, Gautier's method) estimates one residual standard deviation per joint from the
OLS residuals, ``sigma_j^2 = ||r_j||^2 / (N - p / n)``, divides the rows of joint j by
``sigma_j`` and solves again; its covariance is ``s^2 (W~^T W~)^-1`` with ``s^2`` the
whitened residual variance (about 1). The relative standard deviation of parameter i is
``std_i / |theta_i|`` (a fraction, not a percentage; ``None`` for an estimate of exactly 0).

The covariance is exact for independent, zero-mean torque errors. Filtered data have
errors correlated over the filter window; :mod:`tarek.identification.data` decimates
them so that neighbouring rows are nearly independent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tarek.dynamics.base_parameters import BaseParameters, independent_columns
from tarek.dynamics.model import RobotModel
from tarek.dynamics.regressor import JointTerms, stacked_regressor
from tarek.errors import DataError
from tarek.identification.data import Samples

__all__ = [
    "Estimate",
    "least_squares",
    "identify",
    "predict",
    "check_excitation",
    "least_excited",
    "MAX_CONDITION_NUMBER",
]

#: Above this condition number of the column-normalized stacked regressor the data are
#: taken not to excite all base parameters (the estimate would be noise).
MAX_CONDITION_NUMBER = 1e8


@dataclass
class Estimate:
    """A least-squares estimate.

    Attributes
    ----------
    names: parameter names (base parameters, then friction if identified).
    values: the estimate (p,), SI units (kg, kg m, kg m^2, N m s/rad, N m).
    covariance: its covariance (p x p).
    std: standard deviations (p,).
    relative_std: ``std / |values|`` (p,), ``inf`` where a value is exactly 0.
    condition_number: of the stacked regressor used (unweighted, as is).
    residual_rms: RMS of the torque residual per joint on the fitting data (n,), N m.
    sigma_joint: the per-joint residual standard deviation the WLS weights came from (n,), N m.
    weighted: WLS (True) or OLS (False).
    rows: number of equations (N n).
    terms: the joint terms after the base parameters (:attr:`friction`: whether they include
    viscous and Coulomb friction).
    normalized_condition_number: of the column-normalized stacked regressor (no units;
    :func:`least_excited`), and least_excited_parameters: its least excited combination's.
    """

    names: list[str]
    values: np.ndarray
    covariance: np.ndarray
    std: np.ndarray
    relative_std: np.ndarray
    condition_number: float
    residual_rms: np.ndarray
    sigma_joint: np.ndarray
    weighted: bool
    rows: int
    terms: JointTerms = JointTerms()
    normalized_condition_number: float = float("nan")  # of the column-normalized stacked regressor
    least_excited_parameters: tuple[str, ...] = ()  # those of its least excited combination

    @property
    def count(self) -> int:
        return len(self.values)

    @property
    def friction(self) -> bool:
        return self.terms.friction


def least_excited(W: np.ndarray, names: list[str]) -> tuple[float, list[str]]:
    """The condition number of the column-normalized ``W`` (its columns scaled to unit length: no
    units) and the parameters of its least excited combination (the last right singular vector's
    largest components, at most 4); ``W`` has no zero column."""
    _, s, vt = np.linalg.svd(W / np.linalg.norm(W, axis=0), full_matrices=False)
    if not np.isfinite(s).all():
        raise DataError("the data give a non-finite regressor (check the samples for NaN or huge values)")
    direction = vt[-1]
    worst = [names[i] for i in np.argsort(-np.abs(direction))[:4] if abs(direction[i]) > 0.1]
    return (float(s[0] / s[-1]) if s[-1] > 0 else np.inf), worst


def check_excitation(W: np.ndarray, names: list[str], what: str = "the data") -> float:
    """Raise :class:`DataError` when ``W`` does not determine every parameter; return cond(W).

    The test is on the column-normalized ``W`` (units removed): a zero column or a
    condition number above :data:`MAX_CONDITION_NUMBER` means some combination of
    parameters leaves the torques unchanged along this motion; the message names the
    parameters of that combination.
    """
    norms = np.linalg.norm(W, axis=0)
    zero = [names[i] for i in np.flatnonzero(norms == 0)]
    if zero:
        raise DataError(
            f"{what} do not excite the parameters {', '.join(zero)} at all (their regressor columns are zero): "
            "the motion must move every joint, with varying speeds and accelerations"
        )
    if not np.isfinite(W).all():
        raise DataError(f"{what} give a non-finite regressor (check the samples for NaN or huge values)")
    normalized, worst = least_excited(W, names)
    if normalized > MAX_CONDITION_NUMBER:
        raise DataError(
            f"{what} do not excite all {len(names)} parameters: the column-normalized stacked regressor has "
            f"condition number {normalized:.3g} (> {MAX_CONDITION_NUMBER:.0e}); the least excited combination involves "
            f"{', '.join(worst)}. Use an exciting trajectory (excitation: in the identification config)"
        )
    s_raw = np.linalg.svd(W, compute_uv=False)
    return float(s_raw[0] / s_raw[-1])


def least_squares(
    W: np.ndarray,
    y: np.ndarray,
    joint_of_row: np.ndarray,
    names: list[str],
    weighted: bool = True,
    friction: bool | JointTerms = False,
    n_joints: int | None = None,
) -> Estimate:
    """OLS or WLS estimate of ``y = W theta``; ``joint_of_row`` (rows,) gives each row's joint
    (0-based), e.g. ``np.tile(np.arange(n), N)`` for complete sample-major stacking; ``friction``
    the joint terms among W's columns (a :class:`JointTerms`, or True for viscous and Coulomb
    friction); ``n_joints`` the number of joints (default: the largest index + 1)."""
    rows, p = W.shape
    joint_of_row = np.asarray(joint_of_row, dtype=int)
    if n_joints is None:
        n_joints = int(joint_of_row.max()) + 1 if rows else 1
    if rows <= p:
        raise DataError(f"too few samples: {rows} equations for {p} parameters; record a longer motion")
    condition = check_excitation(W, names)
    normalized, worst = least_excited(W, names)
    theta = np.linalg.lstsq(W, y, rcond=None)[0]
    r = y - W @ theta
    counts = np.bincount(joint_of_row, minlength=n_joints).astype(float)
    sums = np.bincount(joint_of_row, weights=r**2, minlength=n_joints)
    sigma_joint = np.sqrt(sums / np.maximum(counts * (1 - p / rows), 1.0))
    weights = np.ones(n_joints)
    if weighted:
        floor = max(1e-12 * sigma_joint.max(), 1e-300)
        weights = 1.0 / np.maximum(sigma_joint, floor)
    w_rows = weights[joint_of_row]
    Ww, yw = W * w_rows[:, None], y * w_rows
    if weighted:
        theta = np.linalg.lstsq(Ww, yw, rcond=None)[0]
    residual = yw - Ww @ theta
    s2 = residual @ residual / (rows - p)
    _, s, vt = np.linalg.svd(Ww, full_matrices=False)
    covariance = (vt.T / s**2) @ vt * s2
    std = np.sqrt(np.diag(covariance))
    with np.errstate(divide="ignore"):
        relative = std / np.abs(theta)
    r = y - W @ theta
    rms = np.sqrt(np.bincount(joint_of_row, weights=r**2, minlength=n_joints) / np.maximum(counts, 1))
    return Estimate(
        list(names),
        theta,
        covariance,
        std,
        relative,
        condition,
        rms,
        sigma_joint,
        weighted,
        rows,
        JointTerms.of(friction),
        normalized,
        tuple(worst),
    )


def identify(
    robot: RobotModel,
    base: BaseParameters,
    samples: Samples,
    friction: bool | JointTerms = False,
    weighted: bool = True,
    min_speed: float = 0.0,
    fitted: np.ndarray | None = None,
) -> Estimate:
    """Estimate the base parameters (and friction) of ``robot`` from processed ``samples``.

    With ``friction``, a joint's rows are left out where the Coulomb term ``sign(v)`` of the
    filtered velocity is not the Coulomb torque: within half a filter window of one of its
    velocity reversals (``samples.near_reversal``: the filter smooths the torque's jump), and where
    the joint is slower than ``min_speed`` (rad/s: it sticks or crawls, and the filtered velocity's
    sign is noise while friction holds the joint with less than its Coulomb torque).

    ``fitted`` (n bools): the joints whose torques are fitted (default all); the others still
    move the arm. Their terms are not observed, and a term that the base parameters absorb
    (:func:`absorbed_terms`) is not identifiable: both are reported as 0 with an infinite
    standard deviation (joints not fitted without residual)."""
    n, terms = robot.n, JointTerms.of(friction)
    W = stacked_regressor(robot, base, samples.q, samples.v, samples.a, terms)
    names = list(base.names) + terms.names(n)
    y = samples.tau.reshape(-1)
    joint = np.tile(np.arange(n), samples.count)
    keep = np.ones(len(y), dtype=bool)
    if terms.friction and terms.coulomb == "sign":  # a smooth law models the slow samples itself
        unclear = np.abs(samples.v) < min_speed
        if samples.near_reversal is not None:
            unclear |= samples.near_reversal
        keep = ~unclear.reshape(-1)
    fitted = np.ones(n, dtype=bool) if fitted is None else np.asarray(fitted, dtype=bool)
    keep &= fitted[joint]
    columns = np.ones(len(names), dtype=bool)
    columns[base.count :] = np.tile(fitted, len(terms.kinds)) & ~absorbed_terms(robot, base, terms, fitted)
    W, y, joint = W[keep][:, columns], y[keep], joint[keep]
    observed = [m for m, c in zip(names, columns, strict=True) if c]
    estimate = least_squares(W, y, joint, observed, weighted, terms, n_joints=n)
    if columns.all() and fitted.all():
        return estimate
    return _with_unobserved(estimate, columns, names, fitted)


def absorbed_terms(robot: RobotModel, base: BaseParameters, terms: JointTerms, fitted: np.ndarray) -> np.ndarray:
    """Which joint terms no motion can tell from the base parameters (their regressor column is
    a combination of the base columns and the terms before them for every state): e.g. the
    rotor inertia of a first joint whose axis is fixed in the base, which adds to its link's
    inertia about that axis. Tested on random states, as the base parameters are."""
    count = len(terms.kinds) * robot.n
    if count == 0:
        return np.zeros(0, dtype=bool)
    states = max(20, (5 * (base.count + count)) // robot.n)
    q, v, a = robot.random_states(states, 1)
    W = stacked_regressor(robot, base, q, v, a, terms)[np.tile(fitted, states)]
    kept = independent_columns(W, list(range(W.shape[1])))
    absorbed = np.ones(count, dtype=bool)
    absorbed[kept[kept >= base.count] - base.count] = False
    return absorbed


def _with_unobserved(estimate: Estimate, columns: np.ndarray, names: list[str], fitted: np.ndarray) -> Estimate:
    """``estimate`` in the full layout of ``names``: the parameters of ``~columns`` at 0 with an
    infinite standard deviation (a variance of 1e30 in the covariance), joints not fitted without
    residual (NaN)."""
    p = len(names)
    values, std = np.zeros(p), np.full(p, np.inf)
    values[columns], std[columns] = estimate.values, estimate.std
    covariance = np.diag(np.full(p, 1e30))
    covariance[np.ix_(columns, columns)] = estimate.covariance
    with np.errstate(divide="ignore"):
        relative = std / np.abs(values)
    n = len(fitted)
    rms, sigma = np.full(n, np.nan), np.full(n, np.nan)
    rms[fitted], sigma[fitted] = estimate.residual_rms[fitted], estimate.sigma_joint[fitted]
    return Estimate(
        list(names),
        values,
        covariance,
        std,
        relative,
        estimate.condition_number,
        rms,
        sigma,
        estimate.weighted,
        estimate.rows,
        estimate.terms,
        estimate.normalized_condition_number,
        estimate.least_excited_parameters,
    )


def predict(
    robot: RobotModel, base: BaseParameters, values: np.ndarray, q, v, a, friction: bool | JointTerms = False
) -> np.ndarray:
    """Torques (N x n, N m) the parameters ``values`` (base [+ joint terms]) predict at q, v, a."""
    W = stacked_regressor(robot, base, q, v, a, friction)
    return (W @ np.asarray(values, dtype=float)).reshape(-1, robot.n)
