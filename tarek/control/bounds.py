"""A priori bounds for the robust controllers, computed from the estimated model.

The controllers of chapters IV and VI need bounds on how far the true arm may be
from the controller's model. tarek computes them instead of taking typed numbers:

* the **uncertainty set**: every link mass may differ from the estimate by up to
  ``mass_error`` kg (Table 7.1's "Maximum error": 0.88 kg and 0.76 kg), plus a
  payload allowance on chosen links (added to the upper bound); the extremes are
  the vertices of that box (the dynamics are linear in the masses), each a
  :class:`~tarek.dynamics.model.RobotModel` (inertia scaled with mass);
* the **operating region**: the joint position range the trajectory visits, and
  velocities up to the trajectory's largest speed per joint (times ``1 + margin``),
  sampled on a grid (n <= 3 joints) or at random (more joints);
* the **tracking state** inside the boundary layer: starting on the trajectory,
  s = lambda e + e_dot stays in |s| <= n when the gains below hold on its border, so
  |e| <= n / lambda and |e_dot| <= |s| + lambda |e| <= 2 n there. This bounds the
  velocity error used in Q (eq. 4.51) and U (section 6.4).

The bounds are maxima over every sampled state and every vertex, evaluated in one batch: the
dynamics are linear in the inertias, so a vertex's M, Mdot and N are sums of each body's share
(:func:`body_terms`: the generated dynamics mapped over the states in one call) scaled by the
vertex's mass factors (:func:`vertex_scales`), summed with NumPy for all vertices at once
(M - M_hat = sum_b (s_b - 1) M_b, and N - N_hat likewise: the friction cancels).

:func:`smc_gains` gives P and Q of eqs. (4.49)-(4.52); :func:`smfc_gains` the
maximum fuzzy gains K_iFz|max of section 6.4, with the derivation redone (see its
docstring for where the dissertation's print is inconsistent). :func:`stored_gains` computes
either once per content (:mod:`tarek.store.memo`): the controllers design through it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import asdict, astuple, dataclass, field
from itertools import product
from typing import Any, cast

import numpy as np
import pinocchio as pin
from pydantic import model_validator

from tarek.blocks.trajectories import JointTrajectory
from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError
from tarek.spec import PerJoint, Strict, spec_field

__all__ = [
    "Uncertainty",
    "Region",
    "operating_region",
    "uncertainty_models",
    "smc_gains",
    "smc_required_rate",
    "smc_switching_gain",
    "smfc_gains",
    "smfc_switching_gain",
    "smfc_required_rate",
    "SMCGains",
    "SMFCGains",
    "BodyTerms",
    "body_terms",
    "vertex_scales",
    "mapped",
]


class BoundsSpec(Strict):
    """A priori bounds the robust controllers are designed for (section 4.2, 6.4, Table 7.1)."""

    mass_error_kg: dict[str, float] = spec_field(
        {}, "kg", "largest error of the estimated mass per link (keys: link or joint name, or 1-based index)"
    )
    mass_error_fraction: float = spec_field(0.0, "", "largest relative mass error of every link", ge=0, lt=1)
    payload_kg: dict[str, float] = spec_field({}, "kg", "payload allowance per link (added to the upper mass bound)")
    torque_bound_nm: PerJoint = spec_field(0.0, "N m", "bound on unmodelled torques (friction, disturbances)")
    velocity_margin: float = spec_field(
        0.1, "", "speeds and accelerations of the trajectory are grown by this fraction", ge=0
    )

    @model_validator(mode="after")
    def _nonnegative(self):
        for key in ("mass_error_kg", "payload_kg"):
            if any(v < 0 for v in getattr(self, key).values()):
                raise ValueError(f"{key} values must be >= 0")
        if any(t < 0 for t in self.torque_bound_nm):
            raise ValueError("torque_bound_nm must be >= 0")
        return self


@dataclass(frozen=True)
class Uncertainty:
    """Mass errors per link (kg), a fractional error for every link, payload allowances (kg),
    and a bound on unmodelled torques (N m per joint: friction, disturbance)."""

    mass_error: Mapping[str | int, float] = field(default_factory=dict)
    mass_error_fraction: float = 0.0
    payload: Mapping[str | int, float] = field(default_factory=dict)
    torque_bound: Sequence[float] | np.ndarray | float = 0.0


@dataclass(frozen=True)
class Region:
    """Where the bounds must hold: joint position box (rad) and speed bounds (rad/s, per joint),
    and the desired acceleration bound (rad/s^2, per joint)."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray

    def samples(self, points: int = 9, random: int = 1000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) samples: a full grid for n <= 3 joints, random states otherwise."""
        n = self.q_min.size
        if n <= 3:
            qs = [np.linspace(lo, hi, points) for lo, hi in zip(self.q_min, self.q_max, strict=True)]
            vs = [np.linspace(-vm, vm, 5) for vm in self.v_max]
            q = np.array(list(product(*qs)))
            v = np.array(list(product(*vs)))
            return np.repeat(q, len(v), axis=0), np.tile(v, (len(q), 1))
        rng = np.random.default_rng(seed)
        return rng.uniform(self.q_min, self.q_max, (random, n)), rng.uniform(-self.v_max, self.v_max, (random, n))


def operating_region(trajectory: JointTrajectory, duration: float, margin: float = 0.1, samples: int = 20001) -> Region:
    """The region the trajectory visits over [0, duration]; speeds and accelerations grown by ``margin``.
    For a :class:`JointTrajectory`, computed once per process for its content (its profiles' kinds
    and numbers, its offsets, which sin/cos it evaluates with) and the other arguments: every run of
    a sweep over the controller's model tracks the same trajectory, and sampling it costs 10-20 ms.
    Any other callable ``t -> (q, v, a)`` (a subclass included: its evaluation may differ) is
    sampled every time."""
    if type(trajectory) is not JointTrajectory:
        return _operating_region(trajectory, duration, margin, samples)
    key = (_trajectory_key(trajectory), float(duration), float(margin), int(samples))
    with _REGIONS_LOCK:
        region = _REGIONS.get(key)
        if region is not None:
            _REGIONS.move_to_end(key)
    if region is None:
        region = _operating_region(trajectory, duration, margin, samples)
        with _REGIONS_LOCK:
            _REGIONS[key] = region
            if len(_REGIONS) > _REGIONS_KEPT:
                _REGIONS.popitem(last=False)
    return Region(*(getattr(region, name).copy() for name in ("q_min", "q_max", "v_max", "a_max")))


#: the regions :func:`operating_region` computed, by the content of their arguments
_REGIONS: OrderedDict[tuple, Region] = OrderedDict()
_REGIONS_KEPT = 32
_REGIONS_LOCK = threading.Lock()


def _trajectory_key(trajectory: JointTrajectory) -> tuple:
    """What a trajectory's samples depend on: each joint's profile (its class and every field, as
    ``repr``: floats exactly), the offsets and its sin/cos (NumPy's or the generated code's)."""
    profiles = tuple(
        (type(p).__module__, type(p).__qualname__, repr(astuple(cast(Any, p)))) for p in trajectory.profiles
    )
    return profiles, trajectory.offsets.tobytes(), bool(trajectory.generated_trig)


def _operating_region(trajectory: JointTrajectory, duration: float, margin: float, samples: int) -> Region:
    t = np.linspace(0.0, duration, samples)
    with np.errstate(over="ignore", invalid="ignore"):
        q, v, a = trajectory(t)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
        raise ModelError("the trajectory's positions, speeds or accelerations are not finite numbers over the run")
    return Region(
        q.min(axis=0), q.max(axis=0), (1 + margin) * np.abs(v).max(axis=0), (1 + margin) * np.abs(a).max(axis=0)
    )


def uncertainty_models(estimate: RobotModel, uncertainty: Uncertainty) -> list[RobotModel]:
    """The vertices of the mass box around the estimate (each a model the true arm may be)."""
    n = estimate.n
    masses = estimate.link_masses
    low, high = masses.copy(), masses.copy()
    for key, error in uncertainty.mass_error.items():
        j = estimate.joint_id(key) - 1
        low[j] -= error
        high[j] += error
    low -= uncertainty.mass_error_fraction * masses
    high += uncertainty.mass_error_fraction * masses
    for key, extra in uncertainty.payload.items():
        high[estimate.joint_id(key) - 1] += extra
    if np.any((low <= 0) & (masses > 0)):
        bad = [estimate.joint_names[j] for j in np.flatnonzero((low <= 0) & (masses > 0))]
        raise ModelError(f"the mass error bound exceeds the estimated mass of the link moved by {', '.join(bad)}")
    varying = [j for j in range(n) if high[j] != low[j]]
    if len(varying) > 12:
        raise ModelError(f"{len(varying)} uncertain links give {2 ** len(varying)} vertices; at most 12 are supported")
    models = []
    for corner in product(*[(low[j], high[j]) for j in varying]):
        new: dict[str | int, float] = dict(zip([j + 1 for j in varying], corner, strict=True))
        models.append(estimate.with_link_masses(new) if new else estimate.copy())
    return models


def _torque_bound(uncertainty: Uncertainty, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(uncertainty.torque_bound, float), (n,)).copy()


#: values per block of the (samples, vertices, n, n) arrays of the vertex sums (80 MB of floats)
BLOCK_VALUES = 10_000_000


@dataclass(frozen=True)
class BodyTerms:
    """Each body's share of the estimate's dynamics at S sampled states (rigid body, no friction):
    ``M`` (S, nb, n, n), ``Mdot`` (S, nb, n, n) and ``h`` (S, nb, n), from the generated
    dynamics (:attr:`~tarek.codegen.dynamics.Dynamics.body_terms`) in one mapped call. A model
    whose body b has its inertia scaled by ``s_b`` (a vertex of the mass box) has
    ``M = sum_b s_b M_b``, and so on: the dynamics are linear in the inertias."""

    M: np.ndarray
    Mdot: np.ndarray
    h: np.ndarray


def body_terms(estimate: RobotModel, qs: np.ndarray, vs: np.ndarray) -> BodyTerms:
    """:class:`BodyTerms` of ``estimate`` at the states ``(qs[i], vs[i])`` (rad, rad/s; S x n)."""
    from tarek.codegen.dynamics import Dynamics

    dyn = Dynamics.of(estimate)
    count, n, bodies = len(qs), estimate.n, dyn.n_parameters // 10
    M, Mdot, h = mapped(dyn.body_terms, count, [qs, vs, estimate.standard_parameters()], repeated=[2])
    # each output's nonzeros: state by state, body by body, vec(value) (column-major): transpose
    return BodyTerms(
        M.reshape(count, bodies, n, n).swapaxes(-1, -2),
        Mdot.reshape(count, bodies, n, n).swapaxes(-1, -2),
        h.reshape(count, bodies, n),
    )


def mapped(function, count: int, inputs: Sequence[np.ndarray], repeated: Sequence[int] = ()) -> list[np.ndarray]:
    """``function`` (a CasADi Function of column-vector inputs) evaluated at ``count`` points in one
    call of its map: ``inputs[i]`` holds one row per point (count x size), or, for the indices in
    ``repeated``, one vector for all. Returns each output's nonzeros, point by point (column-major
    within a point), as flat arrays (through a FunctionBuffer: no conversion of CasADi matrices)."""
    many = _map(function, count, tuple(repeated))
    buffer, evaluate = many.buffer()
    arguments = [np.ascontiguousarray(x, dtype=float).ravel() for x in inputs]
    results = [np.empty(many.nnz_out(i)) for i in range(many.n_out())]
    for i, x in enumerate(arguments):
        buffer.set_arg(i, x.data)
    for i, x in enumerate(results):
        buffer.set_res(i, x.data)
    evaluate()
    if buffer.ret() != 0:
        raise ModelError(f"evaluating {function.name()} at {count} points failed")  # a bug, not an input
    return results


#: the maps :func:`mapped` made, by (id of the function, count, repeated): building one costs
#: milliseconds, and a Monte Carlo over the controller's model designs on the same states every run
_MAPS: OrderedDict[tuple, tuple] = OrderedDict()
_MAPS_KEPT = 16
_MAPS_LOCK = threading.Lock()


def _map(function, count: int, repeated: tuple[int, ...]):
    """``function``'s map over ``count`` points (made once, then reused)."""
    key = (id(function), count, repeated)
    with _MAPS_LOCK:  # a Dask worker may run tasks in threads
        entry = _MAPS.get(key)
        if entry is None or entry[0] is not function:
            many = function.map(f"{function.name()}_map", "serial", count, list(repeated), [])
            entry = _MAPS[key] = (function, many)  # the function kept: its id stays its own
            if len(_MAPS) > _MAPS_KEPT:
                _MAPS.popitem(last=False)
        _MAPS.move_to_end(key)
        return entry[1]


