"""The generated dynamics (Pinocchio's C++ on casadi::SX) against the ``pin`` Python bindings.

200 random states per arm; tolerance 1e-12 relative to the largest magnitude of the reference
(floored at 1). The functions are evaluated with the arm's own inertial parameters and with
perturbed ones, and compared with ``pin`` on a model whose inertias were set to the same parameters.
"""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tarek.codegen.dynamics import Dynamics, structure
from tarek.codegen.generator import FUNCTION_NAMES, generate
from tarek.errors import BuildError

ARMS = ["two_link", "planar", "ur5", "panda"]


def _close(value, reference, rtol=1e-12):
    value = np.asarray(value, float).reshape(np.shape(reference))
    assert np.abs(value - reference).max() <= rtol * max(1.0, np.abs(reference).max())


def _perturbed(robot, seed):
    """A copy of the pin.Model with every body's mass and inertia scaled and its center moved."""
    rng = np.random.default_rng(seed)
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        scale = rng.uniform(0.7, 1.4)
        lever = body.lever + rng.uniform(-0.02, 0.02, 3)
        model.inertias[j] = pin.Inertia(body.mass * scale, lever, body.inertia * rng.uniform(0.7, 1.4))
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    return model, pi


@pytest.mark.parametrize("name", ARMS)
def test_generated_functions_equal_pinocchio(name, request):
    robot = request.getfixturevalue(name)
    dyn = Dynamics.of(robot)
    model, data, pi = robot.model, robot.model.createData(), robot.standard_parameters()
    for q, v, a in zip(*robot.random_states(200, seed=11), strict=True):
        tau = pin.rnea(model, data, q, v, a)
        _close(dyn.rnea_pi(q, v, a, pi), tau)
        _close(dyn.nle_pi(q, v, pi), pin.nonLinearEffects(model, data, q, v))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        _close(dyn.crba_pi(q, pi), M)
        _close(dyn.aba_pi(q, v, tau, pi), pin.aba(model, data, q, v, tau))


@pytest.mark.parametrize("name", ARMS)
def test_symbolic_inertia_functions_equal_pinocchio_on_the_modified_model(name, request):
    robot = request.getfixturevalue(name)
    dyn = Dynamics.of(robot)
    model, pi = _perturbed(robot, seed=3)
    data = model.createData()
    for q, v, a in zip(*robot.random_states(200, seed=12), strict=True):
        tau = pin.rnea(model, data, q, v, a)
        _close(dyn.rnea_pi(q, v, a, pi), tau)
        _close(dyn.nle_pi(q, v, pi), pin.nonLinearEffects(model, data, q, v))
        M = pin.crba(model, data, q)
        _close(dyn.crba_pi(q, pi), np.triu(M) + np.triu(M, 1).T)
        _close(dyn.aba_pi(q, v, tau, pi), pin.aba(model, data, q, v, tau))


def test_gravity_and_locked_joints_come_from_the_python_model(two_link, panda):
    assert Dynamics.of(panda).nq == panda.n == 7
    tilted = two_link.with_gravity([0.0, 0.0, -3.0])
    q = np.array([0.3, -0.2])
    pi = two_link.standard_parameters()
    _close(Dynamics.of(tilted).nle_pi(q, np.zeros(2), pi), tilted.gravity_torque(q))
    assert not np.allclose(np.array(Dynamics.of(two_link).nle_pi(q, np.zeros(2), pi)).ravel(), tilted.gravity_torque(q))


def test_arms_that_differ_only_in_inertias_share_their_functions(two_link):
    heavier = two_link.with_link_masses({2: 3.0}).with_payload(1, 0.5)
    assert Dynamics.of(heavier) is Dynamics.of(two_link)
    assert structure(heavier.model)[1] == structure(two_link.model)[1]
    tilted = two_link.with_gravity([0.0, 0.0, -3.0])
    assert structure(tilted.model)[1] != structure(two_link.model)[1]


