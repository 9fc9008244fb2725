"""The extended Kalman filter's matrix algebra, compiled with Numba.

The filter's matrices are small (8 x 8 for the two-link arm), so in NumPy each of the
thirty-odd products and sums of a step costs its ~0.7 us call overhead rather than its
arithmetic. These three kernels do a whole stage in one call; the equations are those of
:mod:`tarek.estimation.ekf`, whose docstring derives them. Pinocchio's calls (ABA derivatives,
regressor) stay in Python and hand their arrays in. ``cache=True`` keeps the machine code
next to this file, so only the first import on a machine compiles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["linearization", "propagate", "correct"]


@njit(cache=True)
def linearization(v, ddq, sigma, dsigma, da_dq, da_dv, Minv, Y, L, viscous):
    """f = [v, ddq, sigma] and F = df/dx for x = [q, v, theta].

    ``da_dq``, ``da_dv``, ``Minv`` from ABA derivatives without friction, ``Y`` the standard
    regressor at (q, v, ddq), ``L`` d theta_std / d theta, ``viscous`` per joint (zeros: none),
    ``dsigma`` the diagonal of d sigma / d theta. Blocks (eqs. 9.9-9.12):
    [[0, I, 0], [da/dq, da/dv - M^-1 diag(viscous), -M^-1 Y L], [0, 0, diag(dsigma)]].
    """
    n = v.size
    p = L.shape[1]
    N = 2 * n + p
    F = np.zeros((N, N))
    f = np.empty(N)
    da_dtheta = -(Minv @ (Y @ L))
    for i in range(n):
        f[i] = v[i]
        f[n + i] = ddq[i]
        F[i, n + i] = 1.0
        for j in range(n):
            F[n + i, j] = da_dq[i, j]
            F[n + i, n + j] = da_dv[i, j] - Minv[i, j] * viscous[j]
        for j in range(p):
            F[n + i, 2 * n + j] = da_dtheta[i, j]
    for i in range(p):
        f[2 * n + i] = sigma[i]
        F[2 * n + i, 2 * n + i] = dsigma[i]
    return F, f


@njit(cache=True)
def propagate(x, P, F, f, Minv, q1T, q2T, T):
    """Mean x + T f + T^2/2 F f and covariance Phi P Phi^T + G Q G^T T over one period T,
    with Phi = I + F T + (F T)^2 / 2; ``q1T`` = Q1 T (torque noise, entering through M^-1),
    ``q2T`` = Q2 T (parameter random walk). Returns new arrays."""
    N = x.size
    n = Minv.shape[0]
    x_new = x + T * f + (0.5 * T * T) * (F @ f)
    FT = F * T
    Phi = FT @ (0.5 * FT)
    for i in range(N):
        Phi[i, i] += 1.0
    Phi += FT
    P_new = Phi @ (P @ Phi.T)
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += Minv[i, k] * q1T[k] * Minv[j, k]
            P_new[n + i, n + j] += s
    for i in range(N - 2 * n):
        P_new[2 * n + i, 2 * n + i] += q2T[i]
    return x_new, P_new


@njit(cache=True)
def correct(x, P, z, R):
    """Measurement update for z = q + noise (H = [I 0 0], variances R), Joseph form
    (I - K H) P (I - K H)^T + K R K^T written out as P - K P_top - (K P_top)^T + K S K^T,
    symmetrized. Returns the new mean, covariance and the innovation's NIS."""
    n = z.size
    S = P[:n, :n].copy()
    for i in range(n):
        S[i, i] += R[i]
    S_inv = np.linalg.inv(S)
    K = np.ascontiguousarray(P[:, :n]) @ S_inv
    innovation = z - x[:n]
    x_new = x + K @ innovation
    KP = K @ np.ascontiguousarray(P[:n, :])
    P_new = P - KP - KP.T + (K @ S) @ K.T
    P_new = 0.5 * (P_new + P_new.T)
    return x_new, P_new, innovation @ (S_inv @ innovation)
