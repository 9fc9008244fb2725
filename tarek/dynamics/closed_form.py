"""Closed-form dynamics of the dissertation's two-link arms, derived anew.

Two models, both ``M(q) a + C(q, v) v + g(q) = tau`` with ``q = [q1, q2]``, q2
relative to link 1:

* :class:`PointMassArm` - chapter II: point masses m1, m2 at the ends of massless
  links l1, l2 moving in a vertical plane; q = 0 is both links horizontal and the
  potential energy is ``m1 g l1 sin q1 + m2 g (l1 sin q1 + l2 sin(q1 + q2))``.
* :class:`PlanarArm` - section 9.4: a horizontal arm written in the base
  parameters p1..p4 (no gravity).

Derivation (Lagrange, eq. 2.2). For the point-mass arm
``K = 1/2 (m1 + m2) l1^2 v1^2 + 1/2 m2 l2^2 (v1 + v2)^2 + m2 l1 l2 (v1^2 + v1 v2) cos q2``, hence

    M11 = (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 cos q2
    M12 = m2 l2^2 + m2 l1 l2 cos q2,        M22 = m2 l2^2
    C v = [ -m2 l1 l2 sin q2 (2 v1 v2 + v2^2),
             m2 l1 l2 sin q2 v1^2 ]
    g   = [ (m1 + m2) g l1 cos q1 + m2 g l2 cos(q1 + q2),
             m2 g l2 cos(q1 + q2) ]

Errata of the printed equations (do not copy them):

* (2.17), (2.21), (2.22) square (v1 + v2) and (a1 + a2) where no square belongs;
  (2.17) has ``theta2`` for ``a2``.
* (2.19) and (2.25): the first Coriolis entry carries a ``+`` sign (the print
  of (2.25)) where ``-m2 l1 l2 sin q2 (2 v1 v2 + v2^2)`` is right; (2.19) itself
  has the right sign.
* (2.24) and (2.25): the second Coriolis entry is printed ``m2 l1 l2 sin q2``;
  it is ``m2 l1 l2 sin q2 * v1^2``.
* (2.25): the first gravity entry has ``cos(theta2)``; it is ``cos(q1)``.
* (2.13) labels link 2's potential energy P1; it is P2.

For the planar arm (section 9.4) with p1 = m1 (c1^2 + o1^2) + I1 + m2 l1^2,
p2 = m2 (c2^2 + o2^2) + I2, p3 = m2 l1 c2, p4 = m2 l1 o2 (the print repeats
the label p3 for p4) the printed M and V are right:

    M11 = p1 + p2 + 2 (p3 cos q2 - p4 sin q2),  M12 = p2 + p3 cos q2 - p4 sin q2,  M22 = p2
    C v = [ -b v2 (2 v1 + v2), b v1^2 ],  b = p3 sin q2 + p4 cos q2

All functions take one state (vectors of 2) and return NumPy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PointMassArm", "PlanarArm"]


@dataclass(frozen=True)
class PointMassArm:
    """Chapter II arm: point masses at the link ends, vertical plane (Table 7.1 exact model by default)."""

    m1: float = 3.0
    m2: float = 2.0
    l1: float = 0.375
    l2: float = 0.25
    g: float = 9.81

    def mass_matrix(self, q) -> np.ndarray:
        m1, m2, l1, l2 = self.m1, self.m2, self.l1, self.l2
        c2 = np.cos(q[1])
        m12 = m2 * l2**2 + m2 * l1 * l2 * c2
        return np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m12], [m12, m2 * l2**2]])

    def coriolis(self, q, v) -> np.ndarray:
        h = self.m2 * self.l1 * self.l2 * np.sin(q[1])
        return np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])

    def gravity(self, q) -> np.ndarray:
        m1, m2, l1, l2, g = self.m1, self.m2, self.l1, self.l2, self.g
        c12 = np.cos(q[0] + q[1])
        return np.array([(m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * c12, m2 * g * l2 * c12])

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        return self.mass_matrix(q) @ a + self.coriolis(q, v) + self.gravity(q)

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        return np.linalg.solve(self.mass_matrix(q), tau - self.coriolis(q, v) - self.gravity(q))


@dataclass(frozen=True)
class PlanarArm:
    """Section 9.4 arm in its base parameters ``p = [p1, p2, p3, p4]`` (kg m^2), horizontal plane."""

    p: tuple[float, float, float, float] = (0.24, 0.06, 0.09, 0.0)

    def mass_matrix(self, q) -> np.ndarray:
        p1, p2, p3, p4 = self.p
        k = p3 * np.cos(q[1]) - p4 * np.sin(q[1])
        return np.array([[p1 + p2 + 2 * k, p2 + k], [p2 + k, p2]])

    def coriolis(self, q, v) -> np.ndarray:
        _, _, p3, p4 = self.p
        b = p3 * np.sin(q[1]) + p4 * np.cos(q[1])
        return np.array([-b * v[1] * (2 * v[0] + v[1]), b * v[0] ** 2])

    def gravity(self, q) -> np.ndarray:
        return np.zeros(2)

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        return self.mass_matrix(q) @ a + self.coriolis(q, v)

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        return np.linalg.solve(self.mass_matrix(q), tau - self.coriolis(q, v))

    @staticmethod
    def regressor(q, v, a) -> np.ndarray:
        """Y_p (2 x 4) with tau = Y_p @ p: the dynamics are linear in p1..p4."""
        c, s = np.cos(q[1]), np.sin(q[1])
        a1, a2 = a
        v1, v2 = v
        return np.array(
            [
                [a1, a1 + a2, c * (2 * a1 + a2) - s * v2 * (2 * v1 + v2), -s * (2 * a1 + a2) - c * v2 * (2 * v1 + v2)],
                [0.0, a1 + a2, c * a1 + s * v1**2, -s * a1 + c * v1**2],
            ]
        )
