"""The operating region (:func:`tarek.control.bounds.operating_region`) is computed once per
process for its trajectory's content: checked against the region computed by hand from the
trajectory's samples (exactly: the same floats), for the trajectory it was cached for and for
trajectories that differ from it in one way each (a number, the profile's kind with the same
numbers, an offset, the duration, the margin, the sin/cos), none of them served the cached
region; a caller that changes the region it got does not change the next one; and a trajectory
that is not a JointTrajectory (any callable, a subclass) is sampled every time."""

import numpy as np
import pytest

from tarek.blocks import trajectories as tr
from tarek.control.bounds import operating_region


def _by_hand(trajectory, duration, margin=0.1, samples=20001):
    q, v, a = trajectory(np.linspace(0.0, duration, samples))
    return q.min(axis=0), q.max(axis=0), (1 + margin) * np.abs(v).max(axis=0), (1 + margin) * np.abs(a).max(axis=0)


def _same(region, expected) -> bool:
    got = (region.q_min, region.q_max, region.v_max, region.a_max)
    return all(np.array_equal(x, y) for x, y in zip(got, expected, strict=True))


def _difficult(center=0.3, amplitude=0.1, offsets=(0.0, 0.0)):
    return tr.JointTrajectory([tr.Difficult(center, amplitude)] * 2, offsets)


@pytest.mark.parametrize(
    "other, duration, margin",
    [
        (_difficult(amplitude=0.11), 6.28, 0.1),
        (_difficult(offsets=(0.0, 0.05)), 6.28, 0.1),
        (_difficult(), 3.0, 0.1),
        (_difficult(), 6.28, 0.2),
        (tr.JointTrajectory([tr.Difficult(0.3, 0.1), tr.Difficult(0.3, 0.12)]), 6.28, 0.1),
        (tr.JointTrajectory([tr.Simple(0.3, 0.1, 3.0, 0.0)] * 2), 6.28, 0.1),  # Quintic's fields, Simple's kind
        (tr.JointTrajectory([tr.Quintic(0.3, 0.1, 3.0, 0.0)] * 2), 6.28, 0.1),
        (_difficult().as_generated(), 6.28, 0.1),  # the generated code's sin/cos
    ],
)
def test_the_cached_region_is_the_trajectorys_own(other, duration, margin):
    base = _difficult()
    first = operating_region(base, 6.28)
    assert _same(first, _by_hand(base, 6.28))
    assert _same(operating_region(_difficult(), 6.28), _by_hand(base, 6.28))  # an equal trajectory: the cache
    assert _same(operating_region(other, duration, margin), _by_hand(other, duration, margin))
    assert _same(operating_region(base, 6.28), _by_hand(base, 6.28))


def test_changing_a_region_does_not_change_the_next():
    base = _difficult()
    region = operating_region(base, 6.28)
    region.q_min[:] = 99.0
    region.a_max[:] *= 2.0
    assert _same(operating_region(base, 6.28), _by_hand(base, 6.28))


class _Pose:
    """A callable trajectory of one's own: one pose, which the test moves."""

    def __init__(self, q):
        self.q = np.asarray(q, float)

    def __call__(self, t):
        z = np.zeros((np.atleast_1d(t).size, self.q.size))
        return self.q + z, z, z


class _Shifted(tr.JointTrajectory):
    shift = 0.0

    def __call__(self, t):
        q, v, a = super().__call__(t)
        return q + self.shift, v, a


def test_other_trajectories_are_sampled_every_time():
    pose = _Pose([0.1, 0.2])
    assert np.array_equal(operating_region(pose, 1.0).q_min, [0.1, 0.2])
    pose.q = np.array([0.5, 0.6])
    assert np.array_equal(operating_region(pose, 1.0).q_max, [0.5, 0.6])
    shifted = _Shifted([tr.Difficult(0.3, 0.1)] * 2)
    assert _same(operating_region(shifted, 6.28), _by_hand(shifted, 6.28))
    shifted.shift = 1.0
    assert _same(operating_region(shifted, 6.28), _by_hand(shifted, 6.28))
