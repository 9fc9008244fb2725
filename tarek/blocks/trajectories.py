"""Desired joint trajectories: q_ref(t), v_ref(t), a_ref(t), vectorized over time.

A :class:`Profile` is one joint's scalar trajectory (radians); a
:class:`JointTrajectory` stacks one profile per joint, each with an offset.
Calling either with a scalar time returns arrays of shape ``(n,)``; with an array
of times ``(len(t), n)`` (a profile: ``(len(t),)``). Each profile's formulas are written once,
in ``_evaluate(t, xp)``, for NumPy arrays (``xp = numpy``) and for one float time (``xp`` =
:class:`_Scalar`, the same few functions from :mod:`math`: NumPy's per-call overhead made a
single sample of the difficult trajectory cost 18 us). A pipeline's trajectory
(:meth:`JointTrajectory.as_generated`) takes sin and cos from :mod:`tarek.blocks.fast_trig`, the
generated code's own, so the references computed in Python (the vm backend's, a
co-simulation's) equal the compiled pipeline's bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, cast

import casadi as ca
import numpy as np
from pydantic import model_validator

from tarek.blocks import fast_trig
from tarek.errors import ModelError
from tarek.spec import PerJoint, Strict, spec_field

__all__ = [
    "Profile",
    "Difficult",
    "Quintic",
    "Fourier",
    "Constant",
    "Simple",
    "Step",
    "Ramp",
    "Waypoints",
    "TrapezoidalWaypoints",
    "Chirp",
    "ExponentialChirp",
    "JointTrajectory",
    "simple_trajectory",
    "PROFILES",
]


class _Scalar:
    """The NumPy functions the profiles use, for a float argument."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    exp = staticmethod(math.exp)
    log = staticmethod(math.log)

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


class _GeneratedScalar(_Scalar):
    """:class:`_Scalar` with the generated code's sin/cos (:mod:`tarek.blocks.fast_trig`)."""

    cos = staticmethod(fast_trig.cos)
    sin = staticmethod(fast_trig.sin)


class _GeneratedArray:
    """NumPy's functions with the generated code's sin/cos (:mod:`tarek.blocks.fast_trig`)."""

    cos = staticmethod(fast_trig.cos)
    sin = staticmethod(fast_trig.sin)
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    clip = staticmethod(np.clip)
    where = staticmethod(np.where)
    logical_and = staticmethod(np.logical_and)
    full_like = staticmethod(np.full_like)
    zeros_like = staticmethod(np.zeros_like)


class _Symbolic:
    """The same functions for CasADi expressions (the compiled pipeline)."""

    cos = staticmethod(ca.cos)
    sin = staticmethod(ca.sin)
    exp = staticmethod(ca.exp)
    log = staticmethod(ca.log)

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

    def evaluate(self, t, generated_trig: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), velocity (rad/s), acceleration (rad/s^2) at times ``t`` (s);
        ``generated_trig``: with the generated code's sin/cos (:mod:`tarek.blocks.fast_trig`)."""
        return self._evaluate(np.asarray(t, dtype=float), _GeneratedArray if generated_trig else np)

    def at(self, t: float, generated_trig: bool = False) -> tuple[float, float, float]:
        """Position, velocity and acceleration at one time ``t`` (s), as floats."""
        return self._evaluate(float(t), _GeneratedScalar if generated_trig else _Scalar)

    def _evaluate(self, t, xp):
        raise NotImplementedError

    def last_move(self) -> tuple[float, float, float] | None:
        """The profile's last move from rest to rest as (when it begins (s), from, to (rad)), for the
        step-response metrics (:mod:`tarek.outputs.step_response`); None: the profile has none
        (only steps and waypoints do)."""
        return None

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


