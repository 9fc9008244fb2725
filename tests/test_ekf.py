"""Extended Kalman filter and the TAREK pipeline (chapters VIII-IX).

The filter runs as generated code (CasADi): its Jacobian (from the generated RNEA's derivative
and CRBA's mass matrix) is checked against central differences (h = 1e-6, 1e-6 relative to the block's
scale) and against Pinocchio's own derivatives (ABA derivatives, regressor; 1e-9); parametrized
models reproduce their base parameters to 1e-12; with the
true parameters the TAREK loop matches the SMFC on true states to 2e-3 deg; on the
exciting trajectory p1..p4 converge to within 5e-3 kg m^2; P stays symmetric positive
definite; the sigma-modification pulls theta back to its bounds; save/restore replays
bit for bit; M^-1's signed Cholesky is the plain one bit for bit on positive-definite matrices
and NumPy's inverse (1e-12) on indefinite ones, where the plain one is not finite.
"""

import numpy as np
import pinocchio as pin
import pytest

from tarek.codegen.dynamics import Dynamics
from tarek.config.build import load_experiment
from tarek.dynamics.base_parameters import base_parameters
from tarek.estimation import ExtendedKalmanFilter, LogCholeskyParametrization, Parametrization


def _ekf(robot, param, **kw):
    args = dict(dt=1e-4, Q1=0.01, Q2=0.0025, R=1e-4, P0_q=1e-4, P0_v=1e-4, P0_theta=1e-4)
    args.update(kw)
    return ExtendedKalmanFilter(robot, param, param.theta0, **args)


def _linearization(ekf):
    """(x, u) -> (f, F, M^-1) of the filter's generated linearization, evaluated numerically."""
    function = ekf.linearization_function(Dynamics.of(ekf.model), ekf.param.symbolic_standard)
    zeros = np.zeros(ekf.p)
    low = zeros if ekf.theta_min is None else ekf.theta_min
    high = zeros if ekf.theta_max is None else ekf.theta_max

    def evaluate(x, u):
        f, F, Minv = function(x, u, ekf.model.viscous, ekf.model.coulomb, ekf.alpha, low, high)
        return np.array(f).ravel(), np.array(F), np.array(Minv)

    return evaluate


def _pinocchio_linearization(ekf, x, u):
    """(f, F, M^-1) of the filter's model in NumPy from Pinocchio alone (ABA, its analytic
    derivatives, the joint torque regressor), independent of the generated code."""
    n, p, param = ekf.n, ekf.p, ekf.param
    q, v, theta = x[:n], x[n : 2 * n], x[2 * n :]
    model = param.model(ekf.model, theta)
    tau = u - model.viscous * v - model.coulomb * np.sign(v)
    da_dq, da_dv, M_inv = pin.computeABADerivatives(model.model, model.data, q, v, tau)
    a = model.data.ddq.copy()
    M_inv = np.triu(M_inv) + np.triu(M_inv, 1).T  # Pinocchio fills the upper triangle
    Y = pin.computeJointTorqueRegressor(model.model, model.data, q, v, a)
    sigma, slope = np.zeros(p), np.zeros(p)
    if ekf.theta_max is not None:
        above = theta > ekf.theta_max
        sigma[above], slope[above] = -ekf.alpha * (theta - ekf.theta_max)[above], -ekf.alpha
    if ekf.theta_min is not None:
        below = theta < ekf.theta_min
        sigma[below], slope[below] = -ekf.alpha * (theta - ekf.theta_min)[below], -ekf.alpha
    F = np.zeros((2 * n + p, 2 * n + p))
    F[:n, n : 2 * n] = np.eye(n)
    F[n : 2 * n] = np.hstack([da_dq, da_dv - M_inv * model.viscous, -M_inv @ Y @ param.jacobian(theta)])
    F[2 * n :, 2 * n :] = np.diag(slope)
    return np.concatenate([v, a, sigma]), F, M_inv


def _fd_jacobian(linearize, x, u, h=1e-6):
    return np.column_stack(
        [(linearize(x + h * e, u)[0] - linearize(x - h * e, u)[0]) / (2 * h) for e in np.eye(x.size)]
    )


def _assert_blocks_close(F, F_fd, n, rtol=1e-6):
    rows = [slice(0, n), slice(n, 2 * n), slice(2 * n, None)]
    for r in rows:
        for c in rows:
            scale = max(1.0, np.abs(F_fd[r, c]).max(initial=0.0))
            assert np.abs(F[r, c] - F_fd[r, c]).max(initial=0.0) <= rtol * scale


