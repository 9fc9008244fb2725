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


# ------------------------------------------------------- step, ramp, waypoints, chirp (issue 28)
TIMES, POSITIONS = (0.2, 1.0, 2.5, 3.0, 4.0), (0.1, 0.5, 0.5, -0.2, 0.3)
TRAPEZOID = tr.TrapezoidalWaypoints.within(TIMES, POSITIONS, max_velocity=2.0, max_acceleration=16.0)


def _trapezoid_knots(w):
    starts, ends = np.array(w.times[:-1]), np.array(w.times[1:])
    return [*w.times, *(starts + w.blend_times), *(ends - np.array(w.blend_times))]


#: each new profile with the times where its derivatives jump (finite differences skip them)
NEW = [
    (tr.Step(0.1, 0.6, 0.5, rise=0.8), [0.5, 1.3]),
    (tr.Step(0.1, -0.6, 1.0), [1.0]),
    (tr.Ramp(0.2, -0.3, 1.5, t0=0.5), [0.5, 2.0]),
    (tr.Waypoints(TIMES, POSITIONS), list(TIMES)),
    (TRAPEZOID, _trapezoid_knots(TRAPEZOID)),
    (tr.Chirp(0.2, 2.0, 3.0, 0.1, t0=0.5), [0.5, 3.5]),
    (tr.ExponentialChirp(2.0, 0.3, 3.0, 0.1, t0=1.0), [1.0, 4.0]),
]
NEW_IDS = ["step_rise", "step", "ramp", "waypoints", "trapezoidal", "chirp", "exponential_chirp"]


@pytest.mark.parametrize("profile, knots", NEW, ids=NEW_IDS)
def test_new_profiles_derivatives_match_finite_differences(profile, knots):
    """Central differences (h = 1e-5 s) 1e-7 from v and a wherever the profile is smooth (more
    than 1e-4 s from a knot); the chirps' fourth derivative (~2500 rad/s^4) keeps the error ~4e-8."""
    t = np.linspace(0.0, 5.0, 2001)
    t = t[np.min(np.abs(t[:, None] - np.asarray(knots)), axis=1) > 1e-4]
    h = 1e-5
    q, v, a = profile.evaluate(t)
    qp, vp, _ = profile.evaluate(t + h)
    qm, vm, _ = profile.evaluate(t - h)
    assert np.abs((qp - qm) / (2 * h) - v).max() < 1e-7
    assert np.abs((vp - vm) / (2 * h) - a).max() < 1e-7


@pytest.mark.parametrize("profile, knots", NEW, ids=NEW_IDS)
def test_new_profiles_float_time_and_casadi_equal_numpy(profile, knots):
    """The three paths of one formula: math (a float), NumPy and CasADi (runtime parameters),
    1e-14 of max(1, |value|) apart, at knots too."""
    import casadi as ca

    t = np.concatenate([np.linspace(-0.5, 5.0, 111), knots])
    expected = np.array(profile.evaluate(t)).T
    tolerance = 1e-14 * max(1.0, np.abs(expected).max())
    np.testing.assert_allclose([profile.at(float(x)) for x in t], expected, rtol=0, atol=tolerance)
    time, p = ca.SX.sym("t"), ca.SX.sym("p", profile.parameters().size)
    f = ca.Function("ref", [time, p], list(profile.symbolic(time, p)))
    symbolic = np.array([[float(x) for x in f(x, profile.parameters())] for x in t])
    np.testing.assert_allclose(symbolic, expected, rtol=0, atol=tolerance)


def test_a_step_jumps_at_its_time_with_zero_derivatives_and_a_rise_is_the_quintic():
    q, v, a = tr.Step(0.1, 0.6, 0.5).evaluate(np.array([0.0, 0.4999, 0.5, 2.0]))
    assert list(q) == [0.1, 0.1, 0.6, 0.6] and not v.any() and not a.any()
    t = np.linspace(0, 2, 201)
    smooth, quintic = tr.Step(0.1, 0.6, 0.5, rise=0.8).evaluate(t), tr.Quintic(0.1, 0.6, 0.8, 0.5).evaluate(t)
    np.testing.assert_allclose(np.array(smooth), np.array(quintic), rtol=0, atol=1e-15)


