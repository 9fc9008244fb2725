"""Gains that fit the arm: per-joint tuning rules from the model, the control rate and the
measurement noise (``tarek tune``, ``controller.gains: auto``).

**Bandwidth (PID computed torque, pd_gravity).** A joint's closed-loop bandwidth omega (rad/s) is
the smallest of

* the control rate's: the fastest closed-loop pole at most ``2 pi f_c / RATE_FACTOR`` (RATE_FACTOR
  = 20: the rule of thumb of sampled-data design, 20 samples per period of the bandwidth; the
  fastest pole is omega for zeta <= 1 and ``omega (zeta + sqrt(zeta^2 - 1))`` above). The
  zero-order hold delays the torque by T/2 on average, ``omega T / 2 = pi / 20`` = 9 deg of phase
  at the bandwidth; the sampled error dynamics are stable and their response to an initial error
  stays within 25 % of that error of the continuous design's (mostly the hold's delay;
  tests/test_tuning.py checks both with the sampled loop's matrix);
* the noise's: the torque the measurement noise makes through the gains (``M_jj (Kp sigma_q + Kd
  sigma_v)`` for the PID, whose gains are accelerations; ``Kp sigma_q + Kd sigma_v`` for
  pd_gravity), at most NOISE_TORQUE_SHARE (5 %) of the joint's URDF effort limit (a joint without a
  finite effort limit has no noise bound);
* ``--bandwidth-hz`` when given.

**PID computed torque** (error dynamics ``e''' + Kd e'' + Kp e' + Ki e = 0``, eq. 3.22): the poles
placed at ``(s + omega)(s^2 + 2 zeta omega s + omega^2)``, i.e. ``Kd = (2 zeta + 1) omega``,
``Kp = (2 zeta + 1) omega^2``, ``Ki = omega^3`` (stable for every zeta > 0: Ki < Kd Kp).

**pd_gravity**: ``Kp = M omega^2``, ``Kd = 2 zeta omega M`` with M the joint's largest diagonal
inertia ``max_q M_jj(q)`` over the operating region: where the arm is lighter the joint is faster
and more damped than designed, never slower or less damped. The fastest case sets the rate
bound: the lightest effective inertia ``m = 1 / max_q (M^-1)_jj`` (the other joints free), with
``r = M / m``, has poles of magnitude up to ``omega sqrt(r) g(zeta sqrt(r))``, ``g(z) = z + sqrt(z^2
- 1)`` for z >= 1 (else 1), and that is what must stay below the control rate's bound.

**SMC, SMFC.** Inside the boundary layer the surface obeys ``s' = -kappa s`` with kappa the
layer's rate (``required_rate_hz``, :func:`~tarek.control.bounds.smc_required_rate`,
:func:`~tarek.control.bounds.smfc_required_rate`), and on the surface ``e' = -lambda e``. Sampled
with a zero-order hold every T seconds, the error ``(e, e')`` of the ideal loop (exact model,
``e'' = -lambda e' - kappa s``) evolves by a 2 x 2 matrix whose characteristic polynomial is

    z^2 - (2 - a - b - a b / 2) z + (1 - a - b + a b / 2),   a = lambda T,  b = kappa T.

Its roots are always real (the discriminant is ``(a + b + ab/2)^2 - 4 a b >= 0``); both lie in
[0, 1) -- no sign change of s from one sample to the next, i.e. no chattering -- when

    kappa T <= (1 - lambda T) / (1 - lambda T / 2),

and the loop is unstable beyond ``(lambda + kappa) T = 2``. The rules keep ``kappa T <= KAPPA_T``
(0.5: half the bound the run's warning uses, kappa <= f_c, for the model's error) and ``lambda T
<= LAMBDA_T`` (0.1: the surface five times slower than the layer), which satisfies the
condition with room (0.5 <= 0.947). The layer also fits the noise: the measured surface ``s =
lambda (e + dq) + (e' + dv)`` carries noise of at most ``sigma_v + lambda sigma_q``, and ``n >=
NOISE_LAYERS (sigma_v + lambda sigma_q)`` (3: the noise alone leaves the layer in 0.3 % of the
samples). The SMC's attractiveness k adds ``k (M_hat^-1)_jj`` to kappa whatever the layer: it is
lowered (never raised) to at most half the target. Per joint the rules then pick, over a grid of
slopes up to LAMBDA_T / T, the lambda with the smallest error bound ``n / lambda`` where n is the
smallest layer that meets both the rate and the noise (a fixed point: the switching gains grow with lambda n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from tarek.control.bounds import (
    Region,
    SMCGains,
    SMFCGains,
    operating_region,
    smc_switching_gain,
    smfc_switching_gain,
)
from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError
from tarek.spec import Strict, spec_field

__all__ = [
    "RATE_FACTOR",
    "NOISE_TORQUE_SHARE",
    "KAPPA_T",
    "LAMBDA_T",
    "NOISE_LAYERS",
    "Tuning",
    "LayerRates",
    "inertia_bounds",
    "pid_gains",
    "pd_gravity_gains",
    "tune_pid",
    "tune_pd_gravity",
    "tune_sliding",
    "chatter_free",
    "propose",
    "rate_fixes",
    "AutoGainsSpec",
    "AUTO_MARGIN",
    "auto_sliding",
]

RATE_FACTOR = 20.0
NOISE_TORQUE_SHARE = 0.05
KAPPA_T = 0.5
LAMBDA_T = 0.1
NOISE_LAYERS = 3.0
#: the growth of the trajectory's speeds for the operating region of ``gains: auto``
AUTO_MARGIN = 0.1


@dataclass
class Tuning:
    """Proposed gains per joint: ``gains`` by their config key (SI: the PID's 1/s^2, 1/s, 1/s^3,
    pd_gravity's N m/rad and N m s/rad, lambda 1/s, n rad/s), what limited each joint's choice,
    and for the sliding laws the error bound n / lambda (rad) and the rate kappa each joint needs
    (1/s) with the proposed and with the current gains."""

    kind: str
    gains: dict[str, np.ndarray]
    limited_by: list[str]
    bandwidth_hz: np.ndarray | None = None
    error_bound: np.ndarray | None = None
    required_rate_hz: np.ndarray | None = None
    current_required_rate_hz: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)


def inertia_bounds(model: RobotModel, region: Region) -> tuple[np.ndarray, np.ndarray]:
    """``(max_q M_jj(q), 1 / max_q (M^-1)_jj(q))`` over the region's sampled positions (kg m^2):
    the heaviest a joint gets, and the lightest it gets with the other joints free."""
    qs = np.unique(region.samples()[0], axis=0)
    heaviest = np.zeros(model.n)
    inverse = np.zeros(model.n)
    for q in qs:
        M = model.mass_matrix(q)
        heaviest = np.maximum(heaviest, np.diag(M))
        inverse = np.maximum(inverse, np.diag(np.linalg.inv(M)))
    return heaviest, 1.0 / inverse


def pid_gains(omega, zeta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Kp, Kd, Ki) placing the poles of ``e''' + Kd e'' + Kp e' + Ki e`` at ``-omega`` and
    ``-zeta omega +- j omega sqrt(1 - zeta^2)``."""
    omega, zeta = np.asarray(omega, float), np.asarray(zeta, float)
    return (2 * zeta + 1) * omega**2, (2 * zeta + 1) * omega, omega**3


def pd_gravity_gains(omega, zeta, inertia) -> tuple[np.ndarray, np.ndarray]:
    """(Kp, Kd) of ``M e'' + Kd e' + Kp e = 0`` with natural frequency omega and damping zeta."""
    omega, zeta, inertia = (np.asarray(x, float) for x in (omega, zeta, inertia))
    return inertia * omega**2, 2 * zeta * omega * inertia


def _noise_bandwidth(a, b, budget) -> np.ndarray:
    """The largest omega with ``a omega^2 + b omega <= budget`` per joint (inf where nothing bounds it)."""
    out = np.full(np.shape(budget), np.inf)
    for j, (aj, bj, cj) in enumerate(zip(a, b, budget, strict=True)):
        if not np.isfinite(cj) or (aj <= 0 and bj <= 0):
            continue
        out[j] = cj / bj if aj <= 0 else (-bj + math.sqrt(bj * bj + 4 * aj * cj)) / (2 * aj)
    return out


def _effort(model: RobotModel) -> np.ndarray:
    """The URDF's effort limits (N m), inf where it gives none (0 or not finite)."""
    effort = np.asarray(model.model.effortLimit, float)[: model.n]
    return np.where(np.isfinite(effort) & (effort > 0), effort, np.inf)


def _bandwidth(rate_bound, noise_bound, given_hz, n) -> tuple[np.ndarray, list[str]]:
    given = np.full(n, np.inf) if given_hz is None else 2 * np.pi * np.broadcast_to(given_hz, (n,))
    candidates = np.vstack([rate_bound, noise_bound, given])
    names = ("control rate", "noise", "bandwidth given")
    pick = np.argmin(candidates, axis=0)
    return candidates.min(axis=0), [names[k] for k in pick]


def tune_pid(
    model: RobotModel,
    region: Region,
    rate_hz: float,
    sigma_q,
    sigma_v,
    bandwidth_hz=None,
    damping: float = 1.0,
) -> Tuning:
    """PID computed-torque gains per joint (see the module docstring); noise in rad and rad/s."""
    n = model.n
    heaviest, _ = inertia_bounds(model, region)
    sigma_q, sigma_v = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (sigma_q, sigma_v))
    rate_bound = np.full(n, 2 * np.pi * rate_hz / RATE_FACTOR / _fastest_pole_factor(1.0, damping))
    # tau_noise = M (Kp sigma_q + Kd sigma_v) = M (2 zeta + 1) (omega^2 sigma_q + omega sigma_v)
    scale = heaviest * (2 * damping + 1)
    noise_bound = _noise_bandwidth(scale * sigma_q, scale * sigma_v, NOISE_TORQUE_SHARE * _effort(model))
    omega, limited = _bandwidth(rate_bound, noise_bound, bandwidth_hz, n)
    kp, kd, ki = pid_gains(omega, damping)
    return Tuning("pid", {"kp": kp, "kd": kd, "ki": ki}, limited, bandwidth_hz=omega / (2 * np.pi))