@pytest.mark.parametrize(
    "case", ["planar_p", "two_link_friction", "ur5_base", "panda_link7", "ur5_consistent", "panda_consistent_link6"]
)
def test_jacobian_matches_finite_differences(case, planar, two_link, ur5, panda):
    rng = np.random.default_rng(3)
    if case == "planar_p":
        robot, param = planar, Parametrization.planar(planar)
    elif case == "two_link_friction":
        robot = two_link.with_friction(viscous=[0.3, 0.2])
        param = Parametrization.base_parameters(robot)
    elif case == "ur5_base":
        robot, param = ur5, Parametrization.base_parameters(ur5)
    elif case == "panda_link7":
        robot, param = panda, Parametrization.link(panda, "panda_joint7")
    elif case == "ur5_consistent":
        robot, param = ur5, LogCholeskyParametrization.of(ur5)
    else:
        robot, param = panda, LogCholeskyParametrization.of(panda, "panda_joint6")
    ekf = _ekf(robot, param)
    linearize = _linearization(ekf)
    n = robot.n
    for _ in range(3):
        q, v = rng.uniform(-1, 1, n), rng.normal(0, 1, n)
        if "consistent" in case:  # log-Cholesky parameters: zero is an ordinary value
            theta = param.theta0 + 0.05 * rng.normal(size=param.p)
        else:
            theta = param.theta0 * (1 + 0.05 * rng.normal(size=param.p))
        x, u = np.concatenate([q, v, theta]), rng.normal(0, 2, n)
        f, F, Minv = linearize(x, u)
        _assert_blocks_close(F, _fd_jacobian(linearize, x, u), n)
        # Pinocchio's own derivatives on the model set to theta (independent of CasADi's AD)
        model = param.model(robot, theta)
        tau = u - model.viscous * v - model.coulomb * np.sign(v)
        da_dq, da_dv, M_inv = pin.computeABADerivatives(model.model, model.data, q, v, tau)
        a = model.data.ddq.copy()
        Y = pin.computeJointTorqueRegressor(model.model, model.data, q, v, a)
        expected = np.hstack([da_dq, da_dv - M_inv * model.viscous, -M_inv @ Y @ param.jacobian(theta)])
        np.testing.assert_allclose(F[n : 2 * n], expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max()))
        np.testing.assert_allclose(f[n : 2 * n], a, rtol=0, atol=1e-9 * max(1.0, np.abs(a).max()))
        assert np.allclose(Minv, np.linalg.inv(model.mass_matrix(q)), rtol=1e-9)


def test_sigma_modification_and_its_jacobian(planar):
    param = Parametrization.planar(planar)
    ekf = _ekf(planar, param, theta_min=[0.2, 0.05, 0.05, -0.01], theta_max=[0.3, 0.1, 0.1, 0.01], alpha=50.0)
    linearize = _linearization(ekf)
    theta = np.array([0.35, 0.02, 0.07, 0.0])  # above, below, inside, inside
    x, u = np.concatenate([[0.2, 0.4], [0.1, -0.3], theta]), np.array([0.1, 0.05])
    f, F, _ = linearize(x, u)
    assert np.allclose(f[4:], [-50 * 0.05, -50 * (0.02 - 0.05), 0, 0])
    assert np.allclose(np.diag(F[4:, 4:]), [-50, -50, 0, 0])
    _assert_blocks_close(F, _fd_jacobian(linearize, x, u), 2)


@pytest.mark.parametrize(
    "name, make",
    [("planar", lambda r: Parametrization.planar(r)), ("two_link", lambda r: Parametrization.base_parameters(r))],
)
def test_parametrized_model_has_the_asked_base_parameters(name, make, request):
    robot = request.getfixturevalue(name)
    param = make(robot)
    theta = param.theta0 * 1.3 + 0.01
    model = param.model(robot, theta)
    base = base_parameters(robot)
    assert np.allclose(base.from_standard(model.standard_parameters()), param.to_base(theta), rtol=1e-12, atol=1e-12)
    assert np.allclose(param.of_model(model), theta, atol=1e-12)


