"""Sliding mode fuzzy control (chapter VI, after Palm), in the compensated form of eq. (6.49)
with the boundary layer of eq. (6.31).

    e = q - q_ref,  s = lambda e + e_dot,
    tau = M_hat tau~ + N_hat,   tau~_i = G_i (a_ref_i - lambda_i e_dot_i - K_i sigma_i),
    sigma_i = F_N(e_N, e_dot_N) sat(s_i / phi_i).

The fuzzy part works on the normalized phase plane ``e_N = N_e e``, ``e_dot_N = N_edot e_dot``
with ``N_edot = 1/n`` and ``N_e = lambda/n`` (so that ``lambda = lambda_N N_e / N_edot`` with
``lambda_N = 1``, eq. 6.24, and ``e_N + e_dot_N = s/n``): the switching line is the table's
main anti-diagonal and the plane covers the layer ``|s| <= n``. A rule table on seven terms
NB..PB, in Palm's diagonal form by default (the consequent depends only on ``i + j``; the
output is negative above the switching line, rules 1 and 2 of section 6.3), is compiled
into a lookup table; ``F_N = |u_N| / |u_N|max`` is its magnitude, and states outside the
plane get ``F_N = 1`` (rule 4). ``rule3_gain > 0`` adds rule 3: the magnitude also grows
with the distance from the line perpendicular to the switching line.

``sat(s/phi)`` gives the sign (rule 1) and removes the crisp change at the line (eq. 6.31).
``switching="sat"`` replaces ``sigma`` by ``sat(s/n)``: the SMC with boundary layer in the
same compensated form (eq. 6.16), which the fuzzy controller approaches as its table
becomes fine and linear.

K_i = K_iFz|max and G_i come from :func:`tarek.control.bounds.smfc_gains`.
"""

from __future__ import annotations

import math
from functools import lru_cache
from itertools import product
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import model_validator

from tarek.control import fuzzy
from tarek.control.base import SLIDING_SURFACE, Controller, Design, Tunable, designed_arguments
from tarek.control.bounds import Region, Uncertainty, smfc_gains, smfc_required_rate, stored_gains
from tarek.control.smc import LAMBDA, LAYER, SlidingSpec, saturation
from tarek.control.tuning import auto_sliding
from tarek.dynamics.model import RobotModel
from tarek.errors import ModelError
from tarek.spec import PerJoint, config_unit, spec_field
from tarek.store.memo import memoized

__all__ = ["SlidingModeFuzzyController", "phase_plane_table"]


@lru_cache(maxsize=16)
def phase_plane_table(
    terms: int = 7,
    implication: str = "min",
    defuzzifier: str = "centroid",
    resolution: int = 121,
    rule3_gain: float = 0.0,
) -> tuple[Any, float, Any]:
    """The compiled rule table u_N(e_N, e_dot_N) on [-1, 1]^2, its largest |u_N| and the rule
    table (computed once per process for each set of arguments, and stored for the next ones
    (:mod:`tarek.store.memo`): a sweep builds many controllers on the same table; treat the results as
    read-only)."""
    names = fuzzy.DEFAULT_TERMS if terms == 7 else tuple(f"T{i}" for i in range(terms))
    e_var = fuzzy.LinguisticVariable.evenly_spaced("e_N", -1.0, 1.0, names)
    de_var = fuzzy.LinguisticVariable.evenly_spaced("e_dot_N", -1.0, 1.0, names)
    out = fuzzy.LinguisticVariable.evenly_spaced("u_N", -1.0, 1.0, names)
    table = fuzzy.diagonal_table(terms, names, sign=-1)
    if rule3_gain > 0:
        table = _with_rule3(table, names, rule3_gain)
    system = fuzzy.FuzzySystem([e_var, de_var], out, table, implication=implication, defuzzifier=defuzzifier)
    compiled = memoized(  # 1.6 s of evaluating the rules on the grid, stored for the next process
        "phase_plane_table",
        [Path(fuzzy.__file__).read_bytes(), np.__version__, repr((names, table, implication, defuzzifier, resolution))],
        lambda: system.compile(resolution),
        lambda t: {"axes": [a.tolist() for a in t.axes], "values": t.values.tolist()},
        lambda data: fuzzy.LookupTable([np.array(a) for a in data["axes"]], np.array(data["values"])),
        lambda: f"compiling the fuzzy rule table ({resolution} x {resolution})",
    )
    return compiled, float(np.abs(compiled.values).max()), table