def _fastest_pole_factor(ratio, zeta) -> np.ndarray:
    """``sqrt(r) g(zeta sqrt(r))``: the fastest pole of ``m e'' + Kd e' + Kp e`` over omega, for a
    joint whose inertia is ``M / r`` with the gains designed on M."""
    z = zeta * np.sqrt(ratio)
    return np.sqrt(ratio) * np.where(z >= 1, z + np.sqrt(np.maximum(z * z - 1, 0.0)), 1.0)


def tune_pd_gravity(
    model: RobotModel,
    region: Region,
    rate_hz: float,
    sigma_q,
    sigma_v,
    bandwidth_hz=None,
    damping: float = 1.0,
) -> Tuning:
    """pd_gravity gains per joint (see the module docstring); noise in rad and rad/s."""
    n = model.n
    heaviest, lightest = inertia_bounds(model, region)
    sigma_q, sigma_v = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (sigma_q, sigma_v))
    rate_bound = 2 * np.pi * rate_hz / RATE_FACTOR / _fastest_pole_factor(heaviest / lightest, damping)
    noise_bound = _noise_bandwidth(
        heaviest * sigma_q, heaviest * 2 * damping * sigma_v, NOISE_TORQUE_SHARE * _effort(model)
    )
    omega, limited = _bandwidth(rate_bound, noise_bound, bandwidth_hz, n)
    kp, kd = pd_gravity_gains(omega, damping, heaviest)
    tuning = Tuning("pd_gravity", {"kp": kp, "kd": kd}, limited, bandwidth_hz=omega / (2 * np.pi))
    tuning.notes.append(
        "designed on the largest diagonal inertia per joint over the region: "
        + ", ".join(f"{m:.4g}" for m in heaviest)
        + " kg m^2"
    )
    return tuning