class StepSpec(_ProfileBase):
    """A timed step from initial_deg to final_deg at time_s. With rise_s = 0 q_ref jumps (v_ref and
    a_ref stay 0: the controller sees the jump in q_ref only); rise_s > 0 makes it a quintic of
    that duration from time_s (zero velocity and acceleration at both ends)."""

    type: Literal["step"]
    initial_deg: float = spec_field(0.0, "deg", "position before the step")
    final_deg: float = spec_field(..., "deg", "position after the step")
    time_s: float = spec_field(
        ..., "s", "when the step begins (the position is final_deg from then on if rise_s = 0)", ge=0
    )
    rise_s: float = spec_field(0.0, "s", "0: a jump; > 0: a quintic rise of this duration", ge=0)


class RampSpec(_ProfileBase):
    """Constant velocity from start_time_s, for duration_s or until end_deg, holding before and
    after (a_ref = 0: the velocity jumps at both ends)."""

    type: Literal["ramp"]
    start_deg: float = spec_field(0.0, "deg", "position before the ramp")
    velocity_deg_s: float = spec_field(..., "deg/s", "the constant velocity (negative: downwards)")
    start_time_s: float = spec_field(0.0, "s", "when the ramp begins", ge=0)
    duration_s: float | None = spec_field(None, "s", "how long it moves; null: until end_deg", gt=0)
    end_deg: float | None = spec_field(None, "deg", "where it stops (instead of duration_s)")

    @model_validator(mode="after")
    def _duration_or_end(self):
        if (self.duration_s is None) == (self.end_deg is None):
            raise ValueError("a ramp takes one of duration_s and end_deg")
        if self.end_deg is not None and not (self.end_deg - self.start_deg) * self.velocity_deg_s > 0:
            raise ValueError(
                f"a ramp from start_deg = {self.start_deg:g} at velocity_deg_s = {self.velocity_deg_s:g} never reaches "
                f"end_deg = {self.end_deg:g}: give the velocity the sign of end_deg - start_deg"
            )
        return self


class WaypointsSpec(_ProfileBase):
    """Positions at given times, joined by point-to-point moves that stop at every waypoint
    (zero velocity there): quintic (zero acceleration too) or trapezoidal velocity profiles
    (accelerating at max_acceleration_deg_s2, cruising at the speed that arrives on time, which
    must be within max_velocity_deg_s). Before the first time the joint holds the first
    position, after the last the last."""

    type: Literal["waypoints"]
    times_s: list[float] = spec_field(..., "s", "when the joint is at each waypoint (increasing, >= 0)")
    positions_deg: list[float] = spec_field(..., "deg", "the waypoints, one per time")
    blend: Literal["quintic", "trapezoidal"] = spec_field("quintic", "", "the moves between waypoints")
    max_velocity_deg_s: float | None = spec_field(
        None,
        "deg/s",
        "trapezoidal: the highest cruise speed; null: the URDF's velocity limit of the joint (of a profile "
        "for every joint: the lowest)",
        gt=0,
    )
    max_acceleration_deg_s2: float | None = spec_field(
        None,
        "deg/s^2",
        "trapezoidal: the acceleration of every blend (required: a URDF has no acceleration limit)",
        gt=0,
    )

    @model_validator(mode="after")
    def _consistent(self):
        times = self.times_s
        if len(times) < 2 or len(times) != len(self.positions_deg):
            raise ValueError(
                f"waypoints need at least two times and one position per time, got {len(times)} times and "
                f"{len(self.positions_deg)} positions"
            )
        if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"waypoints' times_s must be >= 0 and increasing, got {times}")
        if self.blend == "trapezoidal" and self.max_acceleration_deg_s2 is None:
            raise ValueError("trapezoidal waypoints need max_acceleration_deg_s2 (a URDF has no acceleration limit)")
        return self


