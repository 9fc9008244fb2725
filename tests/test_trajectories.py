"""Trajectories: values of the dissertation's formulas and derivatives by finite differences.

Tolerance: central differences with h = 1e-5 s agree to 1e-7 (rad/s, rad/s^2).
"""

import numpy as np
import pytest

from tarek.blocks import trajectories as tr

PROFILES = [
    tr.Difficult(),
    tr.simple_trajectory(),
    tr.Quintic(0.2, -0.4, 1.5, t0=0.5),
    tr.Fourier(0.3, sin=(0.2, 0.05), cos=(0.1, -0.02), offset=0.3),
    tr.Constant(0.7),
]


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: type(p).__name__)
def test_derivatives_match_finite_differences(profile):
    t = np.linspace(0.01, 4.9, 300)
    t = t[np.min(np.abs(t[:, None] - np.array([0.5, 2.0, 3.0])), axis=1) > 1e-3]  # away from quintic knots
    h = 1e-5
    q, v, a = profile.evaluate(t)
    qp, vp, _ = profile.evaluate(t + h)
    qm, vm, _ = profile.evaluate(t - h)
    assert np.abs((qp - qm) / (2 * h) - v).max() < 1e-7
    assert np.abs((vp - vm) / (2 * h) - a).max() < 1e-7


def test_difficult_trajectory_is_eq_7_1():
    t = np.array([0.0, 1.0, np.pi])
    q, v, a = tr.Difficult().evaluate(t)
    expected = 15 + 5 * (np.cos(t) + np.cos(3 * t))
    assert np.allclose(np.rad2deg(q), expected, atol=1e-12)
    assert np.allclose(np.rad2deg(v), -5 * (np.sin(t) + 3 * np.sin(3 * t)), atol=1e-12)
    assert np.allclose(np.rad2deg(a), -5 * (np.cos(t) + 9 * np.cos(3 * t)), atol=1e-12)
    assert np.rad2deg(q[0]) == pytest.approx(25.0) and v[0] == 0


def test_simple_trajectory_goes_15_to_75_in_3_s_smoothly():
    q, v, a = tr.simple_trajectory().evaluate(np.array([0.0, 1.5, 3.0, 4.0]))
    assert np.allclose(np.rad2deg(q), [15, 45, 75, 75])
    assert np.allclose(v[[0, 2, 3]], 0) and np.allclose(a[[0, 2, 3]], 0)


def test_joint_trajectory_shapes_and_offsets():
    traj = tr.JointTrajectory([tr.Difficult(), tr.Constant(0.1)], offsets=[0.5, -0.1])
    q, v, a = traj(0.0)
    assert q.shape == (2,) and np.allclose(q, [np.deg2rad(25) + 0.5, 0.0])
    q, v, a = traj(np.linspace(0, 1, 11))
    assert q.shape == v.shape == a.shape == (11, 2)


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: type(p).__name__)
def test_one_float_time_gives_the_vectorized_values(profile):
    """The float path (math) and the array path (NumPy) share one formula; libm and NumPy round
    cos, sin and powers differently in the last bit, which the quintic's terms (up to 180 times
    the result) scale: 1e-14 of max(1, |value|)."""
    t = np.concatenate([np.linspace(-0.5, 5.0, 157), [0.5, 2.0, 3.0]])  # includes the quintic knots
    expected = np.array(profile.evaluate(t)).T
    got = np.array([profile.at(float(x)) for x in t])
    assert all(isinstance(value, float) for value in profile.at(1.3))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 * max(1.0, np.abs(expected).max()))
    traj = tr.JointTrajectory([profile, tr.Difficult()], offsets=[0.2, 0.0])
    rows = traj(t)
    for k in (0, 40, 157):
        for one, many in zip(traj(float(t[k])), rows, strict=True):
            np.testing.assert_allclose(one, many[k], rtol=0, atol=1e-14)


def test_symbolic_profiles_equal_the_numpy_formulas():
    """The CasADi form of every profile (runtime parameters) against NumPy, to 1e-14."""
    import casadi as ca

    from tarek.blocks import trajectories as tr

    trajectory = tr.JointTrajectory(
        [
            tr.Difficult(0.2, 0.1),
            tr.Quintic(0.1, 0.9, 1.5, 0.25),
            tr.Fourier(0.4, (0.1, -0.2), (0.05,), 0.3),
            tr.Constant(-0.4),
        ],
        [0.01, 0.02, 0.03, 0.04],
    )
    t, p = ca.SX.sym("t"), ca.SX.sym("p", trajectory.parameters().size)
    f = ca.Function("ref", [t, p], list(trajectory.symbolic(t, p)))
    for time in np.linspace(-0.5, 3.0, 37):
        for symbolic, numeric in zip(f(time, trajectory.parameters()), trajectory(float(time)), strict=True):
            assert np.abs(np.array(symbolic).ravel() - numeric).max() <= 1e-14
