"""The extended Kalman filter's matrix algebra, compiled with Numba.

The filter's matrices are small (8 x 8 for the two-link arm), so in NumPy each of the
thirty-odd products and sums of a step costs its ~0.7 us call overhead rather than its
arithmetic. These three kernels do a whole stage in one call; the equations are those of
:mod:`tarek.estimation.ekf`, whose docstring derives them. Products of small matrices are
plain loops (BLAS's call and dispatch cost more than the arithmetic below ~16 x 16), larger
ones go to BLAS; the innovation covariance is inverted through its Cholesky factor.
Pinocchio's calls (ABA derivatives, regressor) stay in Python and hand their arrays in.
``cache=True`` keeps the machine code next to this file, so only the first import on a
machine compiles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["correct", "linearization", "propagate"]

#: Above this many multiply-adds a product goes to BLAS.
_BLAS_FROM = 4096


@njit(cache=True)
def _product(A, B):
    """A @ B for C-contiguous float arrays."""
    rows, inner, cols = A.shape[0], A.shape[1], B.shape[1]
    if rows * inner * cols > _BLAS_FROM:
        return A @ B
    out = np.zeros((rows, cols))
    for i in range(rows):
        for k in range(inner):
            a = A[i, k]
            if a != 0.0:
                for j in range(cols):
                    out[i, j] += a * B[k, j]
    return out


@njit(cache=True)
def _product_transposed(A, B):
    """A @ B.T for C-contiguous float arrays."""
    rows, inner, cols = A.shape[0], A.shape[1], B.shape[0]
    if rows * inner * cols > _BLAS_FROM:
        return A @ B.T
    out = np.empty((rows, cols))
    for i in range(rows):
        for j in range(cols):
            s = 0.0
            for k in range(inner):
                s += A[i, k] * B[j, k]
            out[i, j] = s
    return out


@njit(cache=True)
def _spd_inverse(S):
    """Inverse of a symmetric positive-definite matrix through its Cholesky factor L (S = L L^T)."""
    n = S.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            raise np.linalg.LinAlgError("innovation covariance is not positive definite")
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    Linv = np.zeros((n, n))  # lower triangular
    for j in range(n):
        Linv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Linv[k, j]
            Linv[i, j] = s / L[i, i]
    out = np.empty((n, n))  # S^-1 = L^-T L^-1
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(max(i, j), n):
                s += Linv[k, i] * Linv[k, j]
            out[i, j] = s
    return out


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
    da_dtheta = _product(np.ascontiguousarray(Minv), _product(np.ascontiguousarray(Y), L))
    for i in range(n):
        f[i] = v[i]
        f[n + i] = ddq[i]
        F[i, n + i] = 1.0
        for j in range(n):
            F[n + i, j] = da_dq[i, j]
            F[n + i, n + j] = da_dv[i, j] - Minv[i, j] * viscous[j]
        for j in range(p):
            F[n + i, 2 * n + j] = -da_dtheta[i, j]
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
    x_new = np.empty(N)
    for i in range(N):
        s = 0.0
        for j in range(N):
            s += F[i, j] * f[j]
        x_new[i] = x[i] + T * f[i] + (0.5 * T * T) * s
    FT = F * T
    Phi = _product(FT, 0.5 * FT)
    for i in range(N):
        Phi[i, i] += 1.0
    Phi += FT
    P_new = _product_transposed(_product(Phi, P), Phi)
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
    N = x.size
    S = P[:n, :n].copy()
    for i in range(n):
        S[i, i] += R[i]
    S_inv = _spd_inverse(S)
    K = _product(np.ascontiguousarray(P[:, :n]), S_inv)
    innovation = z - x[:n]
    x_new = x.copy()
    for i in range(N):
        for j in range(n):
            x_new[i] += K[i, j] * innovation[j]
    KP = _product(K, np.ascontiguousarray(P[:n, :]))
    KSK = _product_transposed(_product(K, S), K)
    P_new = np.empty((N, N))
    for i in range(N):
        for j in range(i, N):
            a = P[i, j] - KP[i, j] - KP[j, i] + KSK[i, j]
            b = P[j, i] - KP[j, i] - KP[i, j] + KSK[j, i]
            P_new[i, j] = P_new[j, i] = 0.5 * (a + b)
    nis = 0.0
    for i in range(n):
        for j in range(n):
            nis += innovation[i] * S_inv[i, j] * innovation[j]
    return x_new, P_new, nis