@dataclass(frozen=True)
class LayerRates:
    """The rate kappa(lambda, n) (1/s per joint) of a sliding law's surface dynamics inside its
    layer, on the bounds its gains were designed with: for the SMC ``(Q/n + P) max (M_hat^-1)_jj``
    (``inverse_inertia``), for the SMFC ``beta_max G K / n`` (``a_max``: the region's largest
    desired accelerations)."""

    law: str
    bounds: SMCGains | SMFCGains
    inverse_inertia: np.ndarray | None = None
    a_max: np.ndarray | None = None

    def rate(self, lam, n_layer) -> np.ndarray:
        lam, n_layer = np.asarray(lam, float), np.asarray(n_layer, float)
        b = self.bounds
        if isinstance(b, SMCGains):
            assert self.inverse_inertia is not None
            Q = smc_switching_gain(b.delta_m_max, b.w_max, b.delta_n_max, lam, n_layer)
            return (Q / n_layer + b.P) * self.inverse_inertia
        assert self.a_max is not None
        return b.beta_max * b.G * smfc_switching_gain(b, self.a_max, lam, n_layer) / n_layer

    @classmethod
    def of(cls, controller) -> LayerRates:
        """The rates of a designed SMC or SMFC (its gains computed from bounds: ``describe()``'s
        ``bounds`` and ``required_rate_hz``)."""
        details = controller.describe()
        if "bounds" not in details:
            given = "P and Q" if controller.kind == "smc" else "K_Fz_max and G"
            raise ModelError(
                f"the {controller.kind.upper()}'s gains were given, not computed from bounds: the tuning rules "
                f"need the bounds (leave out {given})"
            )
        data: dict[str, Any] = {
            k: np.array(v, float) if isinstance(v, list) else v for k, v in details["bounds"].items()
        }
        lam, n_layer = controller.lam, controller.n_layer
        if controller.kind == "smc":
            gains = SMCGains(**data)
            required = np.asarray(details["required_rate_hz"], float)
            return cls("smc", gains, inverse_inertia=required / (gains.Q / n_layer + gains.P))
        smfc = SMFCGains(**data)
        return cls("smfc", smfc, a_max=smfc.U - 2.0 * lam * n_layer)