def test_log_cholesky_parameters_always_give_a_physical_model(ur5, panda):
    """Any theta of the consistent parametrization is a mass distribution: positive masses,
    positive-definite inertias meeting the triangle inequalities, a positive-definite M(q); the
    model's standard parameters are standard(theta) (1e-12); theta -> model -> theta is the
    identity (1e-9) near a real arm (away from pseudo-inertias within log_cholesky's floor of
    singular)."""
    from tarek.dynamics.inertia import physical_checks

    rng = np.random.default_rng(5)
    for robot in (ur5, panda):
        param = LogCholeskyParametrization.of(robot)
        assert param.p == 10 * robot.n
        assert np.allclose(param.standard(param.theta0), robot.standard_parameters(), atol=1e-9)
        for _ in range(5):
            theta = param.theta0 + rng.normal(0, 1.0, param.p)  # far from any real arm
            model = param.model(robot, theta)
            assert np.allclose(model.standard_parameters(), param.standard(theta), rtol=1e-12, atol=1e-12)
            near = param.theta0 + rng.normal(0, 0.01, param.p)
            assert np.allclose(param.of_model(param.model(robot, near)), near, atol=1e-9)
            checks = physical_checks(model.standard_parameters())
            assert all(c["positive_mass"] and c["positive_definite"] and c["triangle_inequalities"] for c in checks)
            assert np.linalg.eigvalsh(model.mass_matrix(rng.uniform(-2, 2, robot.n))).min() > 0
    # one link only (a payload): the other bodies keep the reference's parameters
    one = LogCholeskyParametrization.of(panda, "panda_joint6")
    theta = one.theta0 + rng.normal(0, 1.0, 10)
    standard = one.standard(theta).reshape(-1, 10)
    assert one.p == 10 and np.array_equal(
        np.delete(standard, 5, axis=0), np.delete(panda.standard_parameters().reshape(-1, 10), 5, axis=0)
    )
    assert np.allclose(one.model(panda, theta).standard_parameters(), one.standard(theta), rtol=1e-12, atol=1e-12)


def test_planar_truth_in_the_p_convention(planar):
    assert np.allclose(Parametrization.planar(planar).of_model(planar), [0.24, 0.06, 0.09, 0.0], atol=1e-12)


def test_tarek_with_true_parameters_matches_smfc_on_true_states():
    truth = "estimator.initial_estimate=[0.24, 0.06, 0.09, 0.0]"
    tarek = load_experiment("ch9_tarek", ["duration=2", truth, "estimator.Q2=0", "estimator.P0_theta=1e-12"]).run()
    smfc = load_experiment("ch9_tarek", ["duration=2", "estimator=null"]).run()
    assert tarek.status == smfc.status == "ok"
    late = tarek.t >= 1.0
    assert np.rad2deg(np.abs(tarek.signals["v_hat"] - tarek.v)[late]).max() < 0.05  # deg/s
    assert np.rad2deg(np.abs(tarek.q - smfc.q)).max() < 2e-3
    assert np.allclose(tarek.signals["theta_hat"][-1], [0.24, 0.06, 0.09, 0.0], atol=1e-6)


@pytest.mark.slow
def test_parameters_converge_on_an_exciting_trajectory():
    experiment = load_experiment("ch9_tarek_exciting")
    result = experiment.run()
    assert result.status == "ok"
    theta = result.signals["theta_hat"]
    assert np.abs(theta[-1] - [0.24, 0.06, 0.09, 0.0]).max() < 5e-3
    assert np.abs(theta[0] - [0.24, 0.06, 0.09, 0.0]).max() > 0.1  # it started far away


def test_panda_log_cholesky_estimate_converges_in_the_base_parameters():
    """panda_tarek_consistent: 70 log-Cholesky parameters from a model 30 % too heavy; the identifiable
    (base) part of the estimate gets within 2 % of the plant in 8 s (measured: 0.5 %), while
    tracking stays within 0.1 deg. The summary's relative base error is checked against the
    base parametrization, where it is |theta - theta_true| / |theta_true| by definition."""
    from tarek.outputs.metrics import summarize

    experiment = load_experiment("panda_tarek_consistent")
    result = experiment.run()
    summary = summarize(result, experiment).to_dict()
    assert result.status == "ok"
    assert summary["base_parameter_relative_error_initial"] == pytest.approx(0.3, rel=1e-6)
    assert summary["base_parameter_relative_error_final"] < 0.02
    assert max(summary["max_abs_position_error_deg"]) < 0.1
    # ch9_tarek's initial_estimate is p1..p4; in base coordinates [Izz_1, mcx_2, mcy_2, Izz_2] it
    # would set Izz_2 = 0, a singular mass matrix, so the base filter gets its own (wrong) estimate
    base = load_experiment(
        "ch9_tarek",
        [
            "duration=0.2",
            "estimator.parameters=base",
            "estimator.P0_theta=1e-6",
            "estimator.initial_estimate=[0.3, 0.3, 0.01, 0.07]",
        ],
    )
    s = summarize(base.run(), base).to_dict()
    truth, final = np.array(s["theta_true"]), np.array(s["theta_hat_final"])
    assert s["base_parameter_relative_error_final"] == pytest.approx(
        np.linalg.norm(final - truth) / np.linalg.norm(truth), rel=1e-9
    )


