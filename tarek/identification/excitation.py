"""Exciting trajectories: finite Fourier series per joint with an optimized condition number.

Following Swevers et al. (1997), joint j moves as

    q_j(t) = q0_j + sum_{k=1..N} a_jk sin(k w t) + b_jk cos(k w t),   w = 2 pi f,

periodic with period 1/f, so that measurements can be averaged over periods and the
spectrum is known. With ``start_at_rest`` (default) the first harmonic is fixed by the
others, ``a_j1 = -sum_{k>=2} k a_jk`` and ``b_j1 = -sum_{k>=2} k^2 b_jk``, so that
v_j(0) = 0 and a_j(0) = 0: the arm starts (and, every period, passes) at rest with zero
acceleration, and a simulation or real run can begin from standstill without a jump. The
free coefficients per joint are then q0_j, a_j2..a_jN, b_j2..b_jN (2N - 1 values).

q, v and a are linear in the coefficients, so the joint limits

    lower_j <= q_j(t) <= upper_j,   |v_j(t)| <= velocity_j,   |a_j(t)| <= acceleration_j

sampled on a time grid (12 points per period of the highest harmonic) are linear
inequalities. The coefficients minimize log cond(W_b), the condition number of the base
regressor stacked over ``samples`` instants of one period (with friction columns when
friction is identified), by SLSQP (scipy) from a random feasible start; afterwards the
limits are checked on a grid ten times finer and the motion scaled about q0 if needed.
Units: rad, rad/s, rad/s^2, Hz.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from tarek.blocks.trajectories import Fourier, FourierSpec, JointTrajectory
from tarek.dynamics.base_parameters import BaseParameters
from tarek.dynamics.model import RobotModel
from tarek.dynamics.regressor import JointTerms, condition_number, stacked_regressor, trajectory_condition_number
from tarek.errors import DataError

__all__ = [
    "ExcitationLimits",
    "FourierExcitation",
    "ExcitationResult",
    "limits_from_model",
    "condition_number",
    "trajectory_condition_number",
    "random_excitation",
    "optimize_excitation",
    "CONSTRAINT_POINTS",
]

#: Instants per period of the highest harmonic at which the optimizer enforces the limits
#: (between them a sinusoid can exceed a sampled bound by at most 1 - cos(pi / 12) = 3.4 %
#: of that harmonic's amplitude; the final check on a 400-point grid scales that away).
CONSTRAINT_POINTS = 12


@dataclass(frozen=True)
class ExcitationLimits:
    """Per-joint limits of the motion (n,): positions (rad), speed and acceleration magnitudes."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self):
        for name in ("lower", "upper", "velocity", "acceleration"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        if not (self.lower < self.upper).all():
            raise DataError(
                f"excitation limits: every lower position limit must be below the upper one "
                f"(lower {np.rad2deg(self.lower).round(3).tolist()} deg, upper "
                f"{np.rad2deg(self.upper).round(3).tolist()} deg)"
            )
        if not ((self.velocity > 0).all() and (self.acceleration > 0).all()) or not (
            np.isfinite(self.velocity).all() and np.isfinite(self.acceleration).all()
        ):
            raise DataError(
                "excitation limits: velocity and acceleration limits must be finite and > 0 "
                f"(velocity {self.velocity.tolist()} rad/s, acceleration {self.acceleration.tolist()} rad/s^2)"
            )

    def as_dict(self) -> dict:
        deg = np.rad2deg
        return {
            "lower_deg": deg(self.lower).tolist(),
            "upper_deg": deg(self.upper).tolist(),
            "velocity_deg_s": deg(self.velocity).tolist(),
            "acceleration_deg_s2": deg(self.acceleration).tolist(),
        }


def limits_from_model(
    robot: RobotModel, acceleration, lower=None, upper=None, velocity=None, margin: float = 0.0
) -> ExcitationLimits:
    """Limits from the URDF (``RobotModel.position_limits``, ``velocity_limit``) unless given.

    Unbounded or unset URDF position limits (|limit| > 1e10) become +-pi; ``margin`` (rad) is
    kept from both position limits. The URDF has no acceleration limit: ``acceleration`` is
    required (rad/s^2, one value or one per joint)."""
    n = robot.n
    urdf_lower, urdf_upper = robot.position_limits
    urdf_lower = np.where(np.isfinite(urdf_lower) & (urdf_lower > -1e10), urdf_lower, -np.pi)
    urdf_upper = np.where(np.isfinite(urdf_upper) & (urdf_upper < 1e10), urdf_upper, np.pi)
    lo = urdf_lower if lower is None else np.broadcast_to(np.asarray(lower, float), (n,))
    hi = urdf_upper if upper is None else np.broadcast_to(np.asarray(upper, float), (n,))
    vel = robot.velocity_limit if velocity is None else np.broadcast_to(np.asarray(velocity, float), (n,))
    if velocity is None and not ((vel > 0) & np.isfinite(vel)).all():
        raise DataError(
            f"{robot.name}: the URDF gives no usable velocity limit ({vel.tolist()} rad/s); "
            "set excitation.limits.velocity_deg_s in the config"
        )
    acc = np.broadcast_to(np.asarray(acceleration, float), (n,))
    return ExcitationLimits(lo + margin, hi - margin, vel.copy(), acc.copy())


@dataclass(frozen=True)
class FourierExcitation:
    """One finite Fourier series per joint: ``sin``, ``cos`` (n x N) rad, ``offset`` (n,) rad."""

    frequency: float
    sin: np.ndarray
    cos: np.ndarray
    offset: np.ndarray

    @property
    def n(self) -> int:
        return self.sin.shape[0]

    @property
    def harmonics(self) -> int:
        return self.sin.shape[1]

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def trajectory(self) -> JointTrajectory:
        """The :class:`~tarek.blocks.trajectories.JointTrajectory` of
        :class:`~tarek.blocks.trajectories.Fourier` profiles."""
        return JointTrajectory(
            [
                Fourier(
                    self.frequency,
                    tuple(map(float, self.sin[j])),
                    tuple(map(float, self.cos[j])),
                    float(self.offset[j]),
                )
                for j in range(self.n)
            ]
        )

    def profile_specs(self) -> list[FourierSpec]:
        """The motion as ``trajectory:`` entries of an experiment config (degrees)."""
        deg = np.rad2deg
        return [
            FourierSpec(
                type="fourier",
                frequency_hz=float(self.frequency),
                sin_deg=deg(self.sin[j]).tolist(),
                cos_deg=deg(self.cos[j]).tolist(),
                offset_deg=[float(deg(self.offset[j]))],
            )
            for j in range(self.n)
        ]

    def peaks(self, points: int = 4000) -> dict:
        """Extremes over one period: min/max q (rad), max |v| (rad/s), max |a| (rad/s^2)."""
        q, v, a = self.trajectory()(np.linspace(0.0, self.period, points, endpoint=False))
        return {
            "q_min": q.min(axis=0),
            "q_max": q.max(axis=0),
            "v_max": np.abs(v).max(axis=0),
            "a_max": np.abs(a).max(axis=0),
        }


@dataclass
class ExcitationResult:
    """An optimized excitation and how it was found."""

    excitation: FourierExcitation
    condition_number: float
    initial_condition_number: float
    iterations: int
    evaluations: int
    wall_time_s: float
    message: str
    history: list[float] = field(default_factory=list)


class _Parametrization:
    """Maps the free vector x (n blocks of d values) to Fourier coefficients and sampled q, v, a."""

    def __init__(self, n: int, harmonics: int, frequency: float, start_at_rest: bool):
        if harmonics < (2 if start_at_rest else 1):
            raise DataError(
                f"excitation needs at least {2 if start_at_rest else 1} harmonics"
                f"{' to start at rest' if start_at_rest else ''}, got {harmonics}"
            )
        self.n, self.N, self.f, self.rest = n, harmonics, frequency, start_at_rest
        N = harmonics
        k = np.arange(1, N + 1)
        # E maps the free block x_j to c_j = [offset, a_1..a_N, b_1..b_N]
        if start_at_rest:
            d = 2 * N - 1
            E = np.zeros((2 * N + 1, d))
            E[0, 0] = 1.0
            for i, kk in enumerate(k[1:]):
                E[1 + kk - 1, 1 + i] = 1.0  # a_k, k >= 2
                E[1, 1 + i] = -kk  # a_1 = -sum k a_k
                E[1 + N + kk - 1, N + i] = 1.0  # b_k
                E[1 + N, N + i] = -(kk**2)  # b_1 = -sum k^2 b_k
        else:
            d = 2 * N + 1
            E = np.eye(d)
        self.d, self.E = d, E

    def bases(self, t: np.ndarray):
        """Matrices (len(t) x d) giving q, v, a of one joint from its free block."""
        w = 2 * np.pi * self.f
        kw = w * np.arange(1, self.N + 1)
        s, c = np.sin(np.outer(t, kw)), np.cos(np.outer(t, kw))
        one, zero = np.ones((len(t), 1)), np.zeros((len(t), 1))
        Bq = np.hstack([one, s, c])
        Bv = np.hstack([zero, c * kw, -s * kw])
        Ba = np.hstack([zero, -s * kw**2, -c * kw**2])
        return Bq @ self.E, Bv @ self.E, Ba @ self.E

    def excitation(self, x: np.ndarray) -> FourierExcitation:
        c = x.reshape(self.n, self.d) @ self.E.T
        return FourierExcitation(self.f, c[:, 1 : 1 + self.N].copy(), c[:, 1 + self.N :].copy(), c[:, 0].copy())

    def free(self, excitation: FourierExcitation) -> np.ndarray:
        c = np.hstack([excitation.offset[:, None], excitation.sin, excitation.cos])
        return np.linalg.lstsq(self.E, c.T, rcond=None)[0].T.reshape(-1)


def _constraints(par: _Parametrization, limits: ExcitationLimits, points: int):
    """A x <= b for the limits sampled at ``points`` instants of one period."""
    t = np.linspace(0.0, 1.0 / par.f, points, endpoint=False)
    Gq, Gv, Ga = par.bases(t)
    n, d = par.n, par.d
    blocks, bounds = [], []
    for j in range(n):
        rows = np.vstack([Gq, -Gq, Gv, -Gv, Ga, -Ga])
        A = np.zeros((rows.shape[0], n * d))
        A[:, j * d : (j + 1) * d] = rows
        blocks.append(A)
        bounds.append(
            np.concatenate(
                [
                    np.full(points, limits.upper[j]),
                    np.full(points, -limits.lower[j]),
                    np.full(2 * points, limits.velocity[j]),
                    np.full(2 * points, limits.acceleration[j]),
                ]
            )
        )
    return np.vstack(blocks), np.concatenate(bounds)


def _center(limits: ExcitationLimits, center) -> np.ndarray:
    middle = 0.5 * (limits.lower + limits.upper)
    c = middle if center is None else np.broadcast_to(np.asarray(center, float), middle.shape).copy()
    if np.any(c <= limits.lower) or np.any(c >= limits.upper):
        raise DataError(
            f"excitation center {np.rad2deg(c).round(3).tolist()} deg must lie strictly inside the position limits"
        )
    return c


def _feasible_scale(A, b, x_center, direction) -> float:
    slack = b - A @ x_center
    growth = A @ direction
    positive = growth > 1e-15
    return float(np.min(slack[positive] / growth[positive])) if positive.any() else 1.0


def random_excitation(
    n: int,
    limits: ExcitationLimits,
    harmonics: int,
    frequency: float,
    seed: int = 0,
    center=None,
    fill: float = 0.8,
    start_at_rest: bool = True,
) -> FourierExcitation:
    """A random Fourier excitation about ``center`` (default: the middle of the position
    limits), scaled to use ``fill`` of the most restrictive limit (e.g. for validation)."""
    par = _Parametrization(n, harmonics, frequency, start_at_rest)
    A, b = _constraints(par, limits, CONSTRAINT_POINTS * harmonics)
    return par.excitation(_random_start(par, A, b, _center(limits, center), np.random.default_rng(seed), fill))


def _random_start(par, A, b, center, rng, fill):
    x_c = np.zeros((par.n, par.d))
    x_c[:, 0] = center
    x_c = x_c.reshape(-1)
    k = np.arange(1, par.N + 1)
    # free amplitudes ~ N(0, 1/k^2) (smoother motions are more likely to stay feasible)
    scale = (
        np.concatenate([[0.0], 1.0 / k[1:] ** 2, 1.0 / k[1:] ** 2])
        if par.rest
        else np.concatenate([[0.0], 1.0 / k**2, 1.0 / k**2])
    )
    z = (rng.standard_normal((par.n, par.d)) * scale).reshape(-1)
    if not np.any(z):
        return x_c
    return x_c + fill * _feasible_scale(A, b, x_c, z) * z


def optimize_excitation(
    robot: RobotModel,
    base: BaseParameters,
    limits: ExcitationLimits,
    harmonics: int = 5,
    frequency: float = 0.1,
    samples: int = 100,
    center=None,
    friction: bool | JointTerms = False,
    seed: int = 0,
    max_iterations: int = 100,
    restarts: int = 1,
    start_at_rest: bool = True,
) -> ExcitationResult:
    """Fourier coefficients minimizing cond(W_b) within ``limits`` (see the module docstring).

    ``samples`` instants of one period form the stacked regressor; ``restarts`` random
    feasible starts (seeds ``seed``, ``seed + 1``, ...) are optimized and the best kept.
    """
    start_time = time.perf_counter()
    n = robot.n
    par = _Parametrization(n, harmonics, frequency, start_at_rest)
    A, b = _constraints(par, limits, CONSTRAINT_POINTS * harmonics)
    c0 = _center(limits, center)
    t = np.linspace(0.0, 1.0 / frequency, samples, endpoint=False)
    Bq, Bv, Ba = par.bases(t)
    evaluations = [0]

    def objective(x):
        evaluations[0] += 1
        X = x.reshape(n, par.d).T
        W = stacked_regressor(robot, base, Bq @ X, Bv @ X, Ba @ X, friction)
        eig = np.linalg.eigvalsh(W.T @ W)
        if eig[0] <= eig[-1] * 1e-30:
            return 35.0  # log of a condition number ~1e15: rank-deficient
        return 0.5 * float(np.log(eig[-1] / eig[0]))

    constraint = {"type": "ineq", "fun": lambda x: b - A @ x, "jac": lambda x: -A}
    best: tuple | None = None
    for r in range(max(1, restarts)):
        x0 = _random_start(par, A, b, c0, np.random.default_rng(seed + r), 0.8)
        f0 = objective(x0)
        history: list[float] = []
        result = minimize(
            objective,
            x0,
            method="SLSQP",
            constraints=[constraint],
            options={"maxiter": max_iterations, "ftol": 1e-6},
            callback=lambda xk, history=history: history.append(float(np.exp(objective(xk)))),
        )
        x = result.x  # may end marginally outside: _enforce_limits scales it back
        candidate = (objective(x), x, f0, result, history)
        if best is None or candidate[0] < best[0]:
            best = candidate
    assert best is not None  # at least one restart
    _, x, f0, result, history = best
    excitation = _enforce_limits(par.excitation(x), limits)
    X = par.free(excitation).reshape(n, par.d).T
    cond = condition_number(robot, base, Bq @ X, Bv @ X, Ba @ X, friction)
    return ExcitationResult(
        excitation,
        cond,
        float(np.exp(f0)),
        int(result.nit),
        evaluations[0],
        time.perf_counter() - start_time,
        str(result.message),
        history,
    )


def _enforce_limits(
    excitation: FourierExcitation, limits: ExcitationLimits, points: int | None = None
) -> FourierExcitation:
    """Scale each joint's harmonic part (about its offset) so that the limits hold on a fine
    grid (400 points per period of the highest harmonic); offsets are clipped inside."""
    points = points or 400 * excitation.harmonics
    offset = np.clip(excitation.offset, limits.lower + 1e-9, limits.upper - 1e-9)
    base = FourierExcitation(excitation.frequency, excitation.sin, excitation.cos, np.zeros_like(offset))
    q, v, a = base.trajectory()(np.linspace(0.0, excitation.period, points, endpoint=False))
    scale = np.ones(excitation.n)
    with np.errstate(divide="ignore", invalid="ignore"):
        for ratio in (
            (limits.upper - offset) / q.max(axis=0),
            (limits.lower - offset) / q.min(axis=0),
            limits.velocity / np.abs(v).max(axis=0),
            limits.acceleration / np.abs(a).max(axis=0),
        ):
            ratio = np.where(np.isfinite(ratio) & (ratio > 0), ratio, np.inf)
            scale = np.minimum(scale, ratio)
    return FourierExcitation(
        excitation.frequency, excitation.sin * scale[:, None], excitation.cos * scale[:, None], offset
    )