class ChirpSpec(_ProfileBase):
    """A frequency sweep amplitude sin(phi(t)) from start_time_s for duration_s, its frequency going
    from start_frequency_hz to end_frequency_hz linearly or exponentially in time; 0 before, the
    last position held after (the velocity jumps at both ends)."""

    type: Literal["chirp"]
    start_frequency_hz: float = spec_field(..., "Hz", "frequency at the start (> 0 for an exponential sweep)", ge=0)
    end_frequency_hz: float = spec_field(..., "Hz", "frequency at the end", gt=0)
    duration_s: float = spec_field(..., "s", "how long the sweep lasts", gt=0)
    amplitude_deg: float = spec_field(..., "deg", "amplitude of the sine")
    start_time_s: float = spec_field(0.0, "s", "when the sweep begins", ge=0)
    sweep: Literal["linear", "exponential"] = spec_field(
        "linear", "", "linear: f(t) = f0 + (f1 - f0) t / T; exponential: f(t) = f0 (f1 / f0)^(t / T)"
    )

    @model_validator(mode="after")
    def _exponential_needs_two_frequencies(self):
        if self.sweep == "exponential" and not (
            self.start_frequency_hz > 0 and self.start_frequency_hz != self.end_frequency_hz
        ):
            raise ValueError(
                "an exponential chirp needs start_frequency_hz > 0 and different from end_frequency_hz "
                f"(got {self.start_frequency_hz:g} and {self.end_frequency_hz:g}); a constant frequency is a linear one"
            )
        return self

    @property
    def highest_frequency_hz(self) -> float:
        return max(self.start_frequency_hz, self.end_frequency_hz)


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
        return _quintic(t, self.t0, self.duration, self.start, self.end, xp)


def _quintic(t, t0, T, start, end, xp):
    """From ``start`` to ``end`` in ``T`` > 0 s from ``t0``, zero velocity and acceleration at both
    ends; ``start`` before, ``end`` after (q, v, a)."""
    s = xp.clip((t - t0) / T, 0.0, 1.0)
    inside = xp.logical_and((t - t0) > 0, (t - t0) < T)
    d = end - start
    q = start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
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


#: the divisor a step's rise of 0 s is replaced by in the quintic (the jump itself is a ``where``)
_INSTANT = 1e-100


@dataclass(frozen=True)
class Step(Profile):
    """From ``initial`` to ``final`` (rad) at ``time`` (s). With ``rise = 0`` the position jumps
    there (it is ``final`` from ``time`` on) and the velocity and acceleration stay 0 (a jump's are
    impulses, which no feed-forward can apply: the controller sees the jump in q_ref); with
    ``rise > 0`` it is a quintic of ``rise`` s from ``time`` (zero velocity and acceleration at both ends)."""

    initial: float
    final: float
    time: float
    rise: float = 0.0
    kind: ClassVar[str] = "step"
    spec: ClassVar[type] = StepSpec

    @classmethod
    def from_spec(cls, spec) -> Step:
        return cls(np.deg2rad(spec.initial_deg), np.deg2rad(spec.final_deg), spec.time_s, spec.rise_s)

    def __post_init__(self):
        if not self.rise >= 0:
            raise ModelError(f"a step's rise must be >= 0 s, got {self.rise}")

    def _evaluate(self, t, xp):
        q, v, a = _quintic(t, self.time, xp.clip(self.rise, _INSTANT, math.inf), self.initial, self.final, xp)
        return xp.where(t >= self.time + self.rise, self.final, q), v, a

    def last_move(self) -> tuple[float, float, float]:
        return self.time, self.initial, self.final


@dataclass(frozen=True)
class Ramp(Profile):
    """``start`` (rad) until ``t0`` (s), then constant ``velocity`` (rad/s) for ``duration`` s,
    then holding (the acceleration is 0: the velocity jumps at both ends)."""

    start: float
    velocity: float
    duration: float
    t0: float = 0.0
    kind: ClassVar[str] = "ramp"
    spec: ClassVar[type] = RampSpec

    @classmethod
    def from_spec(cls, spec) -> Ramp:
        duration = spec.duration_s
        if duration is None:
            duration = (spec.end_deg - spec.start_deg) / spec.velocity_deg_s
        return cls(np.deg2rad(spec.start_deg), np.deg2rad(spec.velocity_deg_s), duration, spec.start_time_s)

    def __post_init__(self):
        if not self.duration > 0:
            raise ModelError(f"a ramp's duration must be > 0 s, got {self.duration}")

    def _evaluate(self, t, xp):
        moving = xp.logical_and(t >= self.t0, t < self.t0 + self.duration)
        q = self.start + self.velocity * xp.clip(t - self.t0, 0.0, self.duration)
        return q, xp.where(moving, self.velocity, 0.0), xp.zeros_like(t)