def test_covariance_stays_symmetric_positive_definite():
    """Replay a noisy ch9 run (6.28 s, 62800 updates) through Pipeline.step (the same generated
    step, one call each) and check P in its state; the replay equals the run bit for bit."""
    experiment = load_experiment("ch9_tarek_noise")
    result = experiment.run()
    pipeline, ekf = experiment.pipeline, experiment.pipeline.estimator
    N = 2 * ekf.n + ekf.p
    context, filter_state = pipeline.new_context(), ekf.state_layout
    worst = np.inf
    for k in range(result.steps):
        tau = pipeline.step(context, result.t[k], result.q_meas[k], None)
        if k % 2000 == 0 or k == result.steps - 1:
            P = filter_state.split(context.part("estimator"))["covariance"].reshape(N, N, order="F")
            assert np.array_equal(P, P.T)
            worst = min(worst, np.linalg.eigvalsh(P).min())
    assert worst > 0
    assert np.array_equal(tau, result.tau[-1])
    assert np.array_equal(
        filter_state.split(context.part("estimator"))["mean"],
        np.concatenate([result.signals["q_hat"][-1], result.signals["v_hat"][-1], result.signals["theta_hat"][-1]]),
    )


def test_sigma_modification_pulls_parameters_to_their_bounds():
    """p2 starts at 0.2 above its bound 0.15: with alpha = 100 1/s it is back within 1e-3 after 0.1 s."""
    bounded = [
        "duration=0.2",
        "estimator.theta_min=[0.1, 0.02, 0.0, -0.05]",
        "estimator.theta_max=[0.5, 0.15, 0.2, 0.05]",
    ]
    on = load_experiment("ch9_tarek", bounded + ["estimator.alpha=100"]).run()
    off = load_experiment("ch9_tarek", bounded + ["estimator.alpha=0"]).run()
    after = on.t >= 0.1
    assert on.signals["theta_hat"][after, 1].max() < 0.15 + 1e-3
    assert off.signals["theta_hat"][after, 1].min() > 0.15 + 0.01


def test_pipeline_state_with_estimator_replays_bit_for_bit():
    experiment = load_experiment("ch9_tarek", ["duration=0.1"])
    pipeline = experiment.pipeline
    rng = np.random.default_rng(0)
    z = np.deg2rad(25.0) + 1e-4 * rng.standard_normal((60, 2))
    context = pipeline.new_context()
    for k in range(30):
        pipeline.step(context, k * 1e-4, z[k], None)
    saved = context.copy()
    first = [pipeline.step(context, k * 1e-4, z[k], None).copy() for k in range(30, 60)]
    second = [pipeline.step(saved, k * 1e-4, z[k], None).copy() for k in range(30, 60)]
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    assert np.array_equal(context.state, saved.state)


def test_controller_model_shared_with_the_estimator_or_its_own_gives_the_same_run():
    """An experiment shares one model between EKF and controller; a pipeline whose controller
    keeps its own copy must give the very same torques (the generated law takes the inertias
    from theta_hat either way)."""
    from tarek.simulation.pipeline import Pipeline

    shared = load_experiment("ch9_tarek", ["duration=0.05"])
    assert shared.pipeline.controller.model is shared.pipeline.estimator.model
    separate = load_experiment("ch9_tarek", ["duration=0.05"])
    old = separate.pipeline
    old.controller.model = old.controller.model.copy()
    pipeline = Pipeline(old.controller, old.trajectory, old.torque_limit, old.estimator)
    a, b = shared.run(), separate.run(pipeline=pipeline)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.signals["theta_hat"], b.signals["theta_hat"])
    assert not np.array_equal(a.signals["theta_hat"][0], a.signals["theta_hat"][-1])  # theta_hat moved


