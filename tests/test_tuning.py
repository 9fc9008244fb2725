"""Tuning rules (tarek/control/tuning.py) against hand computations and the sampled loops.

Asserted numbers:
* PID: the roots of s^3 + Kd s^2 + Kp s + Ki (numpy.roots) are the placed poles -omega and
  -zeta omega +- j omega sqrt(1 - zeta^2) (1e-6 relative); at the control rate's bound the sampled
  loop (exact model, zero-order hold, the PID's backward-rectangle integral) is stable and its
  response to an initial error stays within 0.25 of the continuous design's, for zeta from 0.5 to 3;
* pd_gravity: Kp = M omega^2, Kd = 2 zeta omega M give M s^2 + Kd s + Kp with natural frequency
  omega and damping zeta (1e-9); the fastest pole of the lightest inertia is the closed form's
  (numpy.roots, 1e-9); the sampled loop with the full M(q) of the two-link arm and of the UR5 at
  the region's positions is stable;
* the noise bound: at a noise-limited bandwidth the noise torque M (Kp sigma_q + Kd sigma_v) is 5 %
  of the URDF effort (1e-9 relative);
* SMC/SMFC: the characteristic polynomial of the sampled error dynamics inside the layer is the
  closed form (numpy.poly, 1e-12), and chatter_free equals "both eigenvalues real in [0, 1)" on a
  grid; the rates of a designed controller rebuilt from its bounds equal its required_rate_hz (1e-9
  relative), and a controller redesigned with the tuned lambda, n needs the rate the rules predicted
  (1e-9); the tuned layers meet the rate, the noise and the slope conditions, and are the smallest
  that do (1e-3 narrower fails one).
"""

import numpy as np
import pytest
import scipy.linalg

from tarek.config.build import load_experiment
from tarek.control import tuning
from tarek.control.bounds import operating_region
from tarek.control.tuning import (
    KAPPA_T,
    LAMBDA_T,
    NOISE_LAYERS,
    NOISE_TORQUE_SHARE,
    RATE_FACTOR,
    LayerRates,
    chatter_free,
    pd_gravity_gains,
    pid_gains,
)
from tarek.dynamics.model import RobotModel


def _pid_sampled(kp, kd, ki, T):
    """The PID's error loop sampled every T (state e, e_dot, the integral before this sample)."""
    A = np.zeros((3, 3))
    for i, x in enumerate(np.eye(3)):
        e, de, integral = x
        integral = integral + T * e
        a = -(kp * e + kd * de + ki * integral)
        A[:, i] = [e + T * de + T * T / 2 * a, de + T * a, integral]
    return A


@pytest.mark.parametrize("zeta", [0.5, 0.7, 1.5])
def test_pid_gains_place_the_poles(zeta):
    omega = 37.0
    kp, kd, ki = pid_gains(omega, zeta)
    roots = np.sort_complex(np.roots([1.0, kd, kp, ki]))
    if zeta < 1:
        pair = omega * (-zeta + np.array([-1j, 1j]) * np.sqrt(1 - zeta**2))
    else:
        pair = omega * (-zeta + np.array([-1, 1]) * np.sqrt(zeta**2 - 1))
    expected = np.sort_complex(np.concatenate([[-omega], pair]).astype(complex))
    np.testing.assert_allclose(roots, expected, rtol=1e-6)
    assert ki < kd * kp  # eq. 3.30


def _deviation(A, Ac, T, steps=4000):
    x = y = np.array([1.0, 0.0, 0.0])
    Ad = scipy.linalg.expm(Ac * T)
    worst = 0.0
    for _ in range(steps):
        worst = max(worst, abs(x[0] - y[0]))
        x, y = A @ x, Ad @ y
    return worst


@pytest.mark.parametrize("zeta", [0.5, 0.7, 1.0, 1.5, 3.0])
def test_pid_at_the_rate_bound_is_a_faithful_sampled_loop(zeta, two_link):
    rate = 1000.0
    region = operating_region(_still(two_link.n), 1.0)
    tuned = tuning.tune_pid(two_link, region, rate, 0.0, 0.0, damping=zeta)
    assert tuned.limited_by == ["control rate"] * 2
    kp, kd, ki = (tuned.gains[k][0] for k in ("kp", "kd", "ki"))
    fastest = max(abs(np.roots([1.0, kd, kp, ki])))
    assert fastest == pytest.approx(2 * np.pi * rate / RATE_FACTOR, rel=1e-4)  # a triple root at zeta = 1: eps^(1/3)
    T = 1 / rate
    A = _pid_sampled(kp, kd, ki, T)
    assert np.abs(np.linalg.eigvals(A)).max() < 1.0
    Ac = np.array([[0, 1, 0], [-kp, -kd, -ki], [1, 0, 0]])
    assert _deviation(A, Ac, T) <= 0.25


