"""The batched gain design (:mod:`tarek.control.bounds`) against the loop it replaced.

* The bodies' shares of M, Mdot and h (the generated dynamics mapped over the states), summed for
  every vertex of a mass box, against Pinocchio called state by state on each vertex model
  (``crba``, ``computeCoriolisMatrix``: Mdot = C + C^T, ``rnea``) at random states of the two-link
  arm, the UR5 and the Panda.
* The whole SMC and SMFC design of ch7 against the loop over states and vertex models the design
  was before (kept here, slow: 8100 states and vertices).
* The designs of the shipped configs (and two ``gains: auto`` ones) against the numbers the loop
  gave, recorded in ``tests/reference/designs.json`` by ``tests/reference/record_designs.py``.

Tolerance: 1e-12 of each array's largest entry. Per entry this is 1e-12 relative for every entry
that is not rounding: entries that are zero in exact arithmetic (the two-link arm's
``(M^-1 M_hat)_12``, the Panda's ``Mdot_77``, ~1e-16) are rounding residues of whichever order
the sums are taken in. The SMFC's ``coupling_spectral_radius`` on the two-link arms is the square
root of such a residue times a real entry (~4e-8): compared at 1e-6 absolute (its scale is 1, as
in tests/test_reference_runs.py).
"""

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from reference.record_designs import cases, design

from tarek.blocks import trajectories as tr
from tarek.config import load_config
from tarek.config.build import load_robot
from tarek.control.bounds import (
    Uncertainty,
    body_terms,
    operating_region,
    smc_gains,
    smfc_gains,
    uncertainty_models,
    vertex_scales,
)
from tarek.dynamics.model import RobotModel

CONFIGS = Path(__file__).parents[1] / "configs"
DESIGNS = json.loads((Path(__file__).parent / "reference" / "designs.json").read_text())
TOLERANCE = 1e-12


def _close(new, old, what: str) -> None:
    new, old = np.asarray(new, float), np.asarray(old, float)
    assert new.shape == old.shape, what
    scale = np.abs(old).max()
    assert np.abs(new - old).max() <= TOLERANCE * scale, f"{what}: {np.abs(new - old).max()} > {TOLERANCE} * {scale}"


def _robot(name: str) -> RobotModel:
    config, file = load_config(CONFIGS / f"{name}.yaml")
    return load_robot(config, file)


@pytest.mark.parametrize("name", ["ch7_smfc", "ur5_smfc", "panda_smc"])
def test_vertex_sums_of_the_body_terms_equal_pinocchio_on_each_vertex(name):
    robot = _robot(name)
    estimate = robot.with_friction(viscous=0.3, coulomb=0.2)  # friction cancels in N - N_hat
    models = uncertainty_models(estimate, Uncertainty(mass_error_fraction=0.3, payload={robot.n: 0.5}))
    rng = np.random.default_rng(3)
    count = 20
    qs = rng.uniform(-np.pi, np.pi, (count, robot.n))
    vs = rng.uniform(-3.0, 3.0, (count, robot.n))
    terms = body_terms(estimate, qs, vs)
    scales = vertex_scales(estimate, models)
    assert scales.shape == (len(models), robot.n)
    for i in range(count):
        q, v = qs[i], vs[i]
        M_hat, N_hat = estimate.mass_matrix(q), estimate.nonlinear_effects(q, v)
        for m, s in zip(models, scales, strict=True):
            C = pin.computeCoriolisMatrix(m.model, m.data, q, v)
            _close(np.tensordot(s, terms.M[i], 1), m.mass_matrix(q), f"M at state {i}")
            _close(np.tensordot(s, terms.Mdot[i], 1), C + C.T, f"Mdot at state {i}")
            _close(np.tensordot(s - 1, terms.M[i], 1), m.mass_matrix(q) - M_hat, f"M - M_hat at state {i}")
            _close(np.tensordot(s - 1, terms.h[i], 1), m.nonlinear_effects(q, v) - N_hat, f"N - N_hat at state {i}")