def vertex_scales(estimate: RobotModel, models: Sequence[RobotModel]) -> np.ndarray:
    """(V, nb): the factor each vertex model (:func:`uncertainty_models`) scales each body's
    inertia by, ``mass / estimated mass`` (1 for the bodies it leaves alone)."""
    masses = estimate.link_masses
    vertices = np.array([m.link_masses for m in models])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(vertices == masses, 1.0, vertices / masses)


def _blocks(count: int, per_state: int):
    """Slices of the sample axis whose vertex sums hold at most :data:`BLOCK_VALUES` numbers."""
    size = max(1, BLOCK_VALUES // max(1, per_state))
    return [slice(i, min(i + size, count)) for i in range(0, count, size)]


def _largest(shares: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """``max over states and vertices of |sum_b scales[v, b] shares[s, b]|``, per entry."""
    S, nb = shares.shape[:2]
    flat = shares.reshape(S, nb, -1)
    largest = np.zeros(flat.shape[2])
    for block in _blocks(S, len(scales) * flat.shape[2]):
        largest = np.maximum(largest, np.abs(scales @ flat[block]).max(axis=(0, 1)))
    return largest.reshape(shares.shape[2:])


@dataclass
class SMCGains:
    """Gains of the sliding mode controller (eqs. 4.49-4.52) and the bounds behind them."""

    P: np.ndarray
    Q: np.ndarray
    mdot_max: np.ndarray
    delta_m_max: np.ndarray
    delta_n_max: np.ndarray
    w_max: np.ndarray
    velocity_error_bound: np.ndarray
    samples: int

    def as_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(self).items()}


def smc_gains(estimate: RobotModel, uncertainty: Uncertainty, region: Region, lam, n_layer, k) -> SMCGains:
    """P and Q of Chen et al.'s sliding mode controller, eqs. (4.49)-(4.52):

        p_i = 1/2 sum_j Mdot_ij^max + k_i,
        q_i = sum_j (dM^max Lambda)_ij |e_dot_j|^max + W_i^max + dN_i^max,
        W_i^max = (dM^max |a_ref|^max)_i,

    with dM = M - M_hat, dN = N - N_hat (plus the unmodelled torque bound) and Mdot
    maximized over the uncertainty vertices and the operating region, and
    |e_dot_j|^max = 2 n_j (the boundary layer, see the module docstring).
    """
    n = estimate.n
    lam, n_layer, k = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (lam, n_layer, k))
    models = uncertainty_models(estimate, uncertainty)
    qs, vs = region.samples()
    with np.errstate(over="ignore", invalid="ignore"):  # what overflows is refused below, by name
        terms = body_terms(estimate, qs, vs)
        scales = vertex_scales(estimate, models)
        mdot_max = _largest(terms.Mdot, scales)
        dm_max = _largest(terms.M, scales - 1.0)  # M - M_hat = sum_b (s_b - 1) M_b
        dn_max = _largest(terms.h, scales - 1.0) + _torque_bound(uncertainty, n)  # friction cancels
        edot = 2.0 * n_layer
        w_max = dm_max @ region.a_max
        Q = smc_switching_gain(dm_max, w_max, dn_max, lam, n_layer)
        P = 0.5 * mdot_max.sum(axis=1) + k
        rate = (Q / n_layer + P) * _inverse_inertia(estimate, qs)
    _finite("SMC", {"P": P, "Q": Q, "required_rate_hz": rate}, {"lambda": lam, "n": n_layer, "k": k}, region)
    return SMCGains(P, Q, mdot_max, dm_max, dn_max, w_max, edot, len(qs) * len(models))