def _with_rule3(table, names, gain):
    """Rule 3 of section 6.3: off the switching line, |u_N| grows by ``gain`` terms per unit of
    normalized distance from the perpendicular line (the main diagonal i = j)."""
    m = len(names)
    mid = (m - 1) // 2
    out = []
    for i, row in enumerate(table):
        new = []
        for j, term in enumerate(row):
            k = names.index(term) - mid
            if k != 0:
                extra = int(round(gain * abs(i - j) / (m - 1)))
                k = int(np.sign(k)) * min(mid, abs(k) + extra)
            new.append(names[mid + k])
        out.append(new)
    return out


#: the fuzzy law's own gains (units and meaning shared by the config spec and the FMU's parameters)
PHI = Tunable("phi", "phi", "rad/s", "boundary layer phi (eq. 6.31)", minimum=0.0, positive=True)
K_FZ_MAX = Tunable("K_Fz_max", "K", "rad/s2", "maximum fuzzy gain K_Fz|max", minimum=0.0)
GAIN = Tunable("G", "G", "1", "gain factor G (eq. 6.47)", minimum=0.0)


class SMFCSpec(SlidingSpec):
    """Sliding mode fuzzy control, eqs. (6.23)-(6.31), (6.49); K_iFz|max computed from the bounds
    unless given."""

    type: Literal["smfc"]
    K_Fz_max: PerJoint | None = spec_field(
        None, config_unit(K_FZ_MAX.unit), "given maximum fuzzy gains (with G); null: computed from the bounds"
    )
    G: PerJoint | None = spec_field(None, "", "given gain factors G_i of eq. (6.47) (with K_Fz_max)")
    eta: PerJoint = spec_field(1.0, "rad/s^2", "reaching margin eta of the sliding condition")
    phi: PerJoint | None = spec_field(
        None, config_unit(PHI.unit), "boundary layer of eq. (6.31); null: n/3 (one term spacing)"
    )
    switching: Literal["fuzzy", "sat"] = spec_field(
        "fuzzy", "", "fuzzy rule table, or sat(s/n) (the SMC with boundary layer of eq. 6.16)"
    )
    terms: int = spec_field(7, "", "terms per phase-plane variable and of the output (odd)", ge=3)
    implication: Literal["min", "prod"] = spec_field("min", "", "Mamdani (min) or Larsen (product)")
    defuzzifier: Literal["centroid", "mom", "som"] = spec_field(
        "centroid", "", "centre of area, mean of maxima, max criterion"
    )
    table_resolution: int = spec_field(121, "", "grid points per axis of the compiled rule table", ge=2)
    rule3_gain: float = spec_field(
        0.0, "", "rule 3 of section 6.3: extra output terms per unit distance from the perpendicular line", ge=0
    )

    @model_validator(mode="after")
    def _odd_terms(self):
        if self.terms % 2 == 0:
            raise ValueError(f"terms must be odd (a zero term on the switching line), got {self.terms}")
        if (self.K_Fz_max is None) != (self.G is None):
            raise ValueError("give both K_Fz_max and G, or neither (then they are computed from the bounds)")
        if self.gains == "auto" and self.K_Fz_max is not None:
            raise ValueError("gains: auto tunes lambda and n on the bounds: leave out K_Fz_max and G")
        return self

    @model_validator(mode="after")
    def _finite_phase_plane(self):
        """The phase plane's normalizing gains N_e = lambda / n and N_edot = 1 / n are finite numbers
        (a layer n of 1e-308 or a slope lambda of 1e308 overflows them)."""
        if self.lam is None or self.n is None:  # gains: auto: the rules' numbers are finite
            return self
        pairs = zip(self.lam, self.n, strict=True) if len(self.lam) == len(self.n) else product(self.lam, self.n)
        for lam, n in pairs:
            if n > 0 and not (math.isfinite(lam / n) and math.isfinite(1.0 / n)):
                raise ValueError(
                    f"lambda = {lam:g} and n = {n:g} make the phase plane's normalizing gains N_e = lambda / n "
                    f"= {lam / n:g} and N_edot = 1 / n = {1.0 / n:g}: they must be finite numbers"
                )
        return self


