"""Step-response metrics (tarek/outputs/step_response.py) against closed-form responses, and in
the summary of a compiled run.

Closed forms: a first-order response 1 - exp(-t / tau) rises 10-90 % in tau ln 9 = 2.197 tau and
settles into 2 % at tau ln 50 = 3.912 tau; a second-order one (damping zeta, natural frequency w)
overshoots by exp(-zeta pi / sqrt(1 - zeta^2)), its crossings found by brentq on the formula.
Sampled at 1 kHz: a crossing interpolated linearly between samples is off by about dt^2 |y''| /
(8 |y'|) <= 2.5e-6 s here, hence 1e-5 s; the sampled peak is below the true one by at most
|y''| dt^2 / 8 <= w^2 dt^2 / 8 = 1.8e-5 of the move (w = 12 rad/s), hence 2e-3 percentage points.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from tarek.config.build import load_experiment
from tarek.outputs.metrics import summarize
from tarek.outputs.step_response import overshoot_percent, rise_time, settling_time, steady_state_error

DT = 1e-3


def _second_order(t, zeta, w):
    wd = w * np.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))


def _crossing(level, low, high, zeta, w):
    return brentq(lambda s: _second_order(s, zeta, w) - level, low, high, xtol=1e-13)


def _rise(zeta, w):
    """The closed form's 10-90 % rise time (both crossings before the first peak)."""
    peak = np.pi / (w * np.sqrt(1 - zeta**2))
    return _crossing(0.9, 0, peak, zeta, w) - _crossing(0.1, 0, peak, zeta, w)


def _settling(zeta, w, end=4.0):
    """The closed form's last exit from the 2 % band, bracketed on a 1e-5 s grid."""
    fine = np.linspace(0, end, int(end * 1e5) + 1)
    outside = np.flatnonzero(np.abs(_second_order(fine, zeta, w) - 1) > 0.02)[-1]
    level = 1 + 0.02 * np.sign(_second_order(fine[outside], zeta, w) - 1)
    return _crossing(level, fine[outside], fine[outside + 1], zeta, w)


@pytest.mark.parametrize("start, target", [(0.0, 1.0), (10.0, -20.0)])
def test_a_first_order_response_rises_in_2_197_tau_and_settles_in_3_912_tau(start, target):
    tau, t0 = 0.05, 0.3
    t = t0 + np.arange(0, 1.0, DT)
    y = start + (target - start) * (1 - np.exp(-(t - t0) / tau))
    assert rise_time(t, y, start, target) == pytest.approx(tau * np.log(9), abs=1e-5)
    assert np.log(9) == pytest.approx(2.197, abs=5e-4)
    assert settling_time(t, y, t0, start, target) == pytest.approx(tau * np.log(50), abs=1e-5)
    assert overshoot_percent(y, start, target) == 0.0


def test_the_steady_state_error_is_the_mean_error_over_the_last_tenth():
    """A first-order response (tau = 0.02 s) with DC gain 0.99 to a 20 deg step: over the last
    10 % of 1 s the exponential has decayed to e^-45, so the mean error is (0.99 - 1) 20 deg to 1e-9."""
    t = np.arange(0, 1.0 + DT / 2, DT)
    y = 20 * 0.99 * (1 - np.exp(-t / 0.02))
    assert steady_state_error(t, y, 0.0, 20.0) == pytest.approx(-0.2, abs=1e-9)
    assert steady_state_error(t, y + 0.5, 0.0, 20.0) == pytest.approx(0.3, abs=1e-9)


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_a_second_order_response_overshoots_by_exp_minus_zeta_pi_over_sqrt_1_minus_zeta2(zeta):
    w, t0 = 12.0, 0.5
    t = t0 + np.arange(0, 4.0, DT)
    y = 5 + 10 * _second_order(t - t0, zeta, w)
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert overshoot_percent(y, 5, 15) == pytest.approx(expected, abs=2e-3)
    assert rise_time(t, y, 5, 15) == pytest.approx(_rise(zeta, w), abs=1e-5)
    assert settling_time(t, y, t0, 5, 15) == pytest.approx(_settling(zeta, w), abs=1e-5)


def test_a_response_that_never_gets_there_has_no_rise_or_settling_time():
    t = np.arange(0, 1, DT)
    y = 0.5 * (1 - np.exp(-t / 0.05))  # half way only
    assert rise_time(t, y, 0.0, 1.0) is None and settling_time(t, y, 0.0, 0.0, 1.0) is None
    assert settling_time(t, np.ones_like(t), 0.0, 0.0, 1.0) == 0.0  # already there


def test_a_pd_step_response_of_the_compiled_loop_is_the_textbook_second_order_one():
    """Computed torque with the exact model and kp = w^2, kd = 2 zeta w, ki = 0 makes the error
    e'' + kd e' + kp e = 0: a raw step of q_ref answers like the closed form (zeta = 0.3, w = 10
    rad/s: overshoot 37.2 %). The 1 kHz zero-order hold delays the loop by ~T/2, which the
    tolerances take: 1.5 points of overshoot, 3 % of the rise and settling times; the steady-state
    error (exact model: no integral needed) is within the closed form's envelope
    20 deg exp(-zeta w t) / sqrt(1 - zeta^2) at the start of the last 10 %, times 2 for the delay."""
    zeta, w = 0.3, 10.0
    sets = [
        "duration=6",
        f"controller={{type: pid, kp: {w**2}, kd: {2 * zeta * w}, ki: 0}}",
        "controller_model={}",
        "trajectory=[{type: step, final_deg: 20, time_s: 0.2505}, {type: constant, value_deg: 10}]",
    ]
    experiment = load_experiment("two_link_step_waypoints", sets)
    result = experiment.run()
    summary = summarize(result, experiment)
    response = summary.step_response
    assert response is not None and response.step_time_s == [0.2505, None]
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert response.step_overshoot_percent[0] == pytest.approx(expected, abs=1.5)
    assert response.step_rise_time_s[0] == pytest.approx(_rise(zeta, w), rel=0.03)
    assert response.step_settling_time_s[0] == pytest.approx(_settling(zeta, w), rel=0.03)
    envelope = 20 * np.exp(-zeta * w * 0.9 * (6 - 0.2505)) / np.sqrt(1 - zeta**2)
    assert abs(response.step_steady_state_error_deg[0]) <= 2 * envelope
    assert all(getattr(response, name)[1] is None for name in ("step_rise_time_s", "step_overshoot_percent"))
    data = summary.to_dict()
    assert data["step_overshoot_percent"] == response.step_overshoot_percent
    assert type(summary).from_dict(data).to_dict() == data


def test_references_without_a_step_have_no_step_response_section():
    experiment = load_experiment("ch7_pid_test1", ["duration=0.1"])
    summary = summarize(experiment.run(), experiment)
    assert summary.step_response is None
    assert not any(key.startswith("step_") for key in summary.to_dict())


def test_moves_the_run_does_not_reach_or_gone_non_finite_have_no_metrics():
    experiment = load_experiment("two_link_step_waypoints", ["duration=2.5"])
    result = experiment.run()
    response = summarize(result, experiment).step_response
    assert response is not None and response.step_time_s == [0.5, 2.0]
    assert response.step_overshoot_percent[0] > 0 and response.step_overshoot_percent[1] is not None
    result.q[-1, 1] = np.nan
    response = summarize(result, experiment).step_response
    assert response is not None and response.step_overshoot_percent[1] is None
    short = load_experiment("two_link_step_waypoints", ["duration=0.5"])
    response = summarize(short.run(), short).step_response
    assert response is not None and response.step_time_s == [None, None]  # 0.5 s: the step's sample is not run