@dataclass(frozen=True)
class Waypoints(Profile):
    """At ``positions[i]`` (rad) at ``times[i]`` (s), stopping at each: quintic moves between
    consecutive waypoints (zero velocity and acceleration at every waypoint); the first position
    before the first time, the last after the last. Each move adds its displacement to the first
    position, so one formula covers every time."""

    times: tuple[float, ...]
    positions: tuple[float, ...]
    kind: ClassVar[str] = "waypoints"
    spec: ClassVar[type] = WaypointsSpec

    @classmethod
    def from_spec(cls, spec, max_velocity: float = math.inf) -> Waypoints:
        """The waypoints of ``spec``; a trapezoidal blend cruises at most at ``max_velocity``
        (rad/s; the spec's ``max_velocity_deg_s`` if it gives one)."""
        times, positions = (
            tuple(float(x) for x in spec.times_s),
            tuple(float(x) for x in np.deg2rad(spec.positions_deg)),
        )
        if spec.blend == "quintic":
            return cls(times, positions)
        limit = max_velocity if spec.max_velocity_deg_s is None else float(np.deg2rad(spec.max_velocity_deg_s))
        return TrapezoidalWaypoints.within(times, positions, limit, float(np.deg2rad(spec.max_acceleration_deg_s2)))

    def __post_init__(self):
        times = self.times
        if len(times) < 2 or len(times) != len(self.positions):
            raise ModelError(
                f"waypoints need at least two times and one position per time, got {len(times)} and "
                f"{len(self.positions)}"
            )
        if any(not b > a for a, b in zip(times, times[1:], strict=False)):
            raise ModelError(f"the waypoints' times must increase, got {times}")

    def _evaluate(self, t, xp):
        q, v, a = xp.full_like(t, self.positions[0]), xp.zeros_like(t), xp.zeros_like(t)
        for i in range(len(self.times) - 1):
            dq, dv, da = self._move(t, i, xp)
            q, v, a = q + dq, v + dv, a + da
        return q, v, a

    def _move(self, t, i, xp):
        """Move ``i``'s (q, v, a): 0 before it begins, its displacement after it ends."""
        return _quintic(
            t, self.times[i], self.times[i + 1] - self.times[i], 0.0, self.positions[i + 1] - self.positions[i], xp
        )

    def last_move(self) -> tuple[float, float, float] | None:
        """The last move that changes the position, until the end (the later ones hold it)."""
        for i in reversed(range(len(self.times) - 1)):
            if self.positions[i + 1] != self.positions[i]:
                return self.times[i], self.positions[i], self.positions[-1]
        return None