class SlidingModeFuzzyController(Controller):
    """SMFC on ``model``: per-joint ``lam`` (1/s), ``n`` and ``phi`` (rad/s), ``K`` (rad/s^2), ``G`` (1)."""

    kind, spec = "smfc", SMFCSpec
    signals = (SLIDING_SURFACE,)
    sliding_surface = "s"
    tunables = (
        LAMBDA,
        LAYER._replace(description="phase-plane half-width n"),
        PHI,
        K_FZ_MAX,
        GAIN,
    )

    @classmethod
    def from_spec(cls, spec, design: Design) -> SlidingModeFuzzyController:
        """K_Fz_max and G given, or computed from the bounds (:func:`~tarek.control.bounds.smfc_gains`)."""
        per_joint = design.per_joint
        given = None if spec.K_Fz_max is None else (per_joint("K_Fz_max", spec.K_Fz_max), per_joint("G", spec.G))
        uncertainty = None if given else design.uncertainty(spec.bounds)
        region = None if given else design.region(spec.bounds.velocity_margin)

        def at(lam, n_layer):
            return cls.designed(
                design.model,
                lam,
                n_layer,
                dt=design.dt,
                uncertainty=uncertainty,
                region=region,
                eta=per_joint("eta", spec.eta),
                gains=given,
                phi=None if spec.phi is None else per_joint("phi", spec.phi),
                switching=spec.switching,
                terms=spec.terms,
                implication=spec.implication,
                defuzzifier=spec.defuzzifier,
                table_resolution=spec.table_resolution,
                rule3_gain=spec.rule3_gain,
            )

        if spec.gains == "auto":
            return at(*auto_sliding(at, design)[:2])
        return at(per_joint("lambda", spec.lam), per_joint("n", spec.n))

    @classmethod
    def designed(
        cls,
        model: RobotModel,
        *gains_then_old_order,
        lam=None,
        n_layer=None,
        dt: float | None = None,
        uncertainty: Uncertainty | None = None,
        region: Region | None = None,
        eta=1.0,
        gains: tuple | None = None,
        phi=None,
        switching: str = "fuzzy",
        terms: int = 7,
        implication: str = "min",
        defuzzifier: str = "centroid",
        table_resolution: int = 121,
        rule3_gain: float = 0.0,
    ) -> SlidingModeFuzzyController:
        """The SMFC on ``model`` sampled every ``dt`` s with slope ``lam`` (1/s) and layers
        ``n_layer`` (rad/s): ``gains = (K_Fz_max, G)`` given, or computed for ``uncertainty`` over
        the operating ``region`` with reaching margin ``eta`` (rad/s^2); ``phi`` defaults to n/3;
        ``switching`` "fuzzy" (the rule table of ``terms``, ``implication``, ``defuzzifier``,
        ``table_resolution``, ``rule3_gain``) or "sat" (eq. 6.16).

        As every controller: the model, the law's gains, then the period:
        ``designed(model, lam, n_layer, dt=1e-4, ...)``; the old order ``designed(model, dt, lam,
        n_layer, ...)`` is deprecated."""
        lam, n_layer, dt = designed_arguments(gains_then_old_order, lam, n_layer, dt, "SlidingModeFuzzyController")
        lam = np.broadcast_to(np.asarray(lam, float), (model.n,)).copy()
        n_layer = np.broadcast_to(np.asarray(n_layer, float), (model.n,)).copy()
        details: dict[str, Any]
        if gains is not None:
            K, G = gains
            details = {"gains": "given"}
        else:
            if uncertainty is None or region is None:
                raise ModelError("give the gains (K_Fz_max, G), or the uncertainty and region to compute them")
            computed = stored_gains(
                smfc_gains, model, uncertainty, region, lam, n_layer, np.broadcast_to(eta, (model.n,))
            )
            rate = smfc_required_rate(computed, n_layer)
            K, G = computed.K, computed.G
            details = {"gains": "computed", "bounds": computed.as_dict(), "required_rate_hz": rate.tolist()}
        phi = n_layer / 3.0 if phi is None else phi
        table, u_max = None, 1.0
        if switching == "fuzzy":
            table, u_max, _ = phase_plane_table(terms, implication, defuzzifier, table_resolution, rule3_gain)
        return cls(model, lam, n_layer, phi, K, G, dt, table, u_max, {**details, "u_N_max": u_max})

    def __init__(
        self,
        model: RobotModel,
        lam,
        n_layer,
        phi,
        K,
        G,
        dt: float,
        table=None,
        u_max: float = 1.0,
        details: dict | None = None,
    ):
        self.model = model
        self.n = model.n
        self.dt = float(dt)
        self.lam, self.n_layer, self.phi, self.K, self.G = (
            np.broadcast_to(np.asarray(x, float), (self.n,)).copy() for x in (lam, n_layer, phi, K, G)
        )
        self.table = table
        self.u_max = float(u_max)
        self._inv_u_max = 1.0 / self.u_max
        self._details = details or {}

    def symbolic(self, p, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics) -> tuple[Any, Any, dict[str, Any]]:
        lam, n_layer = p["lambda"], p["n"]
        e, de = q - q_ref, v - v_ref
        s = lam * e + de
        if self.table is None:  # the boundary-layer law sat(s/n)
            sigma = saturation(s / n_layer)
        else:
            eN, deN = e * (lam / n_layer), de * (1.0 / n_layer)
            # the rule base is structure (a new table is a new build): CasADi's order, first axis fastest
            lookup = ca.interpolant(
                "u_N",
                "linear",
                [a.tolist() for a in self.table.axes],
                self.table.values.ravel(order="F").tolist(),
                {"lookup_mode": ["exact", "exact"]},
            )
            inv_u_max = self._inv_u_max
            inside = lambda x: ca.logic_and(x >= -1.0, x <= 1.0)  # noqa: E731
            magnitude = []
            for i in range(self.n):
                value = ca.fabs(lookup(ca.vertcat(eN[i], deN[i]))) * inv_u_max
                # rule 4: outside the normalized plane, the largest output
                magnitude.append(ca.if_else(ca.logic_and(inside(eN[i]), inside(deN[i])), value, 1.0))
            sigma = saturation(ca.vertcat(*magnitude) * saturation(s / p["phi"]))
        tau_tilde = p["G"] * (a_ref - lam * de - p["K_Fz_max"] * sigma)
        return inverse_dynamics(q, v, tau_tilde), x, {"s": s}

    def describe(self) -> dict:
        return {
            "lambda": self.lam.tolist(),
            "n": self.n_layer.tolist(),
            "phi": self.phi.tolist(),
            "K_Fz_max": self.K.tolist(),
            "G": self.G.tolist(),
            "N_e": (self.lam / self.n_layer).tolist(),
            "N_edot": (1.0 / self.n_layer).tolist(),
            "switching": "sat" if self.table is None else "fuzzy",
            **self._details,
        }