def _layer(rates: LayerRates, lam, floor, rate_hz, iterations: int = 5000) -> np.ndarray | None:
    """The smallest layers n >= floor with ``kappa(lam, n) T <= KAPPA_T`` on every joint, or None
    when there are none (the slope is too steep for the bounds). The gains the bounds give grow
    with lambda n, so this is the least fixed point of ``n = max(floor, needed(n))``, reached from
    below by iterating (monotone); ``needed`` is the layer that would bring kappa to the target at
    the gains of n (1e-6 above it, so that the fixed point is strictly inside the bound)."""
    target = KAPPA_T * rate_hz
    b = rates.bounds
    if isinstance(b, SMCGains):  # kappa = (Q/n + P) inv <= target  <=>  n >= Q inv / (target - P inv)
        assert rates.inverse_inertia is not None
        room = target - b.P * rates.inverse_inertia
        if np.any(room <= 0):
            return None

        def needed(n_layer):
            Q = smc_switching_gain(b.delta_m_max, b.w_max, b.delta_n_max, lam, n_layer)
            return Q * rates.inverse_inertia / room

    else:  # kappa n = beta_max G K(n)

        def needed(n_layer):
            return rates.rate(lam, n_layer) * n_layer / target

    n_layer = np.array(floor, float)
    for _ in range(iterations):
        if np.all(rates.rate(lam, n_layer) <= target):
            return n_layer
        n_layer = np.maximum(floor, (1 + 1e-6) * needed(n_layer))
        if not np.all(np.isfinite(n_layer)) or n_layer.max() > MAX_LAYER:
            return None
    return None


#: a layer wider than this (rad/s) is no design
MAX_LAYER = 1e4


