"""Identification data: recordings (raw samples), CSV reading, zero-phase differentiation.

A :class:`Recording` holds uniformly sampled time ``t`` (N,) s, positions ``q`` (N x n) rad
and torques ``tau`` (N x n) N m, optionally velocities ``v`` (rad/s) and accelerations
``a`` (rad/s^2). :func:`process` turns it into :class:`Samples` (q, v, a, tau all given)
for the least squares:

* ``savgol`` (default): Savitzky-Golay filter, a least-squares polynomial of order
  ``polyorder`` fitted over a centred window of ``window_s`` seconds, evaluated and
  differentiated at the window's centre (``scipy.signal.savgol_filter`` with deriv 0, 1, 2).
  The window is symmetric, so the filter has zero phase: no delay between q, v, a and tau.
* ``butterworth``: a Butterworth low-pass of order ``order`` at ``cutoff_hz`` run forward
  and backward (``scipy.signal.filtfilt``, zero phase, squared magnitude), then central
  differences (``numpy.gradient``, also zero phase) for v and a.

The torques pass through the same filter as the positions (deriv 0), so that both sides of
``tau = Y(q, v, a) theta`` see the same smoothing. Given velocities replace the first
derivative (a is then differentiated from them). The first and last half window of samples,
where the filter sees only one side, are dropped. Finally the samples are decimated (every
``decimate``-th kept; default: one per filter window, so that no two kept samples share raw
data) so that the rows of the least squares are independent, as its covariance assumes:
with a quarter window the reported standard deviations came out about 2x too small. A short
log would keep too few samples that way (3 s with a 0.2 s window: 11, for a 7-joint arm's 43
parameters): with ``min_kept`` the default step shrinks until at least that many samples are
kept (down to every sample); rows then share filter windows and the standard deviations are
too small by about sqrt(window / step).
``near_reversal`` marks, per joint, the samples within half a window of a velocity reversal
(where the filter smooths the jump of Coulomb friction; the friction fit leaves them out).

Logs (``tarek run``'s ``timeseries.csv``, a robot's own, one file or several) are read by
:mod:`tarek.identification.logs`, which resamples them onto a uniform clock. Every problem
(missing columns, NaN, non-uniform time, too few samples) raises :class:`DataError` naming the
file and what is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from tarek.errors import DataError

__all__ = ["Recording", "Samples", "process", "default_step", "MIN_SAMPLES"]

#: Fewest raw samples a recording must have (before filtering and decimation).
MIN_SAMPLES = 20


@dataclass
class Recording:
    """Raw, uniformly sampled data (SI units); ``v``/``a`` may be ``None`` (derived)."""

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    v: np.ndarray | None = None
    a: np.ndarray | None = None
    source: str = "data"

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.q, self.tau = np.atleast_2d(np.asarray(self.q, float)), np.atleast_2d(np.asarray(self.tau, float))
        self.v = None if self.v is None else np.atleast_2d(np.asarray(self.v, float))
        self.a = None if self.a is None else np.atleast_2d(np.asarray(self.a, float))
        N = len(self.t)
        for name in ("q", "tau", "v", "a"):
            x = getattr(self, name)
            if x is not None and (x.shape[0] != N or x.shape[1] != self.q.shape[1]):
                raise DataError(f"{self.source}: {name} has shape {x.shape}, expected ({N}, {self.q.shape[1]})")
        _check_finite(self)
        _check_time(self)

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    def split(self, fraction: float) -> tuple[Recording, Recording]:
        """(first 1 - fraction, last fraction) of the samples, e.g. for fitting and validation."""
        if not 0 < fraction < 1:
            raise DataError(f"validation fraction must be between 0 and 1, got {fraction}")
        k = int(round(len(self.t) * (1 - fraction)))
        pick = lambda x, s: None if x is None else x[s]  # noqa: E731
        parts = []
        for s, label in ((slice(0, k), "fitting part"), (slice(k, None), "validation part")):
            parts.append(
                Recording(
                    self.t[s], self.q[s], self.tau[s], pick(self.v, s), pick(self.a, s), f"{self.source} ({label})"
                )
            )
        return parts[0], parts[1]


@dataclass
class Samples:
    """Processed samples for the least squares: every signal (N x n) SI, ``t`` (N,) s."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    method: str = "exact"
    decimate: int = 1
    near_reversal: np.ndarray | None = None  # (N x n) bool: a velocity reversal of the joint within half a window

    @property
    def count(self) -> int:
        return len(self.t)


def _check_finite(rec: Recording) -> None:
    bad = np.zeros(len(rec.t), dtype=bool) | ~np.isfinite(rec.t)
    for x in (rec.q, rec.tau, rec.v, rec.a):
        if x is not None:
            bad |= ~np.isfinite(x).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        shown = ", ".join(str(r + 1) for r in rows[:5]) + (", ..." if len(rows) > 5 else "")
        raise DataError(
            f"{rec.source}: {len(rows)} samples contain NaN or infinite values (sample {shown}; "
            "1-based, header not counted); remove or interpolate them"
        )


