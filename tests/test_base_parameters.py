"""Base parameters by QR of the stacked regressor (Gautier & Khalil).

Tolerances: torque identities 1e-9 relative to the torque scale; the planar arm's
base parameters equal [0.24, 0.06, 0.09, 0] to 1e-12.
"""

import numpy as np
import pytest

from tarek.dynamics.base_parameters import base_parameters, change_of_basis
from tarek.dynamics.closed_form import PlanarArm


@pytest.mark.parametrize("name, count", [("two_link", 6), ("planar", 4), ("ur5", 36), ("panda", 43)])
def test_base_regressor_reproduces_torques(name, count, request):
    robot = request.getfixturevalue(name)
    base = base_parameters(robot)
    if count is not None:
        assert base.count == count
    theta_b = base.from_standard(robot.standard_parameters())
    for q, v, a in zip(*robot.random_states(40, seed=21), strict=True):  # states not used to find the base
        tau = robot.inverse_dynamics(q, v, a)
        assert np.abs(base.regressor(robot, q, v, a) @ theta_b - tau).max() <= 1e-9 * max(1, np.abs(tau).max())
    W = np.vstack([base.regressor(robot, *s) for s in zip(*robot.random_states(60, seed=22), strict=True)])
    W = W / np.linalg.norm(W, axis=0)  # columns differ by orders of magnitude (masses vs small inertias)
    assert np.linalg.matrix_rank(W) == base.count, "base columns must be independent"
    assert np.linalg.svd(W, compute_uv=False).min() > 1e-6, "no base column may be rounding noise (Panda's mcz_2 was)"


def test_base_parameters_are_invariant_under_regrouping(two_link):
    """Moving mass along the link's axis changes standard but not all base parameters consistently:
    two different standard parameter vectors with the same base parameters give the same torques."""
    base = base_parameters(two_link)
    theta = two_link.standard_parameters()
    null = np.linalg.svd(base.projection)[2][base.count :]  # directions invisible to the base set
    other = theta + null.T @ np.random.default_rng(0).normal(size=null.shape[0])
    for q, v, a in zip(*two_link.random_states(10, seed=23), strict=True):
        Y = two_link.regressor(q, v, a)
        assert np.allclose(Y @ theta, Y @ other, atol=1e-10)


def test_planar_base_parameters_are_section_9_4_values(planar):
    base = base_parameters(planar)
    T = change_of_basis(planar, base, PlanarArm.regressor)
    p = T @ base.from_standard(planar.standard_parameters())
    assert np.abs(p - [0.24, 0.06, 0.09, 0.0]).max() < 1e-12
    # the documented map: p1 = Izz_1 + l1^2 m_2, p2 = Izz_2, p3 = l1 mcx_2, p4 = l1 mcy_2
    assert base.names == ["Izz_1", "mcx_2", "mcy_2", "Izz_2"]
    assert np.allclose(T, [[1, 0, 0, 0], [0, 0, 0, 1], [0, 0.375, 0, 0], [0, 0, 0.375, 0]], atol=1e-12)
    assert base.expressions[0] == "Izz_1 + 0.140625 m_2"


def test_change_of_basis_rejects_other_dynamics(planar):
    from tarek import ModelError

    base = base_parameters(planar)
    with pytest.raises(ModelError, match="does not describe the same dynamics"):
        change_of_basis(planar, base, lambda q, v, a: np.column_stack([a, a * 2, v, v**2]))