def tune_sliding(
    rates: LayerRates,
    rate_hz: float,
    sigma_q,
    sigma_v,
    current: tuple | None = None,
    grid: int = 41,
) -> Tuning:
    """lambda and n per joint for the SMC or SMFC whose surface rates are ``rates`` (see the module
    docstring); ``current = (lam, n)`` adds the rate those gains need. Noise in rad and rad/s."""
    n = len(rates.bounds.G if isinstance(rates.bounds, SMFCGains) else rates.bounds.P)
    sigma_q, sigma_v = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (sigma_q, sigma_v))
    current_rates, extra = rates, {}
    if isinstance(rates.bounds, SMCGains):  # k's share of kappa, P inv, at most half the target
        assert rates.inverse_inertia is not None
        mdot = 0.5 * rates.bounds.mdot_max.sum(axis=1)
        k_now = rates.bounds.P - mdot
        k = np.clip(0.5 * KAPPA_T * rate_hz / rates.inverse_inertia - mdot, 0.0, k_now)
        rates = LayerRates(rates.law, replace(rates.bounds, P=mdot + k), inverse_inertia=rates.inverse_inertia)
        extra = {"k": k}
    lam_max = LAMBDA_T * rate_hz
    slopes = lam_max * np.logspace(-3, 0, grid)
    best = np.full(n, np.inf)
    chosen = np.full(n, np.nan)
    for lam in slopes:
        lam_vector = np.full(n, lam)
        n_layer = _layer(rates, lam_vector, _noise_floor(lam_vector, sigma_q, sigma_v), rate_hz)
        if n_layer is None:
            continue
        bound = n_layer / lam
        better = bound < best
        best[better], chosen[better] = bound[better], lam
    if np.any(np.isnan(chosen)):
        raise ModelError(
            f"no slope lambda up to {lam_max:.3g} 1/s gives a layer whose rate fits {rate_hz:g} Hz: the "
            "bounds (uncertainty, region) are too wide for this control rate; raise control_rate_hz"
        )
    lam = chosen
    floor = _noise_floor(lam, sigma_q, sigma_v)
    n_layer = _layer(rates, lam, floor, rate_hz)
    if n_layer is None:  # the joints' choices together: back off the steepest slopes
        while n_layer is None and lam.max() > slopes[0]:
            lam = np.minimum(lam, lam.max() / 2)
            floor = _noise_floor(lam, sigma_q, sigma_v)
            n_layer = _layer(rates, lam, floor, rate_hz)
        if n_layer is None:
            raise ModelError("the joints' layers do not fit the control rate together; raise control_rate_hz")
    limited = [
        ("n: noise" if n_layer[j] <= floor[j] * (1 + 1e-9) else "n: control rate")
        + (", lambda: control rate" if lam[j] >= lam_max * (1 - 1e-9) else ", lambda: least n/lambda")
        for j in range(n)
    ]
    tuning = Tuning(
        rates.law,
        {"lambda": lam, "n": n_layer, **extra},
        limited,
        error_bound=n_layer / lam,
        required_rate_hz=rates.rate(lam, n_layer),
    )
    if current is not None:
        tuning.current_required_rate_hz = current_rates.rate(*current)
    return tuning


def _noise_floor(lam, sigma_q, sigma_v) -> np.ndarray:
    """The narrowest layer the noise allows: NOISE_LAYERS (sigma_v + lambda sigma_q), at least 1e-9 rad/s."""
    return np.maximum(NOISE_LAYERS * (sigma_v + lam * sigma_q), 1e-9)


def chatter_free(lam, kappa, dt) -> np.ndarray:
    """Whether both poles of the sampled error dynamics inside the layer lie in [0, 1): ``kappa T
    <= (1 - lambda T) / (1 - lambda T / 2)`` (see the module docstring)."""
    a, b = np.asarray(lam, float) * dt, np.asarray(kappa, float) * dt
    return (a < 1) & (b <= (1 - a) / (1 - a / 2))


def propose(
    controller,
    trajectory,
    duration: float,
    rate_hz: float,
    sigma_q,
    sigma_v,
    *,
    bandwidth_hz=None,
    damping: float = 1.0,
    margin: float = AUTO_MARGIN,
) -> Tuning:
    """The rules' gains for a built ``controller`` (its kind, model and, for the sliding laws, the
    bounds its gains were designed on) tracking ``trajectory`` over ``duration`` s at ``rate_hz``
    with measurement noise ``sigma_q`` (rad) and ``sigma_v`` (rad/s); ``bandwidth_hz`` and
    ``damping`` are the PID's and pd_gravity's (the region's speeds grown by ``margin``)."""
    kind = controller.kind
    if kind in ("smc", "smfc"):
        if bandwidth_hz is not None or damping != 1.0:
            raise ModelError(
                f"a bandwidth and a damping ratio are the PID's and pd_gravity's, not the {kind.upper()}'s"
            )
        rates = LayerRates.of(controller)
        return tune_sliding(rates, rate_hz, sigma_q, sigma_v, (controller.lam, controller.n_layer))
    if kind not in ("pid", "pd_gravity"):
        raise ModelError(f"no tuning rules for a {kind} controller (pid, pd_gravity, smc, smfc have them)")
    if not damping > 0:
        raise ModelError(f"the damping ratio must be > 0, got {damping}")
    if bandwidth_hz is not None and not np.all(np.asarray(bandwidth_hz, float) > 0):
        raise ModelError(f"the bandwidth must be > 0 Hz, got {bandwidth_hz}")
    region = operating_region(trajectory, duration, margin)
    tune = tune_pid if kind == "pid" else tune_pd_gravity
    return tune(controller.model, region, rate_hz, sigma_q, sigma_v, bandwidth_hz=bandwidth_hz, damping=damping)