def _loop_bounds(estimate, uncertainty, region) -> dict[str, np.ndarray]:
    """The design's maxima as the loop computed them: Pinocchio at every state and vertex."""
    n = estimate.n
    models = uncertainty_models(estimate, uncertainty)
    out = {
        "mdot_max": np.zeros((n, n)),
        "delta_m_max": np.zeros((n, n)),
        "delta_n_max": np.zeros(n),
        "beta_min": np.full(n, np.inf),
        "beta_max": np.zeros(n),
        "M_off": np.zeros((n, n)),
        "F": np.zeros(n),
    }
    for q, v in zip(*region.samples(), strict=True):
        M_hat, N_hat = estimate.mass_matrix(q), estimate.nonlinear_effects(q, v)
        for m in models:
            M, N = m.mass_matrix(q), m.nonlinear_effects(q, v)
            C = pin.computeCoriolisMatrix(m.model, m.data, q, v)
            out["mdot_max"] = np.maximum(out["mdot_max"], np.abs(C + C.T))
            out["delta_m_max"] = np.maximum(out["delta_m_max"], np.abs(M - M_hat))
            out["delta_n_max"] = np.maximum(out["delta_n_max"], np.abs(N - N_hat))
            M_inv = np.linalg.inv(M)
            A = M_inv @ M_hat
            d = np.diag(A)
            out["beta_min"], out["beta_max"] = np.minimum(out["beta_min"], d), np.maximum(out["beta_max"], d)
            out["M_off"] = np.maximum(out["M_off"], np.abs(A - np.diag(d)))
            out["F"] = np.maximum(out["F"], np.abs(M_inv @ (N - N_hat)))
    return out


def test_the_ch7_design_equals_the_loop_over_states_and_vertices():
    estimate = RobotModel.load("urdf/two_link_arm.urdf").with_link_masses({1: 2.5, 2: 2.5})
    region = operating_region(tr.JointTrajectory([tr.Difficult()] * 2), 6.28, margin=0.1)
    uncertainty = Uncertainty(mass_error={1: 0.88, 2: 0.76}, torque_bound=0.0)
    loop = _loop_bounds(estimate, uncertainty, region)
    smc = smc_gains(estimate, uncertainty, region, 250.0, [0.025, 0.03], [120.0, 70.0])
    smfc = smfc_gains(estimate, uncertainty, region, 250.0, [0.025, 0.03], 1.0)
    for key in ("mdot_max", "delta_m_max", "delta_n_max"):
        _close(getattr(smc, key), loop[key], key)
    for key in ("beta_min", "beta_max", "M_off", "F"):
        _close(getattr(smfc, key), loop[key], key)
    assert smc.samples == smfc.samples == len(region.samples()[0]) * 4


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_the_design_of_a_shipped_config_is_the_recorded_one(name, tmp_path):
    new = design(cases(tmp_path)[name])
    assert new is not None
    recorded = DESIGNS[name]
    assert new["bounds"].keys() == recorded["bounds"].keys()
    for key, old in recorded["bounds"].items():
        value = new["bounds"][key]
        if key == "samples":
            assert value == old
        elif key == "coupling_spectral_radius":
            assert abs(value - old) <= max(TOLERANCE * old, 1e-6), key
        else:
            _close(value, old, key)
    _close(new["required_rate_hz"], recorded["required_rate_hz"], "required_rate_hz")


def test_a_reused_map_gives_each_call_its_own_points():
    """mapped keeps the map it made for (function, count): a second call at other points (the next
    run of a Monte Carlo) evaluates those, equal to the function called point by point (exact:
    the same virtual machine, the same operations)."""
    import casadi as ca

    from tarek.control import bounds

    x, c = ca.SX.sym("x", 2), ca.SX.sym("c")
    f = ca.Function("f", [x, c], [ca.vertcat(ca.sin(x[0]) * c, x[0] * x[1] + c)])
    rng = np.random.default_rng(3)
    for scale in (1.0, -2.5):
        points = rng.normal(size=(5, 2))
        (out,) = bounds.mapped(f, 5, [points, np.array([scale])], repeated=[1])
        expected = np.concatenate([np.asarray(f(p, scale)).ravel() for p in points])
        assert np.array_equal(out, expected)
    assert sum(entry[0] is f for entry in bounds._MAPS.values()) == 1