def test_bad_estimator_configs(tmp_path):
    from tarek.errors import ConfigError

    with pytest.raises(ConfigError, match=r"estimator.initial_estimate: 3 values given"):
        load_experiment("ch9_tarek", ["estimator.initial_estimate=[0.3, 0.2, 0.1]"])
    with pytest.raises(
        ConfigError, match=r"estimator.parameters: .*p1..p4 parametrization needs a horizontal two-link arm"
    ):
        load_experiment("generic_pid", ["estimator={type: ekf, parameters: planar}", "robot=ur5"])
    with pytest.raises(ConfigError, match=r"estimator: R must be > 0"):
        load_experiment("ch9_tarek", ["estimator.R=0"])


@pytest.mark.parametrize("kind", ["base", "planar", "link", "consistent"])
def test_every_parametrization_meets_the_contract_the_filter_relies_on(kind, planar):
    """ThetaParametrization is the filter's contract: every member exists with the same signature,
    and the values fit together (p names and units, standard parameters of theta0 = the reference)."""
    import inspect

    from tarek.estimation import PARAMETRIZATIONS, ThetaParametrization

    param = PARAMETRIZATIONS[kind](planar, 2 if kind == "link" else None)
    for name, member in vars(ThetaParametrization).items():
        if name.startswith("_"):
            continue
        assert hasattr(param, name), name
        if callable(member):
            assert (
                inspect.signature(getattr(type(param), name)).parameters.keys()
                == inspect.signature(member).parameters.keys()
            )
    for name in ThetaParametrization.__annotations__:
        assert hasattr(param, name), name
    assert len(param.names) == len(param.units) == param.p == len(param.theta0)
    assert np.allclose(param.standard(param.theta0), planar.standard_parameters(), atol=1e-9)
    assert np.allclose(param.of_model(planar), param.theta0, atol=1e-9)
    assert param.jacobian(param.theta0).shape == (planar.standard_parameters().size, param.p)


