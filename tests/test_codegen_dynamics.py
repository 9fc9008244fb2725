"""The generated dynamics (Pinocchio's C++ on casadi::SX) against the ``pin`` Python bindings.

200 random states per arm; tolerance 1e-12 relative to the largest magnitude of the reference
(floored at 1). The symbolic-inertia functions are evaluated with perturbed parameters and
compared with ``pin`` on a model whose inertias were set to the same parameters.
"""

import numpy as np
import pinocchio as pin
import pytest

from tarek.codegen.dynamics import Dynamics

ARMS = ["two_link", "planar", "ur5", "panda"]


def _close(value, reference, rtol=1e-12):
    value = np.asarray(value, float).reshape(np.shape(reference))
    assert np.abs(value - reference).max() <= rtol * max(1.0, np.abs(reference).max())


def _perturbed(robot, seed):
    """A copy of the pin.Model with every body's mass and inertia scaled and its center moved."""
    rng = np.random.default_rng(seed)
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        I = model.inertias[j]
        scale = rng.uniform(0.7, 1.4)
        lever = I.lever + rng.uniform(-0.02, 0.02, 3)
        model.inertias[j] = pin.Inertia(I.mass * scale, lever, I.inertia * rng.uniform(0.7, 1.4))
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    return model, pi


@pytest.mark.parametrize("name", ARMS)
def test_generated_functions_equal_pinocchio(name, request):
    robot = request.getfixturevalue(name)
    dyn = Dynamics.of(robot)
    model, data = robot.model, robot.model.createData()
    for q, v, a in zip(*robot.random_states(200, seed=11)):
        tau = pin.rnea(model, data, q, v, a)
        _close(dyn.rnea(q, v, a), tau)
        _close(dyn.nle(q, v), pin.nonLinearEffects(model, data, q, v))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        _close(dyn.crba(q), M)
        _close(dyn.aba(q, v, tau), pin.aba(model, data, q, v, tau))


@pytest.mark.parametrize("name", ARMS)
def test_symbolic_inertia_functions_equal_pinocchio_on_the_modified_model(name, request):
    robot = request.getfixturevalue(name)
    dyn = Dynamics.of(robot)
    model, pi = _perturbed(robot, seed=3)
    data = model.createData()
    for q, v, a in zip(*robot.random_states(200, seed=12)):
        tau = pin.rnea(model, data, q, v, a)
        _close(dyn.rnea_pi(q, v, a, pi), tau)
        _close(dyn.nle_pi(q, v, pi), pin.nonLinearEffects(model, data, q, v))
        M = pin.crba(model, data, q)
        _close(dyn.crba_pi(q, pi), np.triu(M) + np.triu(M, 1).T)
        _close(dyn.aba_pi(q, v, tau, pi), pin.aba(model, data, q, v, tau))


def test_gravity_and_locked_joints_come_from_the_python_model(two_link, panda):
    assert Dynamics.of(panda).nq == panda.n == 7
    tilted = two_link.copy()
    tilted.set_gravity([0.0, 0.0, -3.0])
    q = np.array([0.3, -0.2])
    _close(Dynamics.of(tilted).nle(q, np.zeros(2)), tilted.gravity_torque(q))
    assert not np.allclose(np.array(Dynamics.of(two_link).nle(q, np.zeros(2))).ravel(), tilted.gravity_torque(q))
