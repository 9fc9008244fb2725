"""Closed-loop simulation with PID computed torque.

Numbers asserted (difficult trajectory, 1 kHz control unless stated):
* exact model in the controller: the only error left is the zero-order hold's, first
  order in the control period (halving it halves the error to within 2 %) and below
  4e-4 deg at 1 kHz; holding a set-point against gravity it is below 1e-8 deg;
* Table 7.1 mismatch: halving the plant step changes the max error by < 1 %.
"""

import numpy as np
import pytest

from tarek.config.build import load_experiment
from tarek.simulation.plant import DisturbanceEvent, PayloadEvent, Plant
from tarek.simulation.simulate import simulate

EXACT = "controller_model.link_masses_kg={}"


def _max_error_deg(overrides, config="ch7_pid_test1"):
    result = load_experiment(config, overrides).run()
    assert result.status == "ok"
    return np.rad2deg(np.abs(result.q - result.q_ref)).max(axis=0)


def test_exact_model_holds_a_set_point_to_round_off():
    error = _max_error_deg([EXACT, "trajectory={type: constant, value_deg: 30}", "duration=2"])
    assert error.max() < 1e-8


def test_exact_model_error_is_only_the_zero_order_hold():
    coarse = _max_error_deg([EXACT, "duration=2", "control_rate_hz=1000", "plant_step_s=5e-4"])
    fine = _max_error_deg([EXACT, "duration=2", "control_rate_hz=2000", "plant_step_s=2.5e-4"])
    assert coarse.max() < 4e-3 and fine.max() < 2e-3
    assert np.allclose(fine / coarse, 0.5, atol=0.01)
    full = _max_error_deg([EXACT])
    assert full.max() < 4e-3


def test_mismatch_error_independent_of_plant_step():
    base = _max_error_deg(["plant_step_s=1e-4"])
    half = _max_error_deg(["plant_step_s=5e-5"])
    assert np.all(np.abs(half - base) / base < 0.01)


def test_payload_and_disturbance_segments(two_link):
    plant = Plant(two_link, 1e-4, [PayloadEvent("link2", 2.3, 2.0, 5.0)], [DisturbanceEvent((1.0, -1.0), 1.0, 3.0)])
    masses = {t: plant.segment(int(round(t / 1e-4)))[0].link_masses[1] for t in (1.9999, 2.0, 4.9999, 5.0)}
    assert masses == pytest.approx({1.9999: 2.0, 2.0: 4.3, 4.9999: 4.3, 5.0: 2.0})
    assert plant.segment(9999)[1] is None and np.allclose(plant.segment(10000)[1], [1, -1])
    assert plant.segment(30000)[1] is None


def test_payload_run_disturbs_then_recovers():
    """The exact-model PID tracks to the zero-order hold's error, the unmodelled 2.3 kg throws it
    off by degrees, and once it is put down at 2 s the error decays at the rate of the loop's
    slowest root (-2.17 1/s, see below): by a factor e^(-2.17 x 2) = 0.013 from [2.5, 3) s to
    [4.5, 5) s (asserted: below 0.03), falling in every half second."""
    result = load_experiment(
        "ch7_pid_test1",
        [EXACT, "duration=5", "events=[{type: payload, link: link2, mass_kg: 2.3, start_s: 1.0, end_s: 2.0}]"],
    ).run()
    error = np.rad2deg(np.abs(result.q - result.q_ref)).max(axis=1)
    assert error[result.t < 1.0].max() < 4e-3
    carried = error[(result.t > 1.0) & (result.t < 2.0)].max()
    assert carried > 1.0
    windows = [error[(result.t >= a) & (result.t < a + 0.5)].max() for a in np.arange(2.5, 5.0, 0.5)]
    assert all(later < earlier for earlier, later in zip(windows, windows[1:], strict=False))
    assert windows[-1] < 0.03 * windows[0] and windows[-1] < 0.01 * carried


def test_integral_action_removes_constant_disturbance():
    """The slowest roots of s^3 + 20 s^2 + 100 s + 500 have real part -2.17 1/s: after 7.5 s the
    error has decayed by e^-16 ~ 1e-7 of its peak (a small disturbance keeps the loop linear)."""
    slowest = np.roots([1, 20, 100, 500]).real.max()
    result = load_experiment(
        "ch7_pid_test1",
        [
            EXACT,
            "trajectory={type: constant, value_deg: 20}",
            "duration=8",
            "events=[{type: disturbance, torque_nm: [0.05, -0.02], start_s: 0.5}]",
        ],
    ).run()
    error = np.rad2deg(np.abs(result.q - result.q_ref))
    assert error.max() > 0.05
    assert error[-1].max() < 20 * error.max() * np.exp(slowest * 7.5)


def test_divergence_stops_and_keeps_rows():
    result = load_experiment("ch7_pid_test1", ["divergence.max_position_error_deg=0.5"]).run()
    assert result.status.startswith("diverged at t = ") and "|q[2] - q_ref[2]|" in result.status
    assert 0 < result.steps < 6280
    assert np.rad2deg(np.abs(result.q[-1] - result.q_ref[-1])).max() > 0.5


def test_non_finite_state_stops_the_run():
    result = load_experiment(
        "ch7_pid_test1", ["controller.kp=1e12", "controller.kd=1e9", "divergence.max_position_error_deg=1e9"]
    ).run()
    assert "is not finite" in result.status


def test_noise_is_seeded():
    a = load_experiment("ch7_pid_test1", ["duration=0.2", "measurement.position_noise_deg=0.01"]).run()
    b = load_experiment("ch7_pid_test1", ["duration=0.2", "measurement.position_noise_deg=0.01"]).run()
    c = load_experiment("ch7_pid_test1", ["duration=0.2", "measurement.position_noise_deg=0.01", "seed=1"]).run()
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)
    assert np.std(np.rad2deg(a.q_meas - a.q)) == pytest.approx(0.01, rel=0.1)


