"""Sliding mode control (chapter IV) and sliding mode fuzzy control (chapter VI).

Asserted numbers:
* boundary-layer bound: once every |s_i| <= n_i, |e_i| <= n_i / lambda_i (Table 7.3:
  5.7e-3 deg and 6.9e-3 deg) for SMC and SMFC, nominal, with the payload, and with the
  plant at vertices of the mass-uncertainty box the gains were computed for;
* SMFC peak torque <= 1.03 x SMC peak torque on the difficult trajectory;
* an SMFC with a fine (41-term) diagonal table and a thin layer phi tracks like the
  sat(s/n) law it approximates: max errors within 5 %, torques within 1 % of the peak;
* the bounds of the two-link arm equal the closed-form values (1e-9) and brute force on
  the closed form (1e-3 relative);
* at 1 kHz the ch7 SMC's surface dynamics (rate x T = 5) are unstable, at 10 kHz not.
"""

import numpy as np
import pytest

from tarek import RobotModel
from tarek.blocks import trajectories as tr
from tarek.config.build import load_experiment
from tarek.control.bounds import Uncertainty, operating_region, smc_gains, smfc_gains
from tarek.control.smfc import phase_plane_table
from tarek.dynamics.closed_form import PointMassArm


def _run(config, overrides=()):
    experiment = load_experiment(config, list(overrides))
    return experiment, experiment.run()


def _assert_boundary_layer_bound(experiment, result):
    assert result.status == "ok"
    controller = experiment.pipeline.controller
    s = result.signals["s"]
    inside = np.all(np.abs(s) <= controller.n_layer, axis=1)
    k = int(np.argmax(inside))
    assert inside.any() and np.all(inside[k:]), "the surfaces must stay in the layer once reached"
    error = np.abs(result.q - result.q_ref)[k:].max(axis=0)
    assert np.all(error <= controller.n_layer / controller.lam), (
        np.rad2deg(error),
        np.rad2deg(controller.n_layer / controller.lam),
    )
    return error


@pytest.mark.parametrize("config", ["ch7_smc", "ch7_smfc", "ch7_smc_payload", "ch7_smfc_payload"])
def test_boundary_layer_bound_holds(config):
    _assert_boundary_layer_bound(*_run(config))


@pytest.mark.parametrize("config", ["ch7_smc", "ch7_smfc"])
@pytest.mark.parametrize("vertex", [(-0.88, 0.76), (0.88, -0.76), (0.88, 0.76)])
def test_bound_holds_at_vertices_of_the_uncertainty(config, vertex):
    """Plant = Table 7.1's exact arm; the controller's estimate is off by a vertex of the box."""
    m1, m2 = 3.0 - vertex[0], 2.0 - vertex[1]
    _assert_boundary_layer_bound(
        *_run(config, ["duration=3", f"controller_model.link_masses_kg={{link1: {m1}, link2: {m2}}}"])
    )


def test_smfc_torque_no_larger_than_smc():
    _, smc = _run("ch7_smc")
    _, smfc = _run("ch7_smfc")
    assert np.all(np.abs(smfc.tau).max(axis=0) <= 1.03 * np.abs(smc.tau).max(axis=0))


def test_fine_linear_fuzzy_table_tends_to_the_boundary_layer_law():
    common = ["duration=2", "controller.phi=[0.00025, 0.0003]"]
    _, sat = _run("ch7_smfc", common + ["controller.switching=sat"])
    _, fz = _run("ch7_smfc", common + ["controller.terms=41", "controller.table_resolution=161"])
    e_sat = np.abs(sat.q - sat.q_ref).max(axis=0)
    e_fz = np.abs(fz.q - fz.q_ref).max(axis=0)
    assert np.all(np.abs(e_fz - e_sat) <= 0.05 * e_sat)
    assert np.abs(fz.tau - sat.tau).max() <= 0.01 * np.abs(sat.tau).max()


def test_diagonal_table_has_one_consequent_per_anti_diagonal():
    _, _, table = phase_plane_table(7)
    n = len(table)
    for k in range(2 * n - 1):
        cells = {table[i][k - i] for i in range(max(0, k - n + 1), min(n, k + 1))}
        assert len(cells) == 1
    assert table[0][6] == "ZO" and table[6][6] == "NB" and table[0][0] == "PB"  # rule 1: u_N < 0 above the line
    _, _, rule3 = phase_plane_table(7, rule3_gain=3.0)
    assert rule3[3][3] == "ZO" and rule3[1][6] != table[1][6]  # rule 3 grows |u_N| away from the perpendicular