def smc_switching_gain(delta_m_max, w_max, delta_n_max, lam, n_layer) -> np.ndarray:
    """Q of eq. (4.51) from the bounds of :func:`smc_gains` (which do not depend on the surface):
    ``(dM^max Lambda) |e_dot|^max + W^max + dN^max`` with ``|e_dot|^max = 2 n``."""
    return (delta_m_max * lam) @ (2.0 * np.asarray(n_layer, float)) + w_max + delta_n_max


def _numbers(values) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.ravel(values)) + "]"


def _inverse_inertia(estimate: RobotModel, qs: np.ndarray) -> np.ndarray:
    """max over the sampled positions of the diagonal of M_hat(q)^-1, per joint."""
    from tarek.codegen.dynamics import Dynamics

    unique = np.unique(qs, axis=0)
    n = estimate.n
    (M,) = mapped(Dynamics.of(estimate).crba_pi, len(unique), [unique, estimate.standard_parameters()], repeated=[1])
    inverse = np.linalg.inv(M.reshape(len(unique), n, n).swapaxes(-1, -2))
    return np.diagonal(inverse, axis1=1, axis2=2).max(axis=0)


def _finite(law: str, gains: dict, given: dict, region: Region) -> None:
    """A ModelError unless the designed ``gains`` (and the rate they need) are finite numbers: a
    huge lambda, n, k, bound or trajectory overflows them, a tiny layer n divides by almost zero.
    Checked before the design is stored, naming the numbers it came from."""
    if all(np.all(np.isfinite(g)) for g in gains.values()):
        return
    computed = ", ".join(f"{name} = {_numbers(g)}" for name, g in gains.items())
    inputs = ", ".join(f"{name} = {_numbers(x)}" for name, x in given.items())
    raise ModelError(
        f"the {law} design gives numbers that are not finite ({computed}) for {inputs}, the bounds and the "
        f"trajectory's largest speeds {_numbers(region.v_max)} rad/s and accelerations "
        f"{_numbers(region.a_max)} rad/s^2: some of them are too large (or too small) for floating point"
    )


