"""Desired joint trajectories: q_ref(t), v_ref(t), a_ref(t), vectorized over time.

A :class:`Profile` is one joint's scalar trajectory (radians); a
:class:`JointTrajectory` stacks one profile per joint, each with an offset.
Calling either with a scalar time returns arrays of shape ``(n,)``; with an array
of times ``(len(t), n)`` (a profile: ``(len(t),)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = [
    "Profile",
    "Difficult",
    "Quintic",
    "Fourier",
    "Constant",
    "JointTrajectory",
    "simple_trajectory",
]


class Profile:
    """One joint's trajectory. Subclasses implement :meth:`evaluate`."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), velocity (rad/s), acceleration (rad/s^2) at times ``t`` (s)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Difficult(Profile):
    """The "difficult trajectory" of eqs. (7.1)-(7.3): center + amplitude (cos t + cos 3t).

    With the dissertation's center 15 deg and amplitude 5 deg it starts at rest at 25 deg
    and reverses direction five times in 2 pi seconds."""

    center: float = np.deg2rad(15.0)
    amplitude: float = np.deg2rad(5.0)

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        A = self.amplitude
        return (
            self.center + A * (np.cos(t) + np.cos(3 * t)),
            -A * (np.sin(t) + 3 * np.sin(3 * t)),
            -A * (np.cos(t) + 9 * np.cos(3 * t)),
        )


@dataclass(frozen=True)
class Quintic(Profile):
    """Point to point from ``start`` to ``end`` in ``duration`` s beginning at ``t0``,
    with zero velocity and acceleration at both ends (a quintic polynomial); it holds
    ``start`` before and ``end`` after."""

    start: float
    end: float
    duration: float
    t0: float = 0.0

    def __post_init__(self):
        if not self.duration > 0:
            raise ValueError(f"quintic duration must be > 0 s, got {self.duration}")

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        T = self.duration
        s = np.clip((t - self.t0) / T, 0.0, 1.0)
        inside = ((t - self.t0) > 0) & ((t - self.t0) < T)
        d = self.end - self.start
        q = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = np.where(inside, d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T, 0.0)
        a = np.where(inside, d * (60 * s - 180 * s**2 + 120 * s**3) / T**2, 0.0)
        return q, v, a


def simple_trajectory() -> Quintic:
    """The "simple trajectory" of section 7.2.1: 15 deg to 75 deg in 3 s, smoothly (quintic)."""
    return Quintic(np.deg2rad(15.0), np.deg2rad(75.0), 3.0)


@dataclass(frozen=True)
class Fourier(Profile):
    """Finite Fourier series ``offset + sum_k a_k sin(k w t) + b_k cos(k w t)``, w = 2 pi f."""

    frequency: float
    sin: tuple[float, ...] = ()
    cos: tuple[float, ...] = ()
    offset: float = 0.0

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        q = np.full_like(t, self.offset)
        v = np.zeros_like(t)
        a = np.zeros_like(t)
        w = 2 * np.pi * self.frequency
        for k in range(1, max(len(self.sin), len(self.cos)) + 1):
            ak = self.sin[k - 1] if k <= len(self.sin) else 0.0
            bk = self.cos[k - 1] if k <= len(self.cos) else 0.0
            wk = k * w
            s, c = np.sin(wk * t), np.cos(wk * t)
            q = q + ak * s + bk * c
            v = v + wk * (ak * c - bk * s)
            a = a - wk**2 * (ak * s + bk * c)
        return q, v, a


@dataclass(frozen=True)
class Constant(Profile):
    """A set-point."""

    value: float

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        return np.full_like(t, self.value), np.zeros_like(t), np.zeros_like(t)


class JointTrajectory:
    """One profile per joint plus a constant offset per joint (rad)."""

    def __init__(self, profiles: Sequence[Profile], offsets: Sequence[float] | None = None):
        self.profiles = list(profiles)
        self.n = len(self.profiles)
        self.offsets = np.zeros(self.n) if offsets is None else np.asarray(offsets, dtype=float)
        if self.offsets.shape != (self.n,):
            raise ValueError(f"need {self.n} offsets, got {self.offsets.shape}")

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_ref, v_ref, a_ref) at ``t``: shape (n,) for a scalar, (len(t), n) for an array."""
        parts = [p.evaluate(t) for p in self.profiles]
        q, v, a = (np.stack([part[i] for part in parts], axis=-1) for i in range(3))
        return q + self.offsets, v, a
