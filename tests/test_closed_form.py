"""Pinocchio (from the shipped URDFs) against the closed-form two-link dynamics.

Tolerance: 1e-10 relative (to the largest entry of the compared quantity, floored at 1)
at 200 random states; the closed form itself is checked against Lagrange's equations
by finite differences of its own mass matrix (1e-7, central differences).
"""

import numpy as np
import pinocchio as pin
import pytest

from tarek.dynamics.closed_form import PlanarArm, PointMassArm

STATES = 200
RTOL = 1e-10


def _states(seed, n=STATES):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (n, 2)), rng.normal(0, 2, (n, 2)), rng.normal(0, 5, (n, 2))


def _close(a, b, rtol=RTOL):
    scale = max(1.0, np.abs(b).max())
    assert np.abs(a - b).max() <= rtol * scale, (a, b)
    return np.abs(a - b).max() / scale


@pytest.mark.parametrize("which", ["two_link", "planar"])
def test_pinocchio_matches_closed_form(which, request):
    robot = request.getfixturevalue(which)
    exact = PointMassArm() if which == "two_link" else PlanarArm()
    worst = 0.0
    for q, v, a in zip(*_states(1), strict=True):
        worst = max(worst, _close(robot.mass_matrix(q), exact.mass_matrix(q)))
        worst = max(worst, _close(robot.coriolis(q, v), exact.coriolis(q, v)))
        worst = max(worst, _close(robot.gravity_torque(q), exact.gravity(q)))
        tau = exact.inverse_dynamics(q, v, a)
        worst = max(worst, _close(robot.forward_dynamics(q, v, tau), a, 1e-9))
        worst = max(worst, _close(robot.inverse_dynamics(q, v, a), tau))
    print(f"{which}: largest relative deviation {worst:.2e}")


def test_plain_pinocchio_default_gravity_matches_closed_form():
    """The URDF alone, loaded with pinocchio.buildModelFromUrdf, gives the closed form."""
    model = pin.buildModelFromUrdf("urdf/two_link_arm.urdf")
    data = model.createData()
    exact = PointMassArm()
    assert np.allclose(model.gravity.linear, [0, 0, -9.81])
    for q, v, _ in zip(*_states(2, 50), strict=True):
        _close(pin.crba(model, data, q), exact.mass_matrix(q))
        _close(pin.nonLinearEffects(model, data, q, v), exact.coriolis(q, v) + exact.gravity(q))
        _close(pin.computeGeneralizedGravity(model, data, q), exact.gravity(q))


@pytest.mark.parametrize("exact", [PointMassArm(), PlanarArm(), PlanarArm((0.3, 0.2, 0.1, 0.05))])
def test_closed_form_satisfies_lagrange(exact):
    """C(q, v) v = Mdot v - 1/2 d/dq (v' M v), with Mdot and d/dq by central differences;
    g = dP/dq for the potential energy of eq. (2.6)/(2.13)."""
    h = 1e-6
    for q, v, _ in zip(*_states(3, 30), strict=True):
        dM = [(exact.mass_matrix(q + h * e) - exact.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(2)]
        Mdot = dM[0] * v[0] + dM[1] * v[1]
        expected = Mdot @ v - 0.5 * np.array([v @ dM[i] @ v for i in range(2)])
        assert np.allclose(exact.coriolis(q, v), expected, atol=1e-7)
    if isinstance(exact, PointMassArm):
        m1, m2, l1, l2, g = exact.m1, exact.m2, exact.l1, exact.l2, exact.g

        def potential(q):
            return m1 * g * l1 * np.sin(q[0]) + m2 * g * (l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1]))

        for q, _, _ in zip(*_states(4, 30), strict=True):
            grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(2)]
            assert np.allclose(exact.gravity(q), grad, atol=1e-7)


def test_planar_regressor_is_linear_form_of_dynamics():
    arm = PlanarArm((0.3, 0.2, 0.1, 0.05))
    for q, v, a in zip(*_states(5, 30), strict=True):
        assert np.allclose(arm.regressor(q, v, a) @ np.array(arm.p), arm.inverse_dynamics(q, v, a), atol=1e-12)


def test_point_mass_arm_needs_no_artificial_inertia(two_link):
    """The URDF's rotational inertias are exactly zero, so M is untouched (issue 2's 1e-12 bound holds trivially)."""
    for j in (1, 2):
        assert np.all(two_link.model.inertias[j].inertia == 0)
