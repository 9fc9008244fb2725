"""Declared layouts: the contracts between Python, the generated C and the FMU, written once.

Every flat vector that crosses a seam (the pipeline's reference input, state, runtime
parameters and record; the plant's state, input and step parameters; a closed-loop row) is a
:class:`Layout` of named :class:`Slot` s. Python slices it by name (:meth:`Layout.slice`,
:meth:`Layout.split`, :meth:`Layout.symbols` for CasADi vectors); the C compiled with the
generated code gets ``#define`` s of the same offsets and sizes (:meth:`Layout.c_defines`,
assembled into ``layout.h`` by :func:`tarek.codegen.emit.layout_header`). How a run ends is one
:class:`~tarek.blocks.status.RunStatus`, emitted to C the same way.

The rule: no offset into one of these vectors is written by hand anywhere else.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tarek.errors import ModelError

__all__ = [
    "Signal",
    "Tunable",
    "Slot",
    "Layout",
    "reference_layout",
    "plant_state_layout",
    "plant_input_layout",
    "plant_parameter_layout",
    "loop_row_layout",
    "noise_layout",
    "pipeline_input_layout",
]


class Tunable(NamedTuple):
    """A number a user may change between runs (a runtime parameter of the compiled law, an FMU
    parameter): its public name, the block attribute holding it, its unit (FMI spelling), what it
    is, its FMU variability (``fixed``: only before initialization), per-value labels (``None``:
    1-based indexes) and its physical range: ``minimum`` (``None``: none), exclusive when
    ``positive`` (an FMU refuses a value outside it)."""

    name: str
    attribute: str
    unit: str
    description: str
    variability: str = "tunable"
    labels: tuple[str, ...] | None = None
    minimum: float | None = None
    positive: bool = False


class Signal(NamedTuple):
    """A signal a block records every step (one value per joint unless the block says otherwise):
    its name, unit (FMI spelling) and what it is."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class Slot:
    """One named piece of a flat vector: ``size`` values in ``unit`` (FMI spelling, ``1`` for none)."""

    name: str
    size: int
    unit: str = "1"
    description: str = ""

    def __post_init__(self):
        if not re.fullmatch(r"[A-Za-z_]\w*", self.name):
            raise ModelError(f"a slot name must be an identifier, got {self.name!r}")
        if self.size < 0:
            raise ModelError(f"slot {self.name!r}: size must be >= 0, got {self.size}")