@dataclass(frozen=True)
class TrapezoidalWaypoints(Waypoints):
    """Waypoints joined by trapezoidal velocity profiles: move ``i`` accelerates at
    ``accelerations[i]`` (rad/s^2, signed; 0 for a move that holds) for ``blend_times[i]`` s,
    cruises, and decelerates for as long before the next waypoint. :meth:`within` makes them from
    velocity and acceleration limits."""

    accelerations: tuple[float, ...]
    blend_times: tuple[float, ...]

    @classmethod
    def within(
        cls, times: Sequence[float], positions: Sequence[float], max_velocity: float, max_acceleration: float
    ) -> TrapezoidalWaypoints:
        """Each move accelerating at ``max_acceleration`` (rad/s^2) and cruising at the speed that
        arrives on time (the slowest trapezoid that does: blend time t_b = (T - sqrt(T^2 - 4 D / a)) / 2
        for a distance D in T s); a ModelError when a move cannot be done in its time without
        cruising faster than ``max_velocity`` (rad/s) or accelerating faster."""
        if not max_acceleration > 0 or not max_velocity > 0:
            raise ModelError(
                f"trapezoidal waypoints need limits > 0, got {max_velocity} rad/s and {max_acceleration} rad/s^2"
            )
        accelerations, blends = [], []
        for i in range(len(times) - 1):
            T, d = times[i + 1] - times[i], positions[i + 1] - positions[i]
            D, a, v = abs(d), max_acceleration, max_velocity
            fastest = D / v + v / a if D >= v * v / a else 2 * math.sqrt(D / a)  # full speed reached, or not
            if T < fastest * (1 - 1e-12):
                raise ModelError(
                    f"waypoint move {i + 1} ({times[i]:g} s to {times[i + 1]:g} s, {np.rad2deg(d):+.4g} deg) takes "
                    f"{T:g} s, but within {np.rad2deg(v):.4g} deg/s and {np.rad2deg(a):.4g} deg/s^2 it needs at least "
                    f"{fastest:.4g} s: give it more time or raise the limits"
                )
            # (T - sqrt(T^2 - 4 D / a)) / 2 without its cancellation for short moves or overflow for long times
            blend = min(2 * D / a / (T * (1 + math.sqrt(max(0.0, 1 - 4 * D / a / T / T)))), 0.5 * T)
            accelerations.append(math.copysign(a, d) if D > 0 else 0.0)
            blends.append(blend if D > 0 else 0.0)
        return cls(tuple(times), tuple(positions), tuple(accelerations), tuple(blends))

    def __post_init__(self):
        super().__post_init__()
        moves = len(self.times) - 1
        if len(self.accelerations) != moves or len(self.blend_times) != moves:
            raise ModelError(f"{moves} moves need {moves} accelerations and blend times")
        for i in range(moves):
            T, d = self.times[i + 1] - self.times[i], self.positions[i + 1] - self.positions[i]
            a, blend = self.accelerations[i], self.blend_times[i]
            if not 0 <= blend <= 0.5 * T or abs(a * blend * (T - blend) - d) > 1e-9 * max(1.0, abs(d)):
                raise ModelError(
                    f"move {i + 1}: accelerating at {a} rad/s^2 for {blend} s of {T} s does not go {d} rad "
                    "(TrapezoidalWaypoints.within makes consistent moves)"
                )

    def _move(self, t, i, xp):
        """Speed a min(tau, t_b, T - tau) in the move (tau = t - t_i), integrated piece by piece."""
        T = self.times[i + 1] - self.times[i]
        a, blend = self.accelerations[i], self.blend_times[i]
        tau = t - self.times[i]
        up = xp.clip(tau, 0.0, blend)
        cruise = xp.clip(tau - blend, 0.0, T - 2 * blend)
        down = xp.clip(tau - (T - blend), 0.0, blend)
        q = a * (0.5 * up**2 + blend * cruise + blend * down - 0.5 * down**2)
        accelerating = xp.where(xp.logical_and(tau > 0, tau < blend), 1.0, 0.0)
        braking = xp.where(xp.logical_and(tau > T - blend, tau < T), 1.0, 0.0)
        return q, a * (up - down), a * (accelerating - braking)