def _check_time(rec: Recording) -> None:
    if len(rec.t) < MIN_SAMPLES:
        raise DataError(
            f"{rec.source}: too short: {len(rec.t)} samples, at least {MIN_SAMPLES} are needed "
            "(and enough motion to excite every base parameter)"
        )
    dt = np.diff(rec.t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise DataError(
            f"{rec.source}: time must increase strictly; sample {k + 2} (t = {rec.t[k + 1]:.6g} s) "
            f"does not come after sample {k + 1} (t = {rec.t[k]:.6g} s)"
        )
    step = (rec.t[-1] - rec.t[0]) / (len(rec.t) - 1)
    if np.abs(dt - step).max() > 1e-3 * step:
        raise DataError(
            f"{rec.source}: the samples must be uniformly spaced in time (step {step:.6g} s on average, "
            f"between {dt.min():.6g} and {dt.max():.6g} s); resample them first"
        )


def _odd_window(window_s: float, dt: float, polyorder: int) -> int:
    w = int(round(window_s / dt))
    w += 1 - w % 2
    if w <= polyorder + 1:
        w = polyorder + 2 + (polyorder % 2)  # smallest odd window above the order
    return w


def default_step(window: int, available: int, min_kept: int = 0) -> int:
    """The default decimation: one sample per filter window of ``window`` samples, or the largest
    step that still keeps ``min_kept`` of the ``available`` samples (at least 1: every sample)."""
    if min_kept <= 0:
        return window
    return max(1, min(window, available // min_kept))


def process(
    rec: Recording,
    method: str = "savgol",
    window_s: float = 0.2,
    polyorder: int = 4,
    cutoff_hz: float = 10.0,
    order: int = 4,
    decimate: int | None = None,
    min_kept: int = 0,
) -> Samples:
    """Filter, differentiate, trim the edges and decimate a recording (module docstring);
    ``min_kept``: the fewest samples the default decimation (``decimate=None``) keeps."""
    dt, N = rec.dt, len(rec.t)
    if method == "savgol":
        w = _odd_window(window_s, dt, polyorder)
        if w > N:
            raise DataError(
                f"{rec.source}: too short: {N} samples ({N * dt:.3g} s) for a Savitzky-Golay window of "
                f"{w} samples ({w * dt:.3g} s)"
            )

        def smooth(x, deriv=0):
            return signal.savgol_filter(x, w, polyorder, deriv=deriv, delta=dt, axis=0, mode="interp")

        q = smooth(rec.q)
        if rec.v is not None:
            v = smooth(rec.v)
            a = smooth(rec.v, 1) if rec.a is None else smooth(rec.a)
        else:
            v = smooth(rec.q, 1)
            a = smooth(rec.q, 2) if rec.a is None else smooth(rec.a)
        tau = smooth(rec.tau)
        edge = w // 2
    elif method == "butterworth":
        nyquist = 0.5 / dt
        if not 0 < cutoff_hz < nyquist:
            raise DataError(
                f"{rec.source}: cutoff_hz must be between 0 and the Nyquist frequency {nyquist:.6g} Hz, got {cutoff_hz}"
            )
        b, a_coef = signal.butter(order, cutoff_hz / nyquist)
        edge = int(math.ceil(2.0 / (cutoff_hz * dt)))
        if N <= 3 * max(len(b), edge) + 2:
            raise DataError(f"{rec.source}: too short: {N} samples ({N * dt:.3g} s) for a {cutoff_hz:g} Hz filter")

        def smooth(x, deriv=0):
            return signal.filtfilt(b, a_coef, x, axis=0)

        q = smooth(rec.q)
        v = smooth(rec.v) if rec.v is not None else np.gradient(q, dt, axis=0)
        a = smooth(rec.a) if rec.a is not None else np.gradient(v, dt, axis=0)
        tau = smooth(rec.tau)
        w = 2 * edge + 1
    else:
        raise DataError(f"unknown differentiation method {method!r}; allowed: savgol, butterworth")
    step = default_step(w, N - 2 * edge, min_kept) if decimate is None else int(decimate)
    if step < 1:
        raise DataError(f"decimate must be >= 1, got {decimate}")
    keep = slice(edge, N - edge, step)
    reversal = np.zeros(v.shape, dtype=bool)
    flips = np.signbit(v[1:]) != np.signbit(v[:-1])
    for j in range(v.shape[1]):
        for k in np.flatnonzero(flips[:, j]):
            reversal[max(0, k - edge) : k + edge + 2, j] = True
    t = rec.t[keep]
    if len(t) < 2:
        raise DataError(
            f"{rec.source}: too short: {N} samples ({N * dt:.3g} s) leave nothing after removing the "
            f"filter's edges ({edge} samples at each end)"
        )
    return Samples(t, q[keep], v[keep], a[keep], tau[keep], method, step, reversal[keep])
