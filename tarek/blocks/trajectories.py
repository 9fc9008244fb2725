"""Desired joint trajectories: q_ref(t), v_ref(t), a_ref(t), vectorized over time.

A :class:`Profile` is one joint's scalar trajectory (radians); a
:class:`JointTrajectory` stacks one profile per joint, each with an offset.
Calling either with a scalar time returns arrays of shape ``(n,)``; with an array
of times ``(len(t), n)`` (a profile: ``(len(t),)``). Each profile's formulas are written once,
in ``_evaluate(t, xp)``, for NumPy arrays (``xp = numpy``) and for one float time (``xp`` =
:class:`_Scalar`, the same few functions from :mod:`math`: NumPy's per-call overhead made a
single sample of the difficult trajectory cost 18 us).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, cast

import casadi as ca
import numpy as np

from tarek.errors import ModelError
from tarek.spec import PerJoint, Strict, spec_field

__all__ = [
    "Profile",
    "Difficult",
    "Quintic",
    "Fourier",
    "Constant",
    "Simple",
    "JointTrajectory",
    "simple_trajectory",
    "PROFILES",
]


class _Scalar:
    """The NumPy functions the profiles use, for a float argument."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)

    @staticmethod
    def clip(x, low, high) -> Any:
        return min(max(x, low), high)

    @staticmethod
    def where(condition, x, y) -> Any:
        return x if condition else y

    @staticmethod
    def logical_and(a, b) -> Any:
        return a and b

    @staticmethod
    def full_like(t, value) -> Any:
        return value

    @staticmethod
    def zeros_like(t) -> Any:
        return 0.0


class _Symbolic:
    """The same functions for CasADi expressions (the compiled pipeline)."""

    cos = staticmethod(ca.cos)
    sin = staticmethod(ca.sin)

    @staticmethod
    def clip(x, low, high) -> Any:
        return ca.fmin(ca.fmax(x, low), high)

    @staticmethod
    def where(condition, x, y) -> Any:
        return ca.if_else(condition, x, y)

    @staticmethod
    def logical_and(a, b) -> Any:
        return ca.logic_and(a, b)

    @staticmethod
    def full_like(t, value) -> Any:
        return value + 0 * t

    @staticmethod
    def zeros_like(t) -> Any:
        return 0 * t


