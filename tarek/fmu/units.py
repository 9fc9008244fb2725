"""Units of the FMUs' variables (FMI spelling) as SI base-unit exponents."""

__all__ = ["UNITS"]

#: SI unit definitions used in the modelDescription (name -> SI base-unit exponents).
UNITS: dict[str, dict[str, str]] = {
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "rad/s2": {"rad": "1", "s": "-2"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "1/s": {"s": "-1"},
    "1/s2": {"s": "-2"},
    "1/s3": {"s": "-3"},
    "N.m.s/rad": {"kg": "1", "m": "2", "s": "-1", "rad": "-1"},
    "rad2": {"rad": "2"},
    "N2.m2.s": {"kg": "2", "m": "4", "s": "-3"},
    "s": {"s": "1"},
    "1": {},
}