class _Still:
    """A motion that stays at one pose (the region is one position, speeds zero)."""

    def __init__(self, n, q=None):
        self.q = np.zeros(n) if q is None else np.asarray(q, float)

    def __call__(self, t):
        t = np.atleast_1d(t)
        z = np.zeros((t.size, self.q.size))
        return self.q + z, z, z


def _still(n, q=None):
    return _Still(n, q)


@pytest.fixture(scope="module")
def two_link():
    return RobotModel.load("urdf/two_link_arm.urdf")


def test_pd_gravity_gains_give_the_designed_frequency_and_damping():
    M, omega, zeta = 0.8, 25.0, 0.9
    kp, kd = pd_gravity_gains(omega, zeta, M)
    assert np.sqrt(kp / M) == pytest.approx(omega, rel=1e-9)
    assert kd / (2 * np.sqrt(kp * M)) == pytest.approx(zeta, rel=1e-9)
    for ratio in (1.0, 2.0, 7.5):
        roots = np.roots([M / ratio, kd, kp])
        assert max(abs(roots)) == pytest.approx(omega * tuning._fastest_pole_factor(ratio, zeta), rel=1e-9)


def _pd_sampled(M, kp, kd, T):
    n = len(kp)
    Minv = np.linalg.inv(M)
    a = -Minv @ np.hstack([np.diag(kp), np.diag(kd)])  # e'' = -M^-1 (Kp e + Kd e') (at rest, exact gravity)
    top = np.hstack([np.eye(n), T * np.eye(n)]) + T * T / 2 * np.vstack([a[i] for i in range(n)])
    bottom = np.hstack([np.zeros((n, n)), np.eye(n)]) + T * a
    return np.vstack([top, bottom])


@pytest.mark.parametrize("robot", ["urdf/two_link_arm.urdf", "ur5"])
def test_pd_gravity_at_the_rate_bound_is_stable_over_the_region(robot):
    model = RobotModel.load(robot)
    rate = 500.0
    experiment_q = np.deg2rad(np.linspace(-60, 60, model.n))
    region = operating_region(_Swing(model.n, experiment_q), 5.0)
    tuned = tuning.tune_pd_gravity(model, region, rate, 0.0, 0.0)
    heaviest, lightest = tuning.inertia_bounds(model, region)
    kp, kd = tuned.gains["kp"], tuned.gains["kd"]
    np.testing.assert_allclose(kp, heaviest * (2 * np.pi * tuned.bandwidth_hz) ** 2, rtol=1e-12)
    for q in region.samples()[0][:50]:
        z = np.linalg.eigvals(_pd_sampled(model.mass_matrix(q), kp, kd, 1 / rate))
        assert np.abs(z).max() < 1.0
    assert np.all(tuned.bandwidth_hz < rate / RATE_FACTOR)  # lighter configurations make it faster


class _Swing:
    """A slow swing of +-30 deg around q0 (for an operating region)."""

    def __init__(self, n, q0):
        self.q0 = q0

    def __call__(self, t):
        t = np.atleast_1d(t)[:, None]
        w = 2 * np.pi * 0.2
        amp = np.deg2rad(30.0)
        return self.q0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)


def test_the_noise_bound_spends_five_percent_of_the_effort(two_link):
    region = operating_region(_still(2), 1.0)
    sigma_q, sigma_v = 1e-3, 0.05
    for tune in (tuning.tune_pid, tuning.tune_pd_gravity):
        tuned = tune(two_link, region, 1e6, sigma_q, sigma_v)
        assert tuned.limited_by == ["noise"] * 2
        heaviest, _ = tuning.inertia_bounds(two_link, region)
        kp, kd = tuned.gains["kp"], tuned.gains["kd"]
        scale = heaviest if tune is tuning.tune_pid else 1.0
        torque = scale * (kp * sigma_q + kd * sigma_v)
        np.testing.assert_allclose(torque, NOISE_TORQUE_SHARE * 200.0, rtol=1e-9)  # effort="200" in the URDF


def _layer_matrix(lam, kappa, T):
    """The sampled error (e, e') inside the layer of the ideal loop e'' = -lambda e' - kappa (lambda e + e')."""
    a = np.array([-kappa * lam, -(lam + kappa)])
    return np.array([[1, T], [0, 1]]) + np.outer([T * T / 2, T], a)