class Profile:
    """One joint's trajectory. Subclasses implement ``_evaluate(t, xp)`` (see the module docstring).

    ``kind`` is the profile's ``type:`` in a config, ``spec`` its schema there (:mod:`tarek.config`)
    and ``from_spec`` builds it from a validated entry (degrees converted); :data:`PROFILES`
    registers every kind. Every field of a profile is a number or a tuple of numbers: ``parameters()`` flattens them,
    and ``symbolic(t, p)`` evaluates the same formulas on CasADi expressions with those numbers
    replaced by the entries of ``p`` (runtime parameters of the compiled pipeline).
    """

    kind: ClassVar[str]
    spec: ClassVar[type]

    @classmethod
    def from_spec(cls, spec) -> Profile:
        raise NotImplementedError

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), velocity (rad/s), acceleration (rad/s^2) at times ``t`` (s)."""
        return self._evaluate(np.asarray(t, dtype=float), np)

    def at(self, t: float) -> tuple[float, float, float]:
        """Position, velocity and acceleration at one time ``t`` (s), as floats."""
        return self._evaluate(float(t), _Scalar)

    def _evaluate(self, t, xp):
        raise NotImplementedError

    def parameters(self) -> np.ndarray:
        """Every number of the profile, in field order (tuples flattened)."""
        values: list[float] = []
        for f in dataclasses.fields(self):  # type: ignore[arg-type]  # every Profile subclass is a dataclass
            x = getattr(self, f.name)
            values.extend(x if isinstance(x, tuple) else (x,))
        return np.array(values, dtype=float)

    def symbolic(self, t, p) -> tuple[Any, Any, Any]:
        """(q, v, a) as CasADi expressions of time ``t`` and parameters ``p`` (``parameters()`` order)."""
        copy = object.__new__(type(self))  # skips __post_init__'s checks, which need numbers
        k = 0
        for f in dataclasses.fields(cast(Any, self)):  # every profile is a dataclass
            x = getattr(self, f.name)
            width = len(x) if isinstance(x, tuple) else 1
            value = tuple(p[k + i] for i in range(width)) if isinstance(x, tuple) else p[k]
            object.__setattr__(copy, f.name, value)
            k += width
        return copy._evaluate(t, _Symbolic)


# ---------------------------------------------------------------- config specs (degrees)
class _ProfileBase(Strict):
    offset_deg: PerJoint = spec_field(0.0, "deg", "added to the profile; a list gives one offset per joint")


class DifficultSpec(_ProfileBase):
    """The difficult trajectory of eqs. (7.1)-(7.3): center + amplitude (cos t + cos 3t)."""

    type: Literal["difficult"]
    center_deg: float = spec_field(15.0, "deg", "center of the motion")
    amplitude_deg: float = spec_field(5.0, "deg", "amplitude of each cosine")


class SimpleSpec(_ProfileBase):
    """The simple trajectory of section 7.2.1: 15 deg to 75 deg in 3 s (quintic)."""

    type: Literal["simple"]


class QuinticSpec(_ProfileBase):
    """Point to point with zero velocity and acceleration at both ends."""

    type: Literal["quintic"]
    start_deg: float = spec_field(..., "deg", "start position")
    end_deg: float = spec_field(..., "deg", "end position")
    duration_s: float = spec_field(..., "s", "time to go from start to end", gt=0)
    start_time_s: float = spec_field(0.0, "s", "when the motion begins", ge=0)


class FourierSpec(_ProfileBase):
    """Finite Fourier series offset + sum_k a_k sin(2 pi k f t) + b_k cos(2 pi k f t)."""

    type: Literal["fourier"]
    frequency_hz: float = spec_field(..., "Hz", "base frequency f", gt=0)
    sin_deg: list[float] = spec_field([], "deg", "sine amplitudes a_1, a_2, ...")
    cos_deg: list[float] = spec_field([], "deg", "cosine amplitudes b_1, b_2, ...")


class ConstantSpec(_ProfileBase):
    """A set-point."""

    type: Literal["constant"]
    value_deg: float = spec_field(0.0, "deg", "the set-point")


@dataclass(frozen=True)
class Difficult(Profile):
    """The "difficult trajectory" of eqs. (7.1)-(7.3): center + amplitude (cos t + cos 3t).

    With the dissertation's center 15 deg and amplitude 5 deg it starts at rest at 25 deg
    and reverses direction five times in 2 pi seconds."""

    center: float = np.deg2rad(15.0)
    amplitude: float = np.deg2rad(5.0)
    kind: ClassVar[str] = "difficult"
    spec: ClassVar[type] = DifficultSpec

    @classmethod
    def from_spec(cls, spec) -> Difficult:
        return cls(np.deg2rad(spec.center_deg), np.deg2rad(spec.amplitude_deg))

    def _evaluate(self, t, xp):
        A = self.amplitude
        c1, c3 = xp.cos(t), xp.cos(3 * t)
        return (
            self.center + A * (c1 + c3),
            -A * (xp.sin(t) + 3 * xp.sin(3 * t)),
            -A * (c1 + 9 * c3),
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
    kind: ClassVar[str] = "quintic"
    spec: ClassVar[type] = QuinticSpec

    @classmethod
    def from_spec(cls, spec) -> Quintic:
        return cls(np.deg2rad(spec.start_deg), np.deg2rad(spec.end_deg), spec.duration_s, spec.start_time_s)

    def __post_init__(self):
        if not self.duration > 0:
            raise ModelError(f"quintic duration must be > 0 s, got {self.duration}")

    def _evaluate(self, t, xp):
        T = self.duration
        s = xp.clip((t - self.t0) / T, 0.0, 1.0)
        inside = xp.logical_and((t - self.t0) > 0, (t - self.t0) < T)
        d = self.end - self.start
        q = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = xp.where(inside, d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T, 0.0)
        a = xp.where(inside, d * (60 * s - 180 * s**2 + 120 * s**3) / T**2, 0.0)
        return q, v, a


@dataclass(frozen=True)
class Simple(Quintic):
    """The "simple trajectory" of section 7.2.1: 15 deg to 75 deg in 3 s, smoothly (quintic)."""

    start: float = np.deg2rad(15.0)
    end: float = np.deg2rad(75.0)
    duration: float = 3.0
    kind: ClassVar[str] = "simple"
    spec: ClassVar[type] = SimpleSpec

    @classmethod
    def from_spec(cls, spec) -> Simple:
        return cls()


def simple_trajectory() -> Simple:
    """The "simple trajectory" of section 7.2.1."""
    return Simple()


@dataclass(frozen=True)
class Fourier(Profile):
    """Finite Fourier series ``offset + sum_k a_k sin(k w t) + b_k cos(k w t)``, w = 2 pi f."""

    frequency: float
    sin: tuple[float, ...] = ()
    cos: tuple[float, ...] = ()
    offset: float = 0.0
    kind: ClassVar[str] = "fourier"
    spec: ClassVar[type] = FourierSpec

    @classmethod
    def from_spec(cls, spec) -> Fourier:
        return cls(spec.frequency_hz, tuple(np.deg2rad(spec.sin_deg)), tuple(np.deg2rad(spec.cos_deg)))

    def _evaluate(self, t, xp):
        q = xp.full_like(t, self.offset)
        v = xp.zeros_like(t)
        a = xp.zeros_like(t)
        w = 2 * np.pi * self.frequency
        for k in range(1, max(len(self.sin), len(self.cos)) + 1):
            ak = self.sin[k - 1] if k <= len(self.sin) else 0.0
            bk = self.cos[k - 1] if k <= len(self.cos) else 0.0
            wk = k * w
            s, c = xp.sin(wk * t), xp.cos(wk * t)
            q = q + ak * s + bk * c
            v = v + wk * (ak * c - bk * s)
            a = a - wk**2 * (ak * s + bk * c)
        return q, v, a


@dataclass(frozen=True)
class Constant(Profile):
    """A set-point."""

    value: float
    kind: ClassVar[str] = "constant"
    spec: ClassVar[type] = ConstantSpec

    @classmethod
    def from_spec(cls, spec) -> Constant:
        return cls(np.deg2rad(spec.value_deg))

    def _evaluate(self, t, xp):
        return xp.full_like(t, self.value), xp.zeros_like(t), xp.zeros_like(t)


#: Every profile kind by its config ``type:``.
PROFILES: dict[str, type[Profile]] = {cls.kind: cls for cls in (Difficult, Simple, Quintic, Fourier, Constant)}


class JointTrajectory:
    """One profile per joint plus a constant offset per joint (rad)."""

    def __init__(self, profiles: Sequence[Profile], offsets: Sequence[float] | None = None):
        self.profiles = list(profiles)
        self.n = len(self.profiles)
        self.offsets = np.zeros(self.n) if offsets is None else np.asarray(offsets, dtype=float)
        if self.offsets.shape != (self.n,):
            raise ModelError(f"need {self.n} offsets, got {self.offsets.shape}")

    def _unique_profiles(self) -> list[Profile]:
        """The distinct profile objects (one spec for every joint is one profile, one parameter set)."""
        unique: list[Profile] = []
        for profile in self.profiles:
            if not any(profile is u for u in unique):
                unique.append(profile)
        return unique

    def parameters(self) -> np.ndarray:
        """The distinct profiles' parameters, then the offsets (the layout ``symbolic`` reads)."""
        return np.concatenate([*(p.parameters() for p in self._unique_profiles()), self.offsets])

    def symbolic(self, t, p) -> tuple[Any, Any, Any]:
        """(q_ref, v_ref, a_ref) as CasADi column vectors of time ``t`` and parameters ``p``."""
        values, k = [], 0
        for profile in self._unique_profiles():
            width = profile.parameters().size
            values.append((profile, profile.symbolic(t, p[k : k + width])))
            k += width
        rows = [next(value for u, value in values if u is profile) for profile in self.profiles]
        q, v, a = (ca.vertcat(*(row[i] for row in rows)) for i in range(3))
        return q + p[k : k + self.n], v, a

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_ref, v_ref, a_ref) at ``t``: shape (n,) for a scalar, (len(t), n) for an array."""
        if isinstance(t, (float, int)):  # one sample (a pipeline stepping on its own, the FMU)
            q, v, a = (np.array(x) for x in zip(*(p.at(t) for p in self.profiles), strict=True))
            return q + self.offsets, v, a
        parts = [p.evaluate(t) for p in self.profiles]
        q, v, a = (np.stack([part[i] for part in parts], axis=-1) for i in range(3))
        return q + self.offsets, v, a