def smc_required_rate(estimate: RobotModel, region: Region, gains: SMCGains, n_layer) -> np.ndarray:
    """Rate (1/s) of the surface dynamics inside the boundary layer, per joint:
    ``(Q_i/n_i + P_i) max (M_hat^-1)_ii``. A sampled loop with period T needs
    ``rate T`` well below 2 (below 1: no overshoot of the zero-order-hold update), so the
    control rate in Hz should be at least this number."""
    qs, _ = region.samples()
    return (gains.Q / np.asarray(n_layer, float) + gains.P) * _inverse_inertia(estimate, qs)


def smfc_required_rate(gains: SMFCGains, n_layer) -> np.ndarray:
    """Rate (1/s) of the SMFC's surface dynamics inside the layer, at most
    ``beta_max G K / n`` per joint (s_i' ~ -(A_ii G_i K_i / n_i) s_i); read like
    :func:`smc_required_rate`."""
    return gains.beta_max * gains.G * gains.K / np.asarray(n_layer, float)


@dataclass
class SMFCGains:
    """Maximum fuzzy gains of section 6.4 and every intermediate value."""

    beta_min: np.ndarray
    beta_max: np.ndarray
    beta: np.ndarray
    G: np.ndarray
    F: np.ndarray
    U: np.ndarray
    M_off: np.ndarray
    eta: np.ndarray
    K: np.ndarray
    coupling_spectral_radius: float
    samples: int

    def as_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(self).items()}