def test_compiled_table_magnitude_is_monotone_in_distance_from_the_line():
    compiled, u_max, _ = phase_plane_table(7)
    s = np.linspace(0, 1, 41)
    magnitude = [abs(compiled.scalar(x / 2, x / 2)) for x in s]
    assert np.all(np.diff(magnitude) >= -1e-12) and magnitude[0] == pytest.approx(0, abs=1e-12)
    assert u_max == pytest.approx(1 - (1 / 3) / 3)  # the centroid of a fully fired shoulder term
    # at the nodes three anti-diagonals off the switching line (s_N = +-1) the output is saturated
    assert abs(compiled.scalar(1 / 3, 2 / 3)) == pytest.approx(u_max) and abs(
        compiled.scalar(-1.0, 0.0)
    ) == pytest.approx(u_max)


# ------------------------------------------------------------------ bounds against closed form
@pytest.fixture(scope="module")
def two_link_setup():
    plant = RobotModel.load("urdf/two_link_arm.urdf")
    estimate = plant.with_link_masses({1: 2.5, 2: 2.5})
    region = operating_region(tr.JointTrajectory([tr.Difficult()] * 2), 6.28, margin=0.1)
    uncertainty = Uncertainty(mass_error={1: 0.88, 2: 0.76})
    return estimate, region, uncertainty


def test_smc_bounds_match_closed_form(two_link_setup):
    estimate, region, uncertainty = two_link_setup
    gains = smc_gains(estimate, uncertainty, region, 250.0, [0.025, 0.03], [120.0, 70.0])
    l1, l2 = 0.375, 0.25
    c_min = np.cos(np.deg2rad(5.0))  # q2 visits [5, 25] deg: cos largest at 5 deg, sin largest at 25 deg
    s_max = np.sin(np.deg2rad(25.0))
    dM = np.array(
        [
            [0.88 * l1**2 + 0.76 * (l1**2 + l2**2 + 2 * l1 * l2 * c_min), 0.76 * (l2**2 + l1 * l2 * c_min)],
            [0.76 * (l2**2 + l1 * l2 * c_min), 0.76 * l2**2],
        ]
    )
    assert np.allclose(gains.delta_m_max, dM, rtol=1e-9)
    h = (2.5 + 0.76) * l1 * l2 * s_max * region.v_max[1]  # Mdot12 = -m2 l1 l2 sin q2 v2, Mdot11 = 2 Mdot12
    assert np.allclose(gains.mdot_max, [[2 * h, h], [h, 0.0]], rtol=1e-9, atol=1e-15)
    assert np.allclose(gains.P, 0.5 * gains.mdot_max.sum(axis=1) + [120, 70], rtol=1e-12)
    # dN by brute force on the closed form over a finer grid than the bound's
    q1, q2, v1, v2 = np.meshgrid(
        *(np.linspace(np.deg2rad(5), np.deg2rad(25), 21),) * 2,
        *(np.linspace(-region.v_max[0], region.v_max[0], 9),) * 2,
        indexing="ij",
    )
    worst = np.zeros(2)
    est = PointMassArm(2.5, 2.5)
    for dm1 in (-0.88, 0.88):
        for dm2 in (-0.76, 0.76):
            true = PointMassArm(2.5 + dm1, 2.5 + dm2)
            for q, v in zip(
                np.stack([q1, q2], -1).reshape(-1, 2)[::7], np.stack([v1, v2], -1).reshape(-1, 2)[::7], strict=True
            ):
                worst = np.maximum(
                    worst, np.abs(true.coriolis(q, v) + true.gravity(q) - est.coriolis(q, v) - est.gravity(q))
                )
    assert np.allclose(gains.delta_n_max, worst, rtol=1e-3)
    edot = 2 * np.array([0.025, 0.03])
    assert np.allclose(gains.Q, (dM * 250.0) @ edot + dM @ region.a_max + gains.delta_n_max, rtol=1e-9)