def test_a_ramp_moves_at_its_velocity_then_holds():
    q, v, a = tr.Ramp(0.2, -0.3, 1.5, t0=0.5).evaluate(np.array([0.0, 0.5, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(q, [0.2, 0.2, 0.05, -0.25, -0.25], atol=1e-15)
    assert list(v) == [0.0, -0.3, -0.3, 0.0, 0.0] and not a.any()


@pytest.mark.parametrize("profile", [tr.Waypoints(TIMES, POSITIONS), TRAPEZOID], ids=["quintic", "trapezoidal"])
def test_waypoints_pass_every_waypoint_at_rest_and_are_continuous(profile):
    """At each time the position is the waypoint's (1e-12 rad) with zero velocity; across every
    knot (waypoints and the trapezoids' blend ends) q and v change by no more than the largest
    speed and acceleration times the 2e-9 s step across it (plus 1e-12)."""
    q, v, _ = profile.evaluate(np.array(TIMES))
    np.testing.assert_allclose(q, POSITIONS, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, 0.0, rtol=0, atol=1e-12)
    knots = np.array(_trapezoid_knots(TRAPEZOID) if profile is TRAPEZOID else TIMES)
    before, after = profile.evaluate(knots - 1e-9), profile.evaluate(knots + 1e-9)
    _, v_all, a_all = profile.evaluate(np.linspace(0, 5, 50001))
    assert np.abs(after[0] - before[0]).max() <= 2e-9 * np.abs(v_all).max() + 1e-12
    assert np.abs(after[1] - before[1]).max() <= 2e-9 * np.abs(a_all).max() + 1e-12
    q_end, _, _ = profile.evaluate(np.array([-1.0, 10.0]))
    assert list(q_end) == pytest.approx([POSITIONS[0], POSITIONS[-1]], abs=1e-12)


def test_trapezoids_stay_within_their_limits_and_reach_them_when_the_time_is_the_shortest():
    """Sampled every 0.1 ms: |v| <= v_max and |a| <= a_max (1e-12 relative). A move given exactly
    its shortest time (D / v + v / a when it reaches full speed, 2 sqrt(D / a) when it does not)
    peaks at v_max, or at sqrt(a D) (1e-9); 1 % less time is refused, naming the move."""
    _, v, a = TRAPEZOID.evaluate(np.linspace(0, 5, 50001))
    assert np.abs(v).max() <= 2.0 * (1 + 1e-12) and np.abs(a).max() <= 16.0 * (1 + 1e-12)
    assert np.abs(a).max() == 16.0  # every moving segment accelerates at the limit
    for distance, shortest, peak in ((2.0, 2.0 / 1.5 + 1.5 / 4.0, 1.5), (0.25, 2 * np.sqrt(0.25 / 4.0), 1.0)):
        w = tr.TrapezoidalWaypoints.within((0.0, shortest), (0.0, -distance), 1.5, 4.0)
        _, v, _ = w.evaluate(np.linspace(0, shortest, 200001))
        assert np.abs(v).max() == pytest.approx(peak, rel=1e-9)
        with pytest.raises(tr.ModelError, match=r"waypoint move 1 .* needs at least"):
            tr.TrapezoidalWaypoints.within((0.0, 0.99 * shortest), (0.0, -distance), 1.5, 4.0)


@pytest.mark.parametrize("sweep", ["linear", "logarithmic"])
def test_chirps_are_scipys_and_their_zero_crossings_follow_the_instantaneous_frequency(sweep):
    """Against scipy.signal.chirp (sin = cos(phi - 90 deg); scipy's 'logarithmic' is f0 (f1 / f0)^(t / T)),
    1e-12 rad; and half-periods between consecutive zero crossings are 1 / (2 f) at their middle
    (f = f0 + (f1 - f0) tau / T, or f0 (f1 / f0)^(tau / T)) within 1 %."""
    from scipy.signal import chirp

    f0, f1, T, A, t0 = 0.5, 8.0, 4.0, 0.2, 0.5
    profile = (tr.Chirp if sweep == "linear" else tr.ExponentialChirp)(f0, f1, T, A, t0)
    t = np.linspace(t0, t0 + T, 400001)
    q, _, _ = profile.evaluate(t)
    np.testing.assert_allclose(q, A * chirp(t - t0, f0, T, f1, method=sweep, phi=-90), rtol=0, atol=1e-12)
    k = np.flatnonzero(np.sign(q[1:]) != np.sign(q[:-1]))[1:]  # the crossings after the start
    crossings = t[k] - q[k] * (t[k + 1] - t[k]) / (q[k + 1] - q[k])
    middle = 0.5 * (crossings[1:] + crossings[:-1]) - t0
    f = f0 + (f1 - f0) * middle / T if sweep == "linear" else f0 * (f1 / f0) ** (middle / T)
    np.testing.assert_allclose(np.diff(crossings), 1 / (2 * f), rtol=1e-2)


@pytest.mark.parametrize(
    "profile",
    [
        "{type: step, initial_deg: 5, final_deg: 25, time_s: 0.1005, rise_s: 0.1}",
        "{type: step, final_deg: -10, time_s: 0.1005}",
        "{type: ramp, start_deg: 5, velocity_deg_s: 40, start_time_s: 0.05, end_deg: 13}",
        "{type: waypoints, times_s: [0, 0.1, 0.25], positions_deg: [0, 10, -5]}",
        "{type: waypoints, times_s: [0, 0.1, 0.25], positions_deg: [0, 10, -5], blend: trapezoidal, "
        "max_acceleration_deg_s2: 8000}",
        "{type: chirp, start_frequency_hz: 1, end_frequency_hz: 20, duration_s: 0.2, amplitude_deg: 2}",
        "{type: chirp, start_frequency_hz: 1, end_frequency_hz: 20, duration_s: 0.2, amplitude_deg: 2, "
        "start_time_s: 0.02, sweep: exponential}",
    ],
    ids=["step_rise", "step", "ramp", "waypoints", "trapezoidal", "chirp", "exponential_chirp"],
)
def test_a_compiled_closed_loop_tracks_each_new_profile_as_numpy_evaluates_it(profile):
    """A compiled run of the two-link arm: the q_ref and v_ref the generated C computed (a_ref is
    not recorded) equal the NumPy formulas at the recorded times (1e-12), offsets added, and the
    run ends ok."""
    from tarek.config.build import load_experiment

    experiment = load_experiment(
        "two_link_step_waypoints", ["duration=0.3", f"trajectory={profile[:-1]}, offset_deg: [3, -2]}}"]
    )
    result = experiment.run()
    assert result.status == "ok" and result.backend == "compiled"
    expected = experiment.pipeline.trajectory(result.t)
    for name, values in zip(("q_ref", "v_ref"), expected[:2], strict=True):
        assert np.abs(getattr(result, name) - values).max() <= 1e-12 * max(1.0, np.abs(values).max()), name
    assert expected[0][0, 0] - expected[0][0, 1] == pytest.approx(np.deg2rad(3 + 2), abs=1e-15)


@pytest.mark.parametrize(
    "sets, message",
    [
        (
            ["trajectory={type: chirp, start_frequency_hz: 1, end_frequency_hz: 600, duration_s: 1, amplitude_deg: 1}"],
            "its highest frequency, 600 Hz, is not below half the control rate",
        ),
        (
            ["trajectory.1.times_s=[0, 1, 2, 2.2]"],
            r"trajectory.1: waypoint move 3 \(2 s to 2.2 s, -75 deg\) takes 0.2 s, but within 573 deg/s and "
            r"500 deg/s\^2 it needs at least 0.7746 s: give it more time or raise the limits",
        ),
        (
            ["trajectory.1.max_acceleration_deg_s2=1e6", "trajectory.1.times_s=[0, 1, 2, 2.1]"],
            r"waypoint move 3 .* within 573 deg/s .* \(the velocity limit is joint joint2's in the URDF\)",
        ),
        (["trajectory.1.blend=trapezoidal", "trajectory.1.max_acceleration_deg_s2=null"], "need max_acceleration"),
        (["trajectory.1.times_s=[0, 2, 1, 3]"], "must be >= 0 and increasing"),
        (["trajectory={type: ramp, velocity_deg_s: -1, end_deg: 10}"], "never reaches end_deg = 10"),
        (["trajectory={type: ramp, velocity_deg_s: 1}"], "one of duration_s and end_deg"),
        (
            [
                "trajectory={type: chirp, start_frequency_hz: 0, end_frequency_hz: 2, duration_s: 1, amplitude_deg: 1, "
                "sweep: exponential}"
            ],
            "an exponential chirp needs start_frequency_hz > 0",
        ),
    ],
    ids=["nyquist", "too_little_time", "urdf_velocity", "no_acceleration", "times", "ramp_sign", "ramp_end", "expo"],
)
def test_bad_references_are_config_errors_that_say_what_to_change(sets, message):
    from tarek.config.build import load_experiment
    from tarek.errors import ConfigError

    with pytest.raises(ConfigError, match=message):
        load_experiment("two_link_step_waypoints", sets)


def test_one_trapezoidal_profile_for_every_joint_cruises_within_the_lowest_urdf_limit():
    """The UR5's URDF allows 180.5 deg/s on its first three joints and 183.3 deg/s on the wrist:
    90 deg in 0.4945 s needs ~182 deg/s (accelerating at 1e5 deg/s^2), refused for every joint
    by the lowest limit, named; on a wrist joint alone it is within its own limit."""
    from tarek.config.build import load_experiment
    from tarek.errors import ConfigError

    move = (
        "type: waypoints, times_s: [0, 0.4945], positions_deg: [0, 90], blend: trapezoidal, "
        "max_acceleration_deg_s2: 1e5"
    )
    with pytest.raises(ConfigError, match=r"within 180.5 deg/s .*joint shoulder_pan_joint's in the URDF"):
        load_experiment("generic_pid", ["robot=ur5", f"trajectory={{{move}}}"])
    still = "{type: constant}"
    per_joint = f"trajectory=[{', '.join([still] * 5)}, {{{move}}}]"
    experiment = load_experiment("generic_pid", ["robot=ur5", per_joint])
    _, v, _ = experiment.pipeline.trajectory(np.linspace(0, 0.5, 5001))
    assert 180.5 < np.rad2deg(np.abs(v[:, 5]).max()) < 183.3