@dataclass(frozen=True)
class Chirp(Profile):
    """A linear frequency sweep: ``amplitude sin(phi(tau))``, tau = t - t0 in [0, duration], the
    frequency f(tau) = phi'(tau) / (2 pi) going from ``f0`` to ``f1`` (Hz) linearly,
    phi = 2 pi (f0 tau + (f1 - f0) tau^2 / (2 duration)); 0 before ``t0``, the last position held
    after (the velocity jumps at both ends)."""

    f0: float
    f1: float
    duration: float
    amplitude: float
    t0: float = 0.0
    kind: ClassVar[str] = "chirp"
    spec: ClassVar[type] = ChirpSpec

    @classmethod
    def from_spec(cls, spec) -> Chirp:
        kind = ExponentialChirp if spec.sweep == "exponential" else Chirp
        return kind(
            spec.start_frequency_hz,
            spec.end_frequency_hz,
            spec.duration_s,
            np.deg2rad(spec.amplitude_deg),
            spec.start_time_s,
        )

    def __post_init__(self):
        if not (self.duration > 0 and self.f0 >= 0 and self.f1 >= 0):
            raise ModelError(
                f"a chirp needs a duration > 0 s and frequencies >= 0 Hz, got {self.duration}, {self.f0}, {self.f1}"
            )

    def _phase(self, tau, xp):
        """phi, phi' and phi'' at ``tau`` s into the sweep."""
        rate = (self.f1 - self.f0) / self.duration
        return 2 * np.pi * (self.f0 * tau + 0.5 * rate * tau**2), 2 * np.pi * (self.f0 + rate * tau), 2 * np.pi * rate

    def _evaluate(self, t, xp):
        sweeping = xp.logical_and(t > self.t0, t < self.t0 + self.duration)
        phi, w, dw = self._phase(xp.clip(t - self.t0, 0.0, self.duration), xp)
        s, c = xp.sin(phi), xp.cos(phi)
        A = self.amplitude
        return A * s, xp.where(sweeping, A * c * w, 0.0), xp.where(sweeping, A * (c * dw - s * w**2), 0.0)


@dataclass(frozen=True)
class ExponentialChirp(Chirp):
    """A chirp whose frequency grows (or falls) exponentially: f(tau) = f0 (f1 / f0)^(tau / duration),
    phi = 2 pi f0 duration ((f1 / f0)^(tau / duration) - 1) / ln(f1 / f0); needs f0, f1 > 0, f0 != f1."""

    def __post_init__(self):
        if not (self.duration > 0 and self.f0 > 0 and self.f1 > 0 and self.f0 != self.f1):
            raise ModelError(
                f"an exponential chirp needs a duration > 0 s and two different frequencies > 0 Hz, got "
                f"{self.duration}, {self.f0}, {self.f1}"
            )

    def _phase(self, tau, xp):
        log_ratio = xp.log(self.f1 / self.f0)
        growth = xp.exp(log_ratio * tau / self.duration)
        w = 2 * np.pi * self.f0 * growth
        return 2 * np.pi * self.f0 * self.duration * (growth - 1) / log_ratio, w, w * log_ratio / self.duration


#: Every profile kind by its config ``type:``.
PROFILES: dict[str, type[Profile]] = {
    cls.kind: cls for cls in (Difficult, Simple, Quintic, Fourier, Constant, Step, Ramp, Waypoints, Chirp)
}


class JointTrajectory:
    """One profile per joint plus a constant offset per joint (rad)."""

    def __init__(self, profiles: Sequence[Profile], offsets: Sequence[float] | None = None, generated_trig=False):
        #: evaluated with the generated code's sin/cos (:meth:`as_generated`)
        self.generated_trig = generated_trig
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

    def as_generated(self) -> JointTrajectory:
        """This trajectory evaluated with the generated code's sin/cos (:mod:`tarek.blocks.fast_trig`):
        what a pipeline computes in Python (the vm backend's references, a co-simulation's) then
        equals what its compiled code computes, bit for bit."""
        return JointTrajectory(self.profiles, self.offsets.tolist(), generated_trig=True)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_ref, v_ref, a_ref) at ``t``: shape (n,) for a scalar, (len(t), n) for an array."""
        if isinstance(t, (float, int)):  # one sample (a pipeline stepping on its own, the FMU)
            samples = (p.at(t, self.generated_trig) for p in self.profiles)
            q, v, a = (np.array(x) for x in zip(*samples, strict=True))
            return q + self.offsets, v, a
        parts = [p.evaluate(t, self.generated_trig) for p in self.profiles]
        q, v, a = (np.stack([part[i] for part in parts], axis=-1) for i in range(3))
        return q + self.offsets, v, a