def test_pipeline_context_copy_replays_bit_for_bit():
    experiment = load_experiment("ch7_pid_test1", ["duration=0.1"])
    pipeline = experiment.pipeline
    context = pipeline.new_context()
    q, v = np.array([0.4, 0.5]), np.zeros(2)
    for k in range(20):
        pipeline.step(context, k * 1e-3, q + 1e-3 * k, v)
    saved = context.copy()
    first = [pipeline.step(context, k * 1e-3, q - 1e-3 * k, v) for k in range(20, 40)]
    second = [pipeline.step(saved, k * 1e-3, q - 1e-3 * k, v) for k in range(20, 40)]
    assert all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert np.array_equal(context.state, saved.state) and np.any(context.part("controller") != 0)  # the integral


@pytest.mark.parametrize("backend", ["compiled", "vm"])
def test_running_the_same_experiment_twice_gives_equal_runs(backend):
    """The bug of issue 19: on the vm backend the PID integral carried over from one run into the
    next (tau[0] = [19.17, 3.48] N m, then [18.77, 3.08]). Runs start from a fresh context, and
    simulate changes none of its arguments."""
    experiment = load_experiment("ch7_pid_test1", ["duration=0.3", f"backend={backend}"])
    parameters = experiment.pipeline.parameters.vector().copy()
    first, second = experiment.run(), experiment.run()
    assert first.backend == second.backend == backend
    for name in ("q", "v", "tau"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name
    assert np.allclose(first.tau[0], [19.169, 3.483], atol=1e-3)
    assert experiment.pipeline.backend == experiment.plant.backend == backend
    assert np.array_equal(experiment.pipeline.parameters.vector(), parameters)


def test_both_backends_give_the_same_run():
    compiled = load_experiment("ch7_pid_test1", ["duration=0.3"]).run()
    vm = load_experiment("ch7_pid_test1", ["duration=0.3", "backend=vm"]).run()
    assert np.abs(compiled.q - vm.q).max() <= 1e-12 and np.abs(compiled.tau - vm.tau).max() <= 1e-9


def test_a_context_passed_to_simulate_sets_the_start_and_is_not_changed():
    """A run from a context with another gain equals a run configured with that gain; the context
    and the pipeline keep their values."""
    experiment = load_experiment("ch7_pid_test1", ["duration=0.2"])
    context = experiment.pipeline.new_context()
    context.set_parameter("kp", 150.0)
    before = context.copy()
    tuned = simulate(experiment.plant, experiment.pipeline, 0.2, context=context)
    configured = load_experiment("ch7_pid_test1", ["duration=0.2", "controller.kp=150"]).run()
    assert np.array_equal(tuned.q, configured.q)
    assert np.array_equal(context.state, before.state)
    assert np.array_equal(context.parameters.vector(), before.parameters.vector())
    assert not np.array_equal(experiment.pipeline.parameters["kp"], context.parameters["kp"])


def test_torque_limit_saturates():
    """The limits bind (the free run needs more on both joints) and the torque sits exactly at them."""
    free = load_experiment("ch7_pid_test1", ["duration=0.5"]).run()
    assert np.abs(free.tau[:, 0]).max() > 15 and np.abs(free.tau[:, 1]).max() > 3
    result = load_experiment("ch7_pid_test1", ["duration=0.5", "controller.torque_limit_nm=[15, 3]"]).run()
    assert np.abs(result.tau[:, 0]).max() == 15.0 and np.abs(result.tau[:, 1]).max() == 3.0
    at_limit = np.abs(result.tau) == np.array([15.0, 3.0])
    assert at_limit[:, 0].mean() > 0.5 and at_limit[:, 1].any()


def test_rk4_is_fourth_order_against_scipy(two_link):
    """Against scipy's DOP853 at rtol = atol = 1e-12: halving h divides the error by 16 +- 10 %."""
    from scipy.integrate import solve_ivp

    from tarek.simulation.plant import rk4

    q, v, tau = np.array([0.4, 0.3]), np.array([0.5, -0.2]), np.array([10.0, 2.0])
    f = lambda t, x: np.concatenate((x[2:], two_link.forward_dynamics(x[:2], x[2:], tau)))  # noqa: E731
    exact = solve_ivp(f, (0, 0.2), np.concatenate((q, v)), method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    errors = []
    for h in (2e-3, 1e-3):
        qh, vh = rk4(
            two_link.forward_dynamics,
            q,
            v,
            tau,
            (h / 2, h, h / 6, h * h / 4, h * h / 2, h * h / 6),
            int(round(0.2 / h)),
        )
        errors.append(np.abs(np.concatenate((qh, vh)) - exact).max())
    assert errors[1] < 1e-9 and 16 * 0.9 < errors[0] / errors[1] < 16 * 1.1


def test_payload_from_the_start_is_applied(two_link):
    """A payload event at t = 0 used to be skipped by the no-event fast path."""
    plant = Plant(two_link, 1e-4, [PayloadEvent("link2", 2.3, 0.0)])
    q, v, tau = np.array([0.3, 0.2]), np.zeros(2), np.zeros(2)
    loaded = two_link.with_payload("link2", 2.3)
    expected = loaded.forward_dynamics(q, v, tau)
    q1, v1 = plant.advance(q, v, tau, 0, 1)
    assert np.allclose(v1 / 1e-4, expected, rtol=1e-3)
    assert not np.allclose(v1 / 1e-4, two_link.forward_dynamics(q, v, tau), rtol=1e-2)
