"""The model terms real fits need, each on noise-free data with a known answer: torque offsets,
rotor inertia (armature), smooth (tanh) Coulomb and Stribeck friction, a joint left out of the
fit; and the physically consistent estimate keeps friction and armature >= 0."""

import numpy as np
import pytest

from tarek.dynamics.base_parameters import base_parameters
from tarek.dynamics.regressor import JointTerms
from tarek.identification import Samples, consistent_estimate, identify, limits_from_model, random_excitation
from tarek.identification.estimate import predict

OFFSET = np.array([0.4, -0.25])
ARMATURE = np.array([0.05, 0.02])
VISCOUS, COULOMB, STRIBECK = np.array([0.2, 0.1]), np.array([0.3, 0.2]), np.array([0.15, 0.1])
SPEED = np.deg2rad(2.0)


def _motion(robot, count=600, seed=0):
    limits = limits_from_model(robot, acceleration=5.0, margin=0.1)
    motion = random_excitation(robot.n, limits, 5, 0.1, seed=seed)
    t = np.linspace(0.0, 10.0, count, endpoint=False)
    return (t, *motion.trajectory()(t))


def _samples(robot, tau_extra):
    t, q, v, a = _motion(robot)
    rigid = np.array([robot.inverse_dynamics(*s) for s in zip(q, v, a, strict=True)])
    return Samples(t, q, v, a, rigid + tau_extra(q, v, a))


@pytest.mark.parametrize(
    "terms, extra, expected",
    [
        (JointTerms(offsets=True), lambda q, v, a: OFFSET + 0 * v, {"offset": OFFSET}),
        (JointTerms(armature=True), lambda q, v, a: ARMATURE * a, {"armature": ARMATURE}),  # see below
        (
            JointTerms(friction=True, coulomb="tanh", coulomb_speed=SPEED),
            lambda q, v, a: VISCOUS * v + COULOMB * np.tanh(v / SPEED),
            {"viscous": VISCOUS, "coulomb": COULOMB},
        ),
        (
            JointTerms(friction=True, stribeck=True, stribeck_speed=SPEED, offsets=True),
            lambda q, v, a: VISCOUS * v + (COULOMB + STRIBECK * np.exp(-((v / SPEED) ** 2))) * np.sign(v) + OFFSET,
            {"viscous": VISCOUS, "coulomb": COULOMB, "stribeck": STRIBECK, "offset": OFFSET},
        ),
    ],
)
def test_each_joint_term_is_recovered_from_exact_data(two_link, terms, extra, expected):
    """The first joint's rotor inertia is absorbed by the base parameters (it adds to link 1's
    inertia about the fixed first axis, for every motion): it is reported not identifiable (0,
    infinite std), the base parameter takes it, and the torques are still predicted exactly."""
    base = base_parameters(two_link)
    samples = _samples(two_link, extra)
    estimate = identify(two_link, base, samples, terms)
    assert estimate.names[base.count :] == terms.names(2)
    true_base = base.from_standard(two_link.standard_parameters())
    absorbed = "armature" in terms.kinds
    if absorbed:
        k = base.count + 2 * terms.kinds.index("armature")
        assert estimate.values[k] == 0.0 and np.isinf(estimate.std[k]) and np.isfinite(estimate.std[k + 1])
        i = base.names.index("Iyy_1")  # link 1's inertia about the first axis
        true_base[i] += ARMATURE[0]
        expected = {"armature": np.array([0.0, ARMATURE[1]])}
    assert np.allclose(estimate.values[: base.count], true_base, rtol=1e-6, atol=1e-8)
    for kind, values in expected.items():
        k = terms.kinds.index(kind)
        got = estimate.values[base.count + 2 * k : base.count + 2 * k + 2]
        assert np.allclose(got, values, rtol=1e-6, atol=1e-9), (kind, got, values)
    predicted = predict(two_link, base, estimate.values, samples.q, samples.v, samples.a, terms)
    assert np.abs(predicted - samples.tau).max() < 1e-8 * np.abs(samples.tau).max()


