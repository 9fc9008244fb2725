"""Units of the FMUs' variables: FMI spellings, their SI base-unit exponents and display units.

A unit is written the FMI way (``N.m.s/rad``, ``rad/s2``, ``kg.m2``): factors joined by ``.``,
each a known unit with an optional integer exponent, and at most one ``/`` before the
denominator. :func:`base_units` turns it into the exponents of ``<BaseUnit>`` (N = kg m s^-2);
:func:`fmi_unit` spells a parametrization's unit (``kg m^2``) the FMI way, and gives ``1`` for a
logarithm (the log-Cholesky parameters), which FMI cannot express. Angles are shown in degrees
(``DISPLAY_UNITS``: a ``<DisplayUnit>`` of rad and rad/s, and each angle variable's
``displayUnit``).
"""

from __future__ import annotations

import math
import re

__all__ = ["base_units", "fmi_unit", "squared_per_second", "DISPLAY_UNITS", "QUANTITIES"]

#: every known factor as SI base-unit exponents
_FACTORS: dict[str, dict[str, int]] = {
    "1": {},
    "rad": {"rad": 1},
    "s": {"s": 1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
}

#: unit -> (display unit, factor: display value = factor * value)
DISPLAY_UNITS: dict[str, tuple[str, float]] = {"rad": ("deg", 180.0 / math.pi), "rad/s": ("deg/s", 180.0 / math.pi)}

#: unit -> the physical quantity (the FMUs' TypeDefinitions: a joint's angle, speed, acceleration, torque)
QUANTITIES: dict[str, str] = {
    "rad": "Angle",
    "rad/s": "AngularVelocity",
    "rad/s2": "AngularAcceleration",
    "N.m": "Torque",
}


def base_units(unit: str) -> dict[str, str]:
    """The ``<BaseUnit>`` attributes of an FMI unit (nonzero exponents as text)."""
    numerator, _, denominator = unit.partition("/")
    exponents: dict[str, int] = {}
    for part, sign in ((numerator, 1), (denominator, -1)):
        if not part:
            continue
        for factor in part.split("."):
            match = re.fullmatch(r"([A-Za-z]+|1)(\d*)", factor)
            if match is None or match.group(1) not in _FACTORS:
                raise ValueError(f"unit {unit!r}: cannot read {factor!r} (known: {', '.join(_FACTORS)})")
            power = sign * int(match.group(2) or 1)
            for base, k in _FACTORS[match.group(1)].items():
                exponents[base] = exponents.get(base, 0) + k * power
    return {base: str(k) for base, k in sorted(exponents.items()) if k}


def fmi_unit(text: str) -> str:
    """A parametrization's unit (``kg m^2``, ``kg``, ``ln m``) spelled the FMI way (``kg.m2``)."""
    if text.startswith("ln ") or text in ("", "1"):
        return "1"
    unit = ".".join(part.replace("^", "") for part in text.split())
    base_units(unit)  # an error now rather than in the XML
    return unit


def squared_per_second(unit: str) -> str:
    """The unit of a random walk's spectral density on a quantity of ``unit``: ``unit^2 / s``."""
    if unit == "1":
        return "1/s"
    factors = []
    for factor in unit.split("."):
        match = re.fullmatch(r"([A-Za-z]+)(\d*)", factor)
        assert match is not None, unit
        factors.append(f"{match.group(1)}{2 * int(match.group(2) or 1)}")
    return ".".join(factors) + "/s"