def test_exported_functions_install_in_a_process_without_the_generator(two_link):
    """What a sweep's worker does: the functions arrive as data, and evaluate the same."""
    import casadi as ca

    dyn = Dynamics.of(two_link)
    exported = dyn.export()
    copy = {name: ca.Function.deserialize(exported[name]) for name in ("aba_pi", "crba_pi")}
    q, v, tau = np.array([0.3, -0.2]), np.array([0.1, 0.4]), np.array([1.0, -2.0])
    pi = two_link.standard_parameters()
    assert np.array_equal(np.array(copy["aba_pi"](q, v, tau, pi)), np.array(dyn.aba_pi(q, v, tau, pi)))
    assert np.array_equal(np.array(copy["crba_pi"](q, pi)), np.array(dyn.crba_pi(q, pi)))


@pytest.mark.parametrize("name", ARMS)
def test_structure_key_is_the_hash_of_the_binary_file_pinocchio_writes(name, request, tmp_path):
    """The in-memory serialization gives the file's bytes exactly: the keys of the dynamics cached
    on disk (named by this hash) stay valid."""
    from tarek.store.cache import content_hash

    canonical, key = structure(request.getfixturevalue(name).model)
    path = tmp_path / "model.bin"
    canonical.saveToBinary(str(path))
    assert key == content_hash([path.read_bytes()])


def _every_joint_type_arm() -> pin.Model:
    """A chain of one joint of every type in the generator's joint collection (generator/joints.hpp),
    with random placements, inertias and armature, and a gravity of its own: all of it reaches the
    generator as text (generator.model_text)."""
    rng = np.random.default_rng(5)
    axis = rng.standard_normal(3)
    joints = [
        pin.JointModelRX(),
        pin.JointModelRY(),
        pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis)),
        pin.JointModelPX(),
        pin.JointModelPY(),
        pin.JointModelPZ(),
        pin.JointModelPrismaticUnaligned(-axis / np.linalg.norm(axis)),
    ]
    model = pin.Model()
    parent = 0
    for k, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.uniform(-1, 1, 3)), rng.uniform(-0.3, 0.3, 3))
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        body = pin.Inertia(rng.uniform(0.5, 2.0), rng.uniform(-0.1, 0.1, 3), np.diag(rng.uniform(0.01, 0.1, 3)))
        model.appendBodyToJoint(parent, body, pin.SE3.Identity())
    model.armature = rng.uniform(0.0, 0.2, model.nv)
    model.gravity = pin.Motion(rng.uniform(-10, 10, 6))
    return model


def _load(folder):
    return {name: ca.Function.load(str(folder / f"{name}.casadi")) for name in FUNCTION_NAMES}


def test_every_joint_type_of_the_generators_collection_equals_pinocchio(tmp_path):
    model = _every_joint_type_arm()
    generate(model, tmp_path)
    f = _load(tmp_path)
    data, rng = model.createData(), np.random.default_rng(13)
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
    for _ in range(50):
        q, v, a = rng.uniform(-np.pi, np.pi, (3, model.nq))
        tau = pin.rnea(model, data, q, v, a)
        _close(f["rnea_pi"](q, v, a, pi), tau)
        _close(f["nle_pi"](q, v, pi), pin.nonLinearEffects(model, data, q, v))
        M = pin.crba(model, data, q)
        _close(f["crba_pi"](q, pi), np.triu(M) + np.triu(M, 1).T)
        _close(f["aba_pi"](q, v, tau, pi), pin.aba(model, data, q, v, tau))


def test_a_joint_type_outside_the_generators_collection_is_a_clear_error(tmp_path):
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelHelicalUnaligned(np.array([0.0, 0.0, 1.0]), 0.1), pin.SE3.Identity(), "h")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(BuildError, match="only revolute and prismatic joints are supported"):
        generate(model, tmp_path)