class Layout:
    """Named slots, in order, of a flat vector called ``name`` (the prefix of its C names)."""

    def __init__(self, name: str, slots: Sequence[Slot]):
        self.name = name
        self.slots = tuple(slots)
        self.slices: dict[str, slice] = {}
        k = 0
        for slot in self.slots:
            if slot.name in self.slices:
                raise ModelError(f"layout {name!r} names slot {slot.name!r} twice")
            self.slices[slot.name] = slice(k, k + slot.size)
            k += slot.size
        self.size = k

    def __iter__(self) -> Iterator[Slot]:
        return iter(self.slots)

    def __contains__(self, name: object) -> bool:
        return name in self.slices

    def __getitem__(self, name: str) -> Slot:
        return self.slots[self._index(name)]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Layout) and (self.name, self.slots) == (other.name, other.slots)

    def __hash__(self) -> int:
        return hash((self.name, self.slots))

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {', '.join(f'{s.name}[{s.size}]' for s in self.slots)})"

    def _index(self, name: str) -> int:
        for i, slot in enumerate(self.slots):
            if slot.name == name:
                return i
        raise KeyError(f"layout {self.name!r} has no slot {name!r}; slots: {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    def slice(self, name: str) -> slice:
        """Where slot ``name`` lies."""
        if name not in self.slices:
            self._index(name)  # the error naming the slots
        return self.slices[name]

    def offset(self, name: str) -> int:
        return self.slice(name).start

    def split(self, vector) -> dict:
        """The slots of ``vector`` (last axis, NumPy arrays: views) by name."""
        vector = np.asarray(vector)
        if vector.shape[-1] != self.size:
            raise ModelError(f"layout {self.name!r} has {self.size} values, got {vector.shape[-1]}")
        return {name: vector[..., s] for name, s in self.slices.items()}

    def symbols(self, vector) -> dict:
        """The slots of a CasADi column ``vector`` by name."""
        return {name: vector[s] for name, s in self.slices.items()}

    def pack(self, values: Mapping[str, object]) -> np.ndarray:
        """One vector from every slot's values (scalars fill their slot)."""
        missing = [name for name in self.names if name not in values]
        extra = [name for name in values if name not in self.slices]
        if missing or extra:
            raise ModelError(f"layout {self.name!r}: missing {missing}, unknown {extra}")
        out = np.empty(self.size)
        for slot in self.slots:
            out[self.slices[slot.name]] = np.broadcast_to(np.asarray(values[slot.name], float).ravel(), (slot.size,))
        return out

    def c_defines(self) -> list[str]:
        """``#define TAREK_<LAYOUT>_<SLOT> offset`` and ``..._<SLOT>_SIZE size`` per slot, and
        ``TAREK_<LAYOUT>_SIZE``."""
        prefix = f"TAREK_{self.name.upper()}"
        lines = [f"#define {prefix}_SIZE {self.size}"]
        for slot in self.slots:
            key = f"{prefix}_{slot.name.upper()}"
            lines += [f"#define {key} {self.offset(slot.name)}", f"#define {key}_SIZE {slot.size}"]
        return lines


def reference_layout(n: int) -> Layout:
    """The pipeline's ``reference`` input: ``use`` nonzero takes q_ref, v_ref, a_ref instead of the
    trajectory at t."""
    return Layout(
        "reference",
        [
            Slot("use", 1, "1", "nonzero: take the given reference instead of the trajectory"),
            Slot("q_ref", n, "rad", "desired position"),
            Slot("v_ref", n, "rad/s", "desired velocity"),
            Slot("a_ref", n, "rad/s2", "desired acceleration"),
        ],
    )


def plant_state_layout(n: int) -> Layout:
    return Layout("plant_state", [Slot("q", n, "rad", "joint position"), Slot("v", n, "rad/s", "joint velocity")])


def plant_input_layout(n: int) -> Layout:
    return Layout("plant_input", [Slot("tau", n, "N.m", "applied joint torque")])


def plant_parameter_layout(n: int, torque_limited: bool = False, hard_stops: bool = False) -> Layout:
    """``fp`` of the plant's step: friction and the RK4 step size; then the actuators' torque limit
    when they saturate (``torque_limited``) and the position limits when the joints stop at them
    (``hard_stops``; a joint without limits has zeros there, not read)."""
    slots = [
        Slot("viscous", n, "N.m.s/rad", "viscous friction"),
        Slot("coulomb", n, "N.m", "Coulomb friction"),
        Slot("h", 1, "s", "RK4 step size"),
    ]
    if torque_limited:
        slots.append(Slot("torque_limit", n, "N.m", "symmetric limit of the torque the actuators apply"))
    if hard_stops:
        slots += [
            Slot("q_min", n, "rad", "lower position limit (hard stop)"),
            Slot("q_max", n, "rad", "upper position limit (hard stop)"),
        ]
    return Layout("plant_parameters", slots)


def loop_row_layout(n: int) -> Layout:
    """One state row of the compiled closed loop: the plant's state and what was measured of it."""
    return Layout(
        "loop_row",
        [
            Slot("q", n, "rad", "joint position"),
            Slot("v", n, "rad/s", "joint velocity"),
            Slot("q_meas", n, "rad", "measured joint position"),
            Slot("v_meas", n, "rad/s", "measured joint velocity"),
        ],
    )


def noise_layout(n: int) -> Layout:
    """One row of a closed loop's measurement noise."""
    return Layout(
        "noise",
        [Slot("q", n, "rad", "position measurement noise"), Slot("v", n, "rad/s", "velocity measurement noise")],
    )


def pipeline_input_layout(n: int) -> Layout:
    """The inputs of a pipeline FMU (its ``u``; v_meas is declared only without an estimator)."""
    given = ", used when use_reference_inputs is true"
    return Layout(
        "input",
        [
            Slot("q_meas", n, "rad", "measured joint position"),
            Slot("v_meas", n, "rad/s", "measured joint velocity"),
            Slot("q_ref", n, "rad", "desired position" + given),
            Slot("v_ref", n, "rad/s", "desired velocity" + given),
            Slot("a_ref", n, "rad/s2", "desired acceleration" + given),
        ],
    )