@pytest.mark.parametrize(
    "case, graph, bounded",
    [
        ("planar", "SX", False),
        ("planar", "SX", True),
        ("planar", "MX", True),
        ("ur5", "MX", False),
        ("panda_consistent", "MX", False),
    ],
)
def test_structured_step_equals_the_dense_covariance_algebra(case, graph, bounded, planar, ur5, panda):
    """The step (F from the regressor and RNEA's derivative, Phi's rows applied without forming
    Phi, H as a slice, the Joseph form as P + C + C^T) against an independent dense filter in
    NumPy: f, F and M^-1 from Pinocchio (pin.aba, computeABADerivatives, the joint torque
    regressor times d standard / d theta, the sigma-modification's slope), Phi = I + F T + (F T)^2 / 2,
    P- = Phi P Phi^T + G Q G^T T, P+ = (I - K H) P- (I - K H)^T + K R K^T (the product form of
    Joseph's), from a random positive-definite P and state, with and without the
    sigma-modification active on some parameters. 1e-10 relative; P+ exactly symmetric."""
    import casadi as ca

    robot = {"planar": planar, "ur5": ur5, "panda_consistent": panda}[case]
    if case == "planar":
        param = Parametrization.planar(planar)
    elif case == "ur5":
        param = Parametrization.link(ur5, 6)
    else:
        param = LogCholeskyParametrization.of(panda, "panda_joint6")
    p = param.p
    bounds = {}
    if bounded:  # the first parameter above its bound, the second below, the others inside
        bounds = dict(
            theta_min=param.theta0 - 0.5 * np.abs(param.theta0) - 1e-3,
            theta_max=param.theta0 + 0.5 * np.abs(param.theta0) + 1e-3,
            alpha=40.0,
        )
    ekf = _ekf(robot, param, dt=1e-3, Q1=0.02, Q2=1e-3, R=1e-5, **bounds)
    ekf.MATRIX_GRAPH_FROM = 0 if graph == "MX" else 10**6
    assert ekf.symbol_type is getattr(ca, graph)
    n, N = robot.n, 2 * robot.n + p
    rng = np.random.default_rng(11)
    theta = param.theta0 * (1 + 0.05 * rng.normal(size=p))
    if bounded:
        theta[0], theta[1] = bounds["theta_max"][0] + 0.01, bounds["theta_min"][1] - 0.01
    x = np.concatenate([rng.uniform(-1, 1, n), rng.normal(0, 1, n), theta])
    root = rng.normal(size=(N, N)) * np.concatenate([np.full(2 * n, 1e-2), np.full(p, 1e-3)])
    P0 = root @ root.T + 1e-6 * np.eye(N)
    P0 = 0.5 * (P0 + P0.T)  # exactly symmetric, as the filter keeps it
    z, u = x[:n] + 1e-3 * rng.normal(size=n), rng.normal(0, 2, n)
    values = {key: ca.DM(value) for key, value in ekf.parameters().items()}
    flat = np.concatenate([[1.0], x, P0.ravel(order="F"), [0.0]])
    sym = ekf.symbol_type
    s, zs, us = sym.sym("s", flat.size), sym.sym("z", n), sym.sym("u", n)
    dynamics = Dynamics.of(ekf.model)
    step = ca.Function(
        "step",
        [s, zs, us],
        [
            ekf.symbolic_step(
                values, s, zs, us, dynamics, param.symbolic_standard, ca.DM(ekf.model.viscous), ca.DM(ekf.model.coulomb)
            )[0]
        ],
    )
    out = ekf.state_layout.split(np.array(step(flat, z, u)).ravel())
    # the reference: Pinocchio's linearization, the dense algebra
    f, F, Minv = _pinocchio_linearization(ekf, x, u)
    T = ekf.dt
    FT = F * T
    Phi = np.eye(N) + FT + FT @ FT / 2
    Q = np.zeros((N, N))
    Q[n : 2 * n, n : 2 * n] = Minv @ np.diag(ekf.Q1 * T) @ Minv.T
    Q[2 * n :, 2 * n :] = np.diag(ekf.Q2 * T)
    P_pred = Phi @ P0 @ Phi.T + Q
    x_pred = x + T * f + T * T / 2 * F @ f
    H = np.eye(N)[:n]
    S = H @ P_pred @ H.T + np.diag(ekf.R)
    K = P_pred @ H.T @ np.linalg.inv(S)
    I_KH = np.eye(N) - K @ H
    P_new = I_KH @ P_pred @ I_KH.T + K @ np.diag(ekf.R) @ K.T
    x_new = x_pred + K @ (z - x_pred[:n])
    P_out = out["covariance"].reshape(N, N, order="F")
    assert np.array_equal(P_out, P_out.T)
    assert np.abs(P_out - P_new).max() <= 1e-10 * np.abs(P_new).max()
    assert np.abs(out["mean"] - x_new).max() <= 1e-10 * np.abs(x_new).max()
    innovation = z - x_pred[:n]
    assert out["nis"][0] == pytest.approx(innovation @ np.linalg.solve(S, innovation), rel=1e-10)
    if bounded:  # the sigma-modification's slope is in Phi's theta rows
        assert np.count_nonzero(np.diag(F)[2 * n :]) == 2


@pytest.mark.parametrize("n", [2, 7])
def test_the_signed_cholesky_inverse_is_the_plain_one_and_finite_where_it_is_not(n):
    """M(theta_hat)^-1 uses the signed factorization (a diverging estimate can make M indefinite:
    ch9_tarek's pipeline FMU under FMUComplianceChecker's default step, inputs held, reached it
    at t = 0.238 s and gave a NaN torque): on 50 random positive-definite matrices its bits are
    the plain Cholesky inverse's; on 50 indefinite ones (eigenvalues of both signs, |lambda| in
    [0.1, 10]) it equals NumPy's inverse to 1e-12 of the largest entry, and the plain one is not
    finite."""
    import casadi as ca

    from tarek.estimation.ekf import _spd_inverse_function

    plain, signed = _spd_inverse_function(n), _spd_inverse_function(n, signed=True)
    rng = np.random.default_rng(n)
    for _ in range(50):
        Q, _r = np.linalg.qr(rng.standard_normal((n, n)))
        spd = Q @ np.diag(rng.uniform(0.1, 10.0, n)) @ Q.T
        spd = 0.5 * (spd + spd.T)
        assert np.array_equal(np.array(signed(spd)), np.array(plain(spd)))
        magnitudes = rng.uniform(0.1, 10.0, n)
        signs = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        indefinite = Q @ np.diag(signs * magnitudes) @ Q.T
        indefinite = 0.5 * (indefinite + indefinite.T)
        expected = np.linalg.inv(indefinite)
        got = np.array(signed(ca.DM(indefinite)))
        assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max()
        assert not np.all(np.isfinite(np.array(plain(ca.DM(indefinite)))))
