"""Runtime parameters of a compiled function: named slots in one flat vector.

Everything a sweep or an FMU user may vary (gains, masses and inertias, trajectory numbers,
noise) is a runtime parameter, not a constant in the generated code, so one build serves every
value. A :class:`ParameterLayout` names the slots; ``vector()`` packs values, ``symbols(p)``
slices a symbolic vector into the same names.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from tarek.blocks.layout import Layout, Slot
from tarek.errors import ConfigError

__all__ = ["ParameterLayout"]


class ParameterLayout:
    """Named, fixed-size slots (in insertion order) with their current values; ``units``: name ->
    (unit, description) of the slots that declare one (FMI spelling; the rest are ``1``)."""

    def __init__(self, values: Mapping[str, np.ndarray], units: Mapping[str, tuple[str, str]] | None = None):
        self._values = {name: np.atleast_1d(np.asarray(v, dtype=float)).ravel().copy() for name, v in values.items()}
        self._units = dict(units or {})
        self.slices: dict[str, slice] = {}
        k = 0
        for name, v in self._values.items():
            self.slices[name] = slice(k, k + v.size)
            k += v.size
        self.size = k
        self._vector: np.ndarray | None = None

    @property
    def names(self) -> list[str]:
        return list(self._values)

    @property
    def layout(self) -> Layout:
        """The slots as a :class:`~tarek.blocks.layout.Layout` named ``parameters`` (with units)."""
        return Layout(
            "parameters", [Slot(name, v.size, *self._units.get(name, ("1", ""))) for name, v in self._values.items()]
        )

    def copy(self) -> ParameterLayout:
        """The same slots with their own copy of the values."""
        return ParameterLayout(self._values, self._units)

    def __getitem__(self, name: str) -> np.ndarray:
        return self._values[name].copy()

    def set(self, name: str, value) -> None:
        """Replace one slot's values (same size; a scalar fills the slot)."""
        if name not in self._values:
            raise ConfigError(f"no runtime parameter {name!r}; parameters: {', '.join(self._values)}")
        old = self._values[name]
        new = (
            np.broadcast_to(np.asarray(value, dtype=float), old.shape).copy()
            if np.ndim(value) == 0
            else np.asarray(value, dtype=float).ravel()
        )
        if new.shape != old.shape:
            raise ConfigError(f"runtime parameter {name!r} takes {old.size} values, got {new.size}")
        self._values[name] = new
        self._vector = None

    def vector(self) -> np.ndarray:
        """All values in slot order (read-only; rebuilt after a ``set``)."""
        if self._vector is None:
            vector = np.concatenate(list(self._values.values())) if self._values else np.zeros(0)
            vector.setflags(write=False)
            self._vector = vector
        return self._vector

    def symbols(self, p) -> dict:
        """The slots of a symbolic vector ``p`` (CasADi SX/MX column) by name."""
        return {name: p[s] for name, s in self.slices.items()}