def test_a_joint_left_out_of_the_fit_moves_the_model_but_its_torque_is_not_fitted(two_link):
    """Joint 1's 'effort' is garbage (x 7 and an offset): fitting only joint 2 recovers the base
    parameters joint 2's torque determines, and predicts joint 2 exactly."""
    samples = _samples(two_link, lambda q, v, a: 0 * v)
    garbage = samples.tau.copy()
    garbage[:, 0] = 7 * garbage[:, 0] + 3
    samples = Samples(samples.t, samples.q, samples.v, samples.a, garbage)
    fitted = np.array([False, True])
    base = base_parameters(two_link, joints=[1])
    assert base.count < base_parameters(two_link).count
    estimate = identify(two_link, base, samples, fitted=fitted)
    assert np.allclose(estimate.values, base.from_standard(two_link.standard_parameters()), rtol=1e-6, atol=1e-9)
    predicted = predict(two_link, base, estimate.values, samples.q, samples.v, samples.a)
    assert np.allclose(predicted[:, 1], samples.tau[:, 1], atol=1e-9)
    assert np.isnan(estimate.residual_rms[0]) and estimate.residual_rms[1] < 1e-9


def test_the_consistent_estimate_keeps_friction_and_armature_nonnegative(two_link):
    """Data with a negative 'viscous' and 'armature' (a sign error a real log can have): least
    squares follows them below 0, the consistent estimate stops at 0; offsets stay free."""
    terms = JointTerms(friction=True, offsets=True, armature=True)
    samples = _samples(two_link, lambda q, v, a: -0.1 * v - 0.01 * a + 0.3 * np.sign(v) - 0.5)
    base = base_parameters(two_link)
    estimate = identify(two_link, base, samples, terms)
    kinds = {k: estimate.values[base.count + 2 * i : base.count + 2 * i + 2] for i, k in enumerate(terms.kinds)}
    assert np.all(kinds["viscous"] < 0) and kinds["armature"][1] < 0  # armature_1: absorbed, 0
    result = consistent_estimate(two_link, base, estimate)
    assert np.all(result.term("viscous", 2) >= 0) and np.all(result.term("armature", 2) >= 0)
    assert np.allclose(result.term("offset", 2), -0.5, atol=0.05)  # free: it keeps its sign


def test_a_urdf_rotor_inertia_reaches_the_model_and_the_generated_dynamics(tmp_path):
    """<dynamics armature="..."> (what identified.urdf writes) is read into the model: Pinocchio
    adds it to M's diagonal, and the generated dynamics the plant and controllers run have it too."""
    from tarek.codegen.dynamics import Dynamics
    from tarek.dynamics.model import RobotModel

    text = _urdf().read_text()
    marked = text.replace(
        '<joint name="joint2" type="revolute">',
        '<joint name="joint2" type="revolute">\n    <dynamics damping="0" armature="0.05"/>',
        1,
    )
    assert marked != text
    (tmp_path / "arm.urdf").write_text(marked)
    plain, rotor = RobotModel.load(_urdf()), RobotModel.load(tmp_path / "arm.urdf")
    assert rotor.model.armature.tolist() == [0.0, 0.05]
    q = np.array([0.3, -0.4])
    assert np.allclose(rotor.mass_matrix(q) - plain.mass_matrix(q), np.diag([0.0, 0.05]), atol=1e-15)
    M = np.array(Dynamics.of(rotor).crba_pi(q, rotor.standard_parameters()))
    assert np.allclose(M, rotor.mass_matrix(q), atol=1e-12)
    bad = text.replace(
        '<joint name="joint2" type="revolute">',
        '<joint name="joint2" type="revolute">\n    <dynamics damping="0" armature="-1"/>',
        1,
    )
    (tmp_path / "bad.urdf").write_text(bad)
    with pytest.raises(Exception, match="armature must be >= 0"):
        RobotModel.load(tmp_path / "bad.urdf")


def _urdf():
    from tarek.dynamics.urdf import resolve_urdf

    return resolve_urdf("urdf/two_link_arm.urdf")