def test_the_layers_sampled_dynamics_are_the_closed_form():
    T = 1e-3
    for lam in np.linspace(1, 1500, 25):
        for kappa in np.linspace(1, 2500, 25):
            A = _layer_matrix(lam, kappa, T)
            a, b = lam * T, kappa * T
            np.testing.assert_allclose(
                np.poly(A), [1, -(2 - a - b - a * b / 2), 1 - a - b + a * b / 2], rtol=0, atol=1e-12
            )
            z = np.linalg.eigvals(A)
            real = np.all(np.abs(z.imag) <= 1e-9)
            inside = real and np.all((z.real >= -1e-12) & (z.real < 1))
            if abs(b - (1 - a) / (1 - a / 2)) > 1e-9:  # off the border itself
                assert bool(chatter_free(lam, kappa, T)) == inside, (lam, kappa, z)


@pytest.mark.parametrize("config", ["ch7_smc", "ch7_smfc"])
def test_the_rules_for_the_sliding_laws(config):
    experiment = load_experiment(config)
    controller = experiment.pipeline.controller
    rates = LayerRates.of(controller)
    np.testing.assert_allclose(
        rates.rate(controller.lam, controller.n_layer), controller.describe()["required_rate_hz"], rtol=1e-9
    )
    rate_hz, sigma_q, sigma_v = 1000.0, np.deg2rad(0.002), np.deg2rad(0.05)
    tuned = tuning.tune_sliding(rates, rate_hz, sigma_q, sigma_v, (controller.lam, controller.n_layer))
    lam, n = tuned.gains["lambda"], tuned.gains["n"]
    T = 1 / rate_hz
    kappa = tuned.required_rate_hz
    assert np.all(kappa * T <= KAPPA_T) and np.all(lam * T <= LAMBDA_T * (1 + 1e-12))
    floor = NOISE_LAYERS * (sigma_v + lam * sigma_q)
    assert np.all(n >= floor) and np.all(chatter_free(lam, kappa, T))
    np.testing.assert_allclose(tuned.error_bound, n / lam)
    for j in range(len(n)):
        narrower = n.copy()
        narrower[j] *= 1 - 1e-3
        assert narrower[j] < floor[j] or rates.rate(lam, narrower)[j] > KAPPA_T * rate_hz
    np.testing.assert_allclose(tuned.current_required_rate_hz, controller.describe()["required_rate_hz"], rtol=1e-9)
    given = [f"controller.lambda={lam.tolist()}", f"controller.n={n.tolist()}", f"control_rate_hz={rate_hz}"]
    if "k" in tuned.gains:
        given.append(f"controller.k={tuned.gains['k'].tolist()}")
    redesigned = load_experiment(config, given).pipeline.controller
    np.testing.assert_allclose(redesigned.describe()["required_rate_hz"], kappa, rtol=1e-9)


def test_the_rate_warning_says_which_layer_or_slope_would_do_per_joint():
    """ch7_smfc at 500 Hz: the warning names each joint's n (and lambda, where one exists) that would
    bring its rate to 500 1/s; the SMFC designed from the bounds with that n needs at most 500 1/s on
    that joint (1e-9), and with a 1 % narrower layer more."""
    from tarek.outputs.metrics import summarize

    experiment = load_experiment("ch7_smfc", ["duration=1.0", "control_rate_hz=500"])
    summary = summarize(experiment.run(), experiment)
    (warning,) = [w for w in summary.warnings if "below the rate the SMFC needs" in w]
    assert "raise control_rate_hz" in warning and "tarek tune" in warning
    controller = experiment.pipeline.controller
    wider, gentler = tuning.rate_fixes(LayerRates.of(controller), controller.lam, controller.n_layer, 500.0)
    required = np.array(controller.describe()["required_rate_hz"])
    for j in np.flatnonzero(required > 500):
        name = experiment.controller_model.joint_names[j]
        assert f"{name} n >= {wider[j]:.3g} rad/s" in warning
        for factor, fits in ((1.0, True), (0.99, False)):
            n = controller.n_layer.copy()
            n[j] = wider[j] * factor
            again = load_experiment("ch7_smfc", ["duration=1.0", "control_rate_hz=500", f"controller.n={n.tolist()}"])
            rate = again.pipeline.controller.describe()["required_rate_hz"][j]
            assert (rate <= 500 * (1 + 1e-9)) == fits, (j, factor, rate)
        if gentler[j] == gentler[j]:
            assert f"{name} lambda <= {gentler[j]:.3g} 1/s" in warning