def smfc_gains(estimate: RobotModel, uncertainty: Uncertainty, region: Region, lam, n_layer, eta) -> SMFCGains:
    """K_iFz|max for the SMFC in the compensated form of eq. (6.49).

    Derivation (redone). Control ``tau = M_hat tau~ + N_hat`` with
    ``tau~_i = G_i (tau_i - K_i sigma_i)``, ``tau_i = a_ref_i - lambda_i e_dot_i`` and
    ``sigma_i`` in [-1, 1] with the sign of ``s_i`` and ``|sigma_i| = 1`` on the border of the
    boundary layer. With ``A = M^-1 M_hat`` and ``df = M^-1 (N - N_hat)`` the plant gives
    ``q'' = A tau~ - df``, hence

        s_i' = (A_ii G_i - 1) tau_i - A_ii G_i K_i sigma_i + sum_{j != i} A_ij G_j (tau_j - K_j sigma_j) - df_i.

    With ``beta_i^min <= A_ii <= beta_i^max`` (eq. 6.46), ``G_i = 1/sqrt(beta_min beta_max)``
    (6.47) and ``beta_i = sqrt(beta_max/beta_min)`` (6.48), ``A_ii G_i`` lies in
    ``[1/beta_i, beta_i]`` and ``|A_ii G_i - 1| <= beta_i - 1``. The sliding condition
    ``s_i s_i' <= -eta_i |s_i|`` on the layer's border then holds when

        K_i >= beta_i (F_i + (beta_i - 1) U_i + sum_{j != i} M_ij G_j (U_j + K_j) + eta_i),

    ``F_i >= |df_i|``, ``U_i >= |tau_i|``, ``M_ij >= |A_ij|``: a linear system
    ``K >= c + B K`` whose least solution is ``K = (I - B)^-1 c`` when the spectral radius
    of ``B`` (``B_ij = beta_i M_ij G_j``) is below one.

    The print (section 6.4, 7.1.3) has ``(1 - beta^-1) U`` where ``(beta - 1) U`` is the
    worst case, and ``G_j M_ij Q_j`` with ``Q_j`` a bound of the desired acceleration where
    the coupling carries the whole ``tau~_j`` (``U_j + K_j``); and its own numbers do not
    give its results: 1.406 (64 + 0.289 * 10 + 1.56 * 2 + 1) = 99.8, not 150.4, and
    1.406 (64 + 0.289 * 10 + 1.56 * 5 + 1) = 106.4, not 157.
    U_i here is ``|a_ref|^max + 2 lambda_i n_i`` (|e_dot| <= 2 n in the layer).
    """
    n = estimate.n
    lam, n_layer, eta = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (lam, n_layer, eta))
    models = uncertainty_models(estimate, uncertainty)
    qs, vs = region.samples()
    b_min, b_max = np.full(n, np.inf), np.zeros(n)
    off = np.zeros((n, n))
    F = np.zeros(n)
    D = _torque_bound(uncertainty, n)
    finite_models = True
    given = {"lambda": lam, "n": n_layer, "eta": eta}
    diagonal = np.arange(n)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # what overflows is refused below, by name
        terms = body_terms(estimate, qs, vs)
        scales = vertex_scales(estimate, models)
        for block in _blocks(len(qs), len(models) * n * n):
            shares = terms.M[block].reshape(-1, terms.M.shape[1], n * n)
            M = (scales @ shares).reshape(-1, len(models), n, n)  # (states, vertices, n, n)
            finite_models &= bool(np.isfinite(M).all())
            M_inv = np.linalg.inv(M)
            A = M_inv @ terms.M[block].sum(axis=1)[:, None]  # M^-1 M_hat
            d = np.diagonal(A, axis1=2, axis2=3)
            b_min, b_max = np.minimum(b_min, d.min(axis=(0, 1))), np.maximum(b_max, d.max(axis=(0, 1)))
            A_off = np.abs(A)
            A_off[..., diagonal, diagonal] = np.abs(d - d)
            off = np.maximum(off, A_off.max(axis=(0, 1)))
            df = M_inv @ ((scales - 1.0) @ terms.h[block])[..., None]  # M^-1 (N - N_hat): friction cancels
            F = np.maximum(F, (np.abs(df) + np.abs(M_inv) @ D[:, None])[..., 0].max(axis=(0, 1)))
        _finite("SMFC", {"beta_min": b_min, "beta_max": b_max, "F": F, "M_off": off}, given, region)
        if not finite_models:
            raise ModelError("the mass matrix of a vertex of the mass box is not finite numbers: a bound is too large")
        if np.any(b_min <= 0):
            raise ModelError("M^-1 M_hat has a non-positive diagonal entry: the uncertainty is too large for the SMFC")
        beta = np.sqrt(b_max / b_min)
        G = 1.0 / np.sqrt(b_min * b_max)
        U = region.a_max + 2.0 * lam * n_layer
        B, c = _smfc_system(beta, G, F, off, eta, U)
        _finite("SMFC", {"G": G, "U": U, "B": B, "c": c}, given, region)
        radius = float(np.abs(np.linalg.eigvals(B)).max()) if n > 1 else 0.0
        if radius >= 1.0:
            raise ModelError(
                f"the coupling between joints is too strong for the SMFC bound (spectral radius {radius:.3g} >= 1): "
                "reduce the uncertainty or the operating region"
            )
        K = np.linalg.solve(np.eye(n) - B, c)
        rate = b_max * G * K / n_layer
    _finite("SMFC", {"K_Fz_max": K, "required_rate_hz": rate}, given, region)
    return SMFCGains(b_min, b_max, beta, G, F, U, off, eta, K, radius, len(qs) * len(models))