def rate_fixes(rates: LayerRates, lam, n_layer, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """What else brings each joint's layer rate kappa_j down to ``rate_hz`` (the bound ``kappa T <=
    1`` of the run's warning), one joint at a time with the others as they are: the narrowest layer
    n_j (rad/s) at the current slope, and the steepest slope lambda_j (1/s) at the current layer
    (NaN: no slope > 0 is enough). Joints already within the rate keep their values."""
    lam, n_layer = np.array(lam, float), np.array(n_layer, float)
    kappa = rates.rate(lam, n_layer)
    wider, gentler = n_layer.copy(), lam.copy()
    for j in np.flatnonzero(kappa > rate_hz):

        def fits(value, values, j=j):
            changed = values.copy()
            changed[j] = value
            pair = (lam, changed) if values is n_layer else (changed, n_layer)
            return rates.rate(*pair)[j] <= rate_hz

        wider[j] = _bisect(lambda x: fits(x, n_layer), n_layer[j], n_layer[j] * 1e8, grow=True)
        low = lam[j] * 1e-8
        gentler[j] = _bisect(lambda x: fits(x, lam), low, lam[j], grow=False) if fits(low, lam) else np.nan
    return wider, gentler


def _bisect(fits, low: float, high: float, grow: bool, steps: int = 100) -> float:
    """The value nearest the current one (``low`` when ``grow``, else ``high``) at which ``fits`` holds,
    by bisection on a log scale between ``low`` and ``high`` (where the far end fits)."""
    a, b = math.log(low), math.log(high)
    for _ in range(steps):
        mid = 0.5 * (a + b)
        if fits(math.exp(mid)) == grow:
            b = mid
        else:
            a = mid
    return math.exp(b if grow else a)


class AutoGainsSpec(Strict):
    """What a controller spec with tunable gains shares: ``gains: auto``."""

    gains: Literal["auto"] | None = spec_field(
        None,
        "",
        "auto: the gains tarek tune proposes (docs/tuning.md), computed from the model, the control rate and "
        "the measurement noise when the run is built; the gain keys are then left out. null: the keys give them",
    )

    def _gain_keys(self, keys: tuple[str, ...]) -> None:
        """A ValueError unless the gain ``keys`` (field names) are all given, or all left to ``gains: auto``."""
        shown = [type(self).model_fields[k].alias or k for k in keys]
        given = [name for k, name in zip(keys, shown, strict=True) if k in self.model_fields_set]
        if self.gains == "auto" and given:
            raise ValueError(f"gains: auto computes {', '.join(shown)}: leave out {', '.join(given)}")
        missing = [name for k, name in zip(keys, shown, strict=True) if getattr(self, k) is None]
        if self.gains is None and missing:
            raise ValueError(f"{missing[0]}: required key is missing (or gains: auto, the gains tarek tune proposes)")


def auto_sliding(design_at, design) -> tuple[np.ndarray, np.ndarray, dict]:
    """(lambda, n, extra gains) of ``gains: auto`` for a sliding law: ``design_at(lam, n)`` is the
    law designed from its bounds (first at lambda = n = 1, for the bounds, which do not depend on
    them), ``design`` the :class:`~tarek.control.base.Design` (rate, noise)."""
    nominal = design_at(np.ones(design.model.n), np.ones(design.model.n))
    tuned = tune_sliding(LayerRates.of(nominal), 1.0 / design.dt, design.position_noise, design.velocity_noise)
    extra = {k: v for k, v in tuned.gains.items() if k not in ("lambda", "n")}
    return tuned.gains["lambda"], tuned.gains["n"], extra