def test_the_smc_is_designed_like_the_smfc_with_given_or_computed_gains():
    from tarek.control import SlidingModeController
    from tarek.errors import ModelError

    experiment = load_experiment("ch7_smc", ["duration=1.0"])
    built = experiment.pipeline.controller
    model = built.model
    given = SlidingModeController.designed(model, built.lam, built.n_layer, dt=1e-4, gains=(built.P, built.Q))
    assert np.array_equal(given.P, built.P) and np.array_equal(given.Q, built.Q)
    assert given.describe()["gains"] == "given" and built.describe()["gains"] == "computed"
    with pytest.raises(ModelError, match="give the gains"):
        SlidingModeController.designed(model, built.lam, built.n_layer, dt=1e-4)


def test_tarek_tune_prints_the_table_and_writes_a_config_that_runs(tmp_path, capsys):
    from tarek.apps.cli import main
    from tarek.config import load_config
    from tarek.outputs.metrics import summarize

    out = tmp_path / "tuned.yaml"
    assert main(["tune", "ch7_smfc", "--set", "control_rate_hz=1000", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "smfc gains for 1000 Hz control" in printed and "error bound n/lambda (deg)" in printed
    assert f"wrote {out}" in printed
    tuned, _ = load_config(out)
    original, _ = load_config("ch7_smfc", ["control_rate_hz=1000"])
    skip = {"controller", "description"}
    assert tuned.model_dump(exclude=skip) == original.model_dump(exclude=skip)
    assert tuned.controller.model_dump(exclude={"lam", "n"}) == original.controller.model_dump(exclude={"lam", "n"})
    experiment = load_experiment(out, ["duration=2.0"])
    result = experiment.run()
    summary = summarize(result, experiment)
    assert result.status == "ok" and summary.warnings == []
    controller = experiment.pipeline.controller
    assert np.all(np.array(controller.describe()["required_rate_hz"]) <= KAPPA_T * 1000 * (1 + 1e-5))
    s = result.signals["s"]
    inside = np.all(np.abs(s) <= controller.n_layer, axis=1)
    k = int(np.argmax(inside))
    assert inside.any() and np.all(inside[k:])
    assert np.all(np.abs(result.q - result.q_ref)[k:].max(axis=0) <= controller.n_layer / controller.lam)


def test_tarek_tune_of_a_pid_and_its_errors(tmp_path, capsys):
    from tarek.apps.cli import main

    out = tmp_path / "pid.yaml"
    assert main(["tune", "ch7_pid_test1", "--bandwidth-hz", "3", "--damping", "0.8", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "bandwidth given" in printed
    controller = load_experiment(out).pipeline.controller
    kp, kd, ki = pid_gains(2 * np.pi * 3.0, 0.8)
    np.testing.assert_allclose(controller.kp, kp, rtol=1e-5)
    np.testing.assert_allclose(controller.kd, kd, rtol=1e-5)
    np.testing.assert_allclose(controller.ki, ki, rtol=1e-5)
    assert main(["tune", "ch7_smfc", "--bandwidth-hz", "3"]) == 2
    assert "tarek: error:" in capsys.readouterr().err
    assert main(["tune", "ch7_pid_test1", "--damping", "0"]) == 2
    assert "damping ratio must be > 0" in capsys.readouterr().err


#: ch7_pid_test1 without its controller (extends would merge its kp, kd, ki into the block)
TWO_LINK = """robot: urdf/two_link_arm.urdf
duration: 6.28
control_rate_hz: 1000
trajectory: {type: difficult, center_deg: 15, amplitude_deg: 5}
controller_model: {link_masses_kg: {link1: 2.5, link2: 2.5}}
"""


def _auto(tmp_path, controller: str, extra: str = "") -> str:
    path = tmp_path / "auto.yaml"
    path.write_text(f"{TWO_LINK}{extra}controller:\n{controller}")
    return str(path)


def test_gains_auto_builds_the_gains_tarek_tune_proposes(tmp_path):
    """``controller.gains: auto`` (the gain keys left out) gives the controller tarek tune proposes for the
    same config; the measurement noise is part of the pipeline's key then (it sets the gains)."""
    from tarek.apps.tune import tune
    from tarek.config import load_config
    from tarek.config.build import pipeline_key

    noise = "measurement: {position_noise_deg: 0.01, velocity_noise_deg_s: 0.5}\n"
    cases = {
        "pid": "  type: pid\n  gains: auto\n",
        "pd_gravity": "  type: pd_gravity\n  gains: auto\n",
        "smfc": "  type: smfc\n  gains: auto\n  bounds: {mass_error_kg: {link1: 0.88, link2: 0.76}}\n",
        "smc": "  type: smc\n  gains: auto\n  k: [120, 70]\n  bounds: {mass_error_kg: {link1: 0.88, link2: 0.76}}\n",
    }
    for kind, block in cases.items():
        path = tmp_path / f"{kind}.yaml"
        path.write_text(f"{TWO_LINK}{noise}controller:\n{block}")
        controller = load_experiment(path).pipeline.controller
        if kind in ("pid", "pd_gravity"):
            explicit = path.read_text().replace("  gains: auto\n", "  kp: 1\n  kd: 1\n" + "  ki: 0\n" * (kind == "pid"))
        else:
            explicit = path.read_text().replace("  gains: auto\n", "  lambda: 10\n  n: 0.1\n")
        given = tmp_path / f"{kind}_given.yaml"
        given.write_text(explicit)
        config, file = load_config(given)
        proposed, _ = tune(config, file)
        for key, values in proposed.gains.items():
            attribute = {"lambda": "lam", "n": "n_layer", "k": "P"}.get(key, key)
            if key == "k":
                continue  # enters P; P is compared through the required rate below
            np.testing.assert_allclose(getattr(controller, attribute), values, rtol=1e-9, err_msg=f"{kind} {key}")
        if kind in ("smc", "smfc"):
            np.testing.assert_allclose(controller.describe()["required_rate_hz"], proposed.required_rate_hz, rtol=1e-6)
        quiet, _ = load_config(path, ["measurement.velocity_noise_deg_s=0"])
        assert pipeline_key(quiet) != pipeline_key(load_config(path)[0])


def test_gains_auto_and_given_gain_keys_do_not_mix(tmp_path):
    from tarek.errors import ConfigError

    with pytest.raises(ConfigError, match=r"controller: gains: auto computes kp, kd, ki: leave out kp"):
        load_experiment(_auto(tmp_path, "  type: pid\n  gains: auto\n  kp: 5\n"))
    with pytest.raises(ConfigError, match=r"controller: kd: required key is missing \(or gains: auto"):
        load_experiment(_auto(tmp_path, "  type: pd_gravity\n  kp: 5\n"))
    with pytest.raises(ConfigError, match=r"leave out K_Fz_max and G"):
        load_experiment(_auto(tmp_path, "  type: smfc\n  gains: auto\n  K_Fz_max: 5\n  G: 1\n"))


def _chatter(result) -> np.ndarray:
    """The torque's RMS above 50 Hz per joint (N m): docs/tuning.md's chatter metric."""
    tau = result.tau - result.tau.mean(axis=0)
    spectrum = np.fft.rfft(tau, axis=0)
    spectrum[np.fft.rfftfreq(len(tau), result.t[1] - result.t[0]) < 50.0] = 0.0
    return np.sqrt(np.mean(np.fft.irfft(spectrum, n=len(tau), axis=0) ** 2, axis=0))


def test_the_xarm7_with_tuned_gains_does_not_chatter_and_with_the_ur5_s_it_does():
    """xarm7_smfc (tarek tune's lambda, n; noisy encoders) against the same run with ur5_smfc's
    lambda = 50, n = 0.1: no rate warning, torques within the URDF's effort limits and the torque's
    content above 50 Hz at most what the noise makes through the layer's linear gain and the
    inertia matrix, |M_hat (kappa sigma_s)| per joint with sigma_s = sqrt(sigma_v^2 + lambda^2
    sigma_q^2); with the old gains 10 times more on every joint and beyond the limits."""
    from tarek.outputs.metrics import summarize

    tuned = load_experiment("xarm7_smfc", ["duration=2.0"])
    old = load_experiment("xarm7_smfc", ["duration=2.0", "controller.lambda=50", "controller.n=0.1"])
    results = [e.run() for e in (tuned, old)]
    assert [r.status for r in results] == ["ok", "ok"]
    chatter = [_chatter(r) for r in results]
    effort = np.asarray(tuned.plant_model.model.effortLimit)
    assert not any("below the rate" in w for w in summarize(results[0], tuned).warnings)
    assert np.all(np.abs(results[0].tau).max(axis=0) < effort)
    controller = tuned.pipeline.controller
    kappa = np.array(controller.describe()["required_rate_hz"])
    surface_noise = np.sqrt(tuned.velocity_noise**2 + (controller.lam * tuned.position_noise) ** 2)
    M = controller.model.mass_matrix(tuned.pipeline.trajectory(0.0)[0])
    noise = np.sqrt(((M * (kappa * surface_noise)[None, :]) ** 2).sum(axis=1))
    assert np.all(chatter[0] <= noise), (chatter[0], noise)  # 0.18 to 0.66 of it measured
    assert np.all(chatter[1] >= 10 * chatter[0]), chatter  # 13 to 190 times over these 2 s
    assert np.any(np.abs(results[1].tau).max(axis=0) > effort)