def _smfc_system(beta, G, F, off, eta, U) -> tuple[np.ndarray, np.ndarray]:
    """``B`` and ``c`` of the least solution ``K = (I - B)^-1 c`` of :func:`smfc_gains`."""
    B = beta[:, None] * off * G[None, :]
    c = beta * (F + (beta - 1.0) * U + off @ (G * U) + eta)
    return B, c


def smfc_switching_gain(gains: SMFCGains, a_max, lam, n_layer) -> np.ndarray:
    """K_iFz|max of :func:`smfc_gains` for another slope ``lam`` and layer ``n_layer`` on the same
    bounds (beta, G, F, M_off and eta do not depend on the surface; U = a_max + 2 lambda n does)."""
    U = np.asarray(a_max, float) + 2.0 * np.asarray(lam, float) * np.asarray(n_layer, float)
    B, c = _smfc_system(gains.beta, gains.G, gains.F, gains.M_off, gains.eta, U)
    return np.linalg.solve(np.eye(len(c)) - B, c)


def stored_gains(design, estimate: RobotModel, uncertainty: Uncertainty, region: Region, lam, n_layer, third) -> Any:
    """``design(estimate, uncertainty, region, lam, n_layer, third)`` (:func:`smc_gains` with
    ``k``, :func:`smfc_gains` with ``eta``), computed once for its content and then read back bit
    for bit: the model (Pinocchio's serialization, friction), the bounds, the region, the numbers,
    this module's code and the versions of NumPy and Pinocchio it ran on."""
    from pathlib import Path

    from tarek.store.memo import memoized

    cls: type[SMCGains] | type[SMFCGains] = SMCGains if design is smc_gains else SMFCGains
    numbers = [np.asarray(x, float) for x in (lam, n_layer, third)]
    parts = [
        Path(__file__).read_bytes(),
        np.__version__,
        pin.__version__,
        estimate.model.saveToString(),
        estimate.viscous.tobytes(),
        estimate.coulomb.tobytes(),
        repr(sorted((str(k), float(v)) for k, v in uncertainty.mass_error.items())),
        repr(float(uncertainty.mass_error_fraction)),
        repr(sorted((str(k), float(v)) for k, v in uncertainty.payload.items())),
        _torque_bound(uncertainty, estimate.n).tobytes(),
        *(getattr(region, name).tobytes() for name in ("q_min", "q_max", "v_max", "a_max")),
        *(x.tobytes() + repr(x.shape).encode() for x in numbers),
    ]

    def decode(data: dict) -> Any:
        fields: dict[str, Any] = {k: np.array(v, dtype=float) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**fields)

    def what() -> str:
        samples = len(region.samples()[0]) * len(uncertainty_models(estimate, uncertainty))
        return f"designing the {'SMC' if design is smc_gains else 'SMFC'} gains over {samples} states and mass vertices"

    return memoized(
        design.__name__,
        parts,
        lambda: design(estimate, uncertainty, region, lam, n_layer, third),
        lambda gains: gains.as_dict(),
        decode,
        what,
    )