def test_smfc_bound_solves_its_inequality(two_link_setup):
    estimate, region, uncertainty = two_link_setup
    g = smfc_gains(estimate, uncertainty, region, 250.0, [0.025, 0.03], 1.0)
    assert np.allclose(g.G, 1 / np.sqrt(g.beta_min * g.beta_max)) and np.allclose(
        g.beta, np.sqrt(g.beta_max / g.beta_min)
    )
    rhs = g.beta * (g.F + (g.beta - 1) * g.U + g.M_off @ (g.G * (g.U + g.K)) + g.eta)
    assert np.allclose(g.K, rhs, rtol=1e-12)
    # beta range of A = M^-1 M_hat against the closed form at the box's vertices
    b_lo, b_hi = np.full(2, np.inf), np.zeros(2)
    for q2 in np.linspace(np.deg2rad(5), np.deg2rad(25), 9):
        q = np.array([0.0, q2])
        for m1 in (2.5 - 0.88, 2.5 + 0.88):
            for m2 in (2.5 - 0.76, 2.5 + 0.76):
                d = np.diag(np.linalg.solve(PointMassArm(m1, m2).mass_matrix(q), PointMassArm(2.5, 2.5).mass_matrix(q)))
                b_lo, b_hi = np.minimum(b_lo, d), np.maximum(b_hi, d)
    assert np.allclose(g.beta_min, b_lo, rtol=1e-9) and np.allclose(g.beta_max, b_hi, rtol=1e-9)


def test_one_kilohertz_is_too_slow_for_table_7_3_gains():
    experiment, slow = _run("ch7_smc", ["control_rate_hz=1000"])
    controller = experiment.pipeline.controller
    rate = np.array(controller.describe()["required_rate_hz"])
    assert rate.max() * 1e-3 > 2  # beyond the zero-order hold's stability limit
    assert np.abs(slow.signals["s"]).max() > 100 * controller.n_layer.max()  # s oscillates out of the layer
    assert np.rad2deg(np.abs(slow.q - slow.q_ref)).max() > 1.0  # degrees instead of thousandths
    assert rate.max() * 1e-4 < 1  # 10 kHz: well inside, and the bound tests above hold


@pytest.mark.parametrize("config", ["ur5_smfc", "panda_smc"])
def test_other_arms_keep_the_boundary_layer_bound(config):
    _assert_boundary_layer_bound(*_run(config, ["duration=1.5"]))


def test_designed_controllers_take_the_model_the_gains_then_the_period():
    """SMC and SMFC are designed alike: designed(model, lam, n_layer, dt=..., uncertainty=...,
    region=...), the gains equal to those the config route designs (ch7_smc, ch7_smfc: the same
    P, Q, K_Fz_max and G, bit for bit); the SMFC's old order designed(model, dt, lam, n_layer) warns
    once and gives the same controller."""
    import warnings

    from tarek import deprecation
    from tarek.config.build import link_key
    from tarek.control.base import Design
    from tarek.control.smc import SlidingModeController
    from tarek.control.smfc import SlidingModeFuzzyController

    for config, cls in (("ch7_smc", SlidingModeController), ("ch7_smfc", SlidingModeFuzzyController)):
        experiment = load_experiment(config, ["duration=1.0"])
        shipped, c = experiment.pipeline.controller, experiment.config.controller
        n = shipped.model.n
        design = Design(
            shipped.model,
            shipped.dt,
            lambda key, values, n=n: np.broadcast_to(values, (n,)),
            link_key,
            experiment.pipeline.trajectory,
            experiment.duration,
        )
        uncertainty, region = design.uncertainty(c.bounds), design.region(c.bounds.velocity_margin)
        extra = {"k": c.k} if cls is SlidingModeController else {"eta": c.eta}
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the new spelling warns of nothing
            made = cls.designed(
                shipped.model, c.lam, c.n, dt=shipped.dt, uncertainty=uncertainty, region=region, **extra
            )
        gains = ("P", "Q") if cls is SlidingModeController else ("K", "G")
        for name in (*gains, "lam", "n_layer"):
            np.testing.assert_array_equal(getattr(made, name), getattr(shipped, name))
        assert made.dt == shipped.dt
    deprecation._warned.clear()
    with pytest.warns(FutureWarning, match=r"designed\(model, dt, lam, n_layer\) is deprecated"):
        old = SlidingModeFuzzyController.designed(
            shipped.model, shipped.dt, c.lam, c.n, uncertainty=uncertainty, region=region, eta=c.eta
        )
    np.testing.assert_array_equal(old.K, shipped.K)
    with pytest.raises(TypeError, match="the period and the rest are keywords"):
        SlidingModeFuzzyController.designed(shipped.model, c.lam, c.n, shipped.dt, 1.0)
