"""Independent-joint PD with gravity compensation (``controller.type: pd_gravity``).

Asserted numbers:
* the law tau = Kp e + Kd e_dot + g_hat(q) + F_hat(v) of the generated step equals a NumPy evaluation
  with Pinocchio's computeGeneralizedGravity and the friction law written out (1e-10 N m), with
  friction in the controller's model;
* the two-link arm at a set point: with exact gravity the final error is zero (1e-9 rad); with the
  controller's link-2 mass 0.5 kg light it is the root of Kp e = g(q_ref - e) - g_hat(q_ref - e)
  with g written out by hand for the two point masses (1e-9 rad), close to the first-order
  g_err(q_ref) / Kp (5 %: 3.4 % measured);
* the vm backend and the FMUs (FMI 2 and 3, co-simulated) run the same loop as the compiled one.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from tarek.config.build import load_experiment

ROOT = Path(__file__).resolve().parent.parent
KP, KD = (400.0, 60.0), (40.0, 6.0)
SET_POINT_DEG = (30.0, 40.0)


def _config(tmp_path, extra: str = "", name: str = "pd.yaml") -> Path:
    path = tmp_path / name
    path.write_text(
        f"""robot: {ROOT / "urdf" / "two_link_arm.urdf"}
duration: 4.0
control_rate_hz: 1000
plant_step_s: 1.0e-4
trajectory:
  type: constant
  offset_deg: {list(SET_POINT_DEG)}
controller:
  type: pd_gravity
  kp: {list(KP)}
  kd: {list(KD)}
plant:
  initial_q_deg: [0, 0]
{extra}"""
    )
    return path


def test_the_law_is_pd_plus_the_models_gravity_and_friction(tmp_path):
    experiment = load_experiment(
        _config(tmp_path, "controller_model:\n  friction: {viscous: [0.7, 0.2], coulomb: [0.4, 0.1]}\n")
    )
    pipeline = experiment.pipeline
    model = pipeline.controller.model
    context = pipeline.new_context()
    rng = np.random.default_rng(3)
    q_ref = np.deg2rad(SET_POINT_DEG)
    for k in range(6):
        q, v = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)
        if k == 0:
            v[1] = 0.0  # sign(0) = 0: no Coulomb torque at rest
        tau = pipeline.step(context, k * 1e-3, q, v)
        gravity = pin.computeGeneralizedGravity(model.model, model.data, q)
        friction = np.array([0.7, 0.2]) * v + np.array([0.4, 0.1]) * np.sign(v)
        expected = np.array(KP) * (q_ref - q) + np.array(KD) * (0.0 - v) + gravity + friction
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-10)


def _gravity(q, m1=3.0, m2=2.0, l1=0.375, l2=0.25, g=9.81):
    """The two point masses' gravity torques (written out: tarek/dynamics/closed_form.py's eq. 2.25 as corrected)."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12, m2 * g * l2 * c12])


def test_exact_gravity_reaches_the_set_point_without_error(tmp_path):
    result = load_experiment(_config(tmp_path)).run()
    assert result.status == "ok"
    error = result.q_ref[-1] - result.q[-1]
    assert np.abs(error).max() < 1e-9, error
    assert np.abs(result.v[-1]).max() < 1e-8


def test_a_gravity_error_leaves_the_error_it_divided_by_kp(tmp_path):
    light = 1.5  # the controller's link 2, against the plant's 2 kg
    result = load_experiment(_config(tmp_path, f"controller_model:\n  link_masses_kg: {{link2: {light}}}\n")).run()
    assert result.status == "ok"
    q_ref = np.deg2rad(SET_POINT_DEG)
    kp = np.array(KP)

    def residual_error(e):  # at rest: Kp e = g(q) - g_hat(q), q = q_ref - e
        q = q_ref - e
        return (_gravity(q) - _gravity(q, m2=light)) / kp

    e = np.zeros(2)
    for _ in range(200):  # a contraction: |d(g - g_hat)/dq| / Kp is about 0.01
        e = residual_error(e)
    assert np.abs(e - residual_error(e)).max() < 1e-15
    simulated = result.q_ref[-1] - result.q[-1]
    np.testing.assert_allclose(simulated, e, rtol=0, atol=1e-9)
    first_order = (_gravity(q_ref) - _gravity(q_ref, m2=light)) / kp
    np.testing.assert_allclose(simulated, first_order, rtol=0.05)
    assert np.all(np.abs(simulated) > 1e-4)  # a real offset, not numerical noise


def test_the_vm_backend_runs_the_same_loop(tmp_path):
    compiled = load_experiment(_config(tmp_path), ["duration=0.3"]).run()
    vm = load_experiment(_config(tmp_path), ["duration=0.3", "backend=vm"]).run()
    assert vm.status == compiled.status == "ok"
    np.testing.assert_allclose(vm.q, compiled.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vm.tau, compiled.tau, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmus_co_simulate_the_in_process_run(tmp_path, version):
    from tarek.fmu import cosimulate

    config = str(_config(tmp_path))
    cosim = cosimulate(config, ["duration=0.3"], fmi_version=version).result
    run = load_experiment(config, ["duration=0.3"]).run()
    assert cosim.status == run.status == "ok" and cosim.steps == run.steps
    assert np.array_equal(cosim.q, run.q) and np.array_equal(cosim.tau, run.tau)  # bit for bit
