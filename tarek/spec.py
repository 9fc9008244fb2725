"""The building blocks of tarek's config schemas: strict models, per-joint numbers, fields with units.

Every block's config spec lives beside the block (the trajectories' in :mod:`tarek.blocks.trajectories`,
each controller's in its module, the filter's in :mod:`tarek.estimation.ekf`); the experiment's
schema (:mod:`tarek.config.schema`) composes them, with its unions built from the blocks'
registries. A unit is written once: a tunable's FMI spelling (``1/s2``) gives the config's
(``1/s^2``, :func:`config_unit`).
"""

from __future__ import annotations

import re
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

__all__ = ["Strict", "PerJoint", "spec_field", "config_unit", "check_plant_step", "MAX_SUBSTEPS"]


def _as_list(value):
    return value if isinstance(value, (list, tuple)) or value is None else [value]


PerJoint = Annotated[list[float], BeforeValidator(_as_list)]
"""A number for every joint, or a list with one number per joint (a number is read as a list of one)."""


def spec_field(default: Any = ..., unit: str = "", description: str = "", **constraints) -> Any:
    """A schema field with its unit (shown in docs/configuration.md) and what it is."""
    extra: dict[str, Any] | None = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **constraints)


def config_unit(fmi_unit: str) -> str:
    """A unit as configs and docs write it, from its FMI spelling: ``1/s2`` -> ``1/s^2``,
    ``N.m.s/rad`` -> ``N m s/rad``, ``N2.m2.s`` -> ``N^2 m^2 s``."""
    return re.sub(r"([A-Za-z])(\d+)", r"\1^\2", fmi_unit).replace(".", " ")


#: plant steps one control period may take: a C ``int`` of the generated loop (``substeps``)
MAX_SUBSTEPS = 2**31 - 1


def check_plant_step(
    control_rate_hz: float, plant_step_s: float, key: str = "plant_step_s", rate_key: str = "control_rate_hz"
) -> None:
    """A ValueError unless the plant's RK4 step divides the control period into whole steps, and
    into at most :data:`MAX_SUBSTEPS` of them (a number that stays finite and fits the loop's
    step counter: ``control_rate_hz = 1e-308`` or ``plant_step_s = 5e-324`` would make it
    infinite)."""
    period = 1.0 / control_rate_hz  # inf for a rate below 1/1.8e308: refused below
    ratio = period / plant_step_s
    if not ratio <= MAX_SUBSTEPS:
        raise ValueError(
            f"{rate_key} = {control_rate_hz:g} and {key} = {plant_step_s:g} make the control period "
            f"({period:.6g} s) {ratio:.3g} plant steps, more than the {MAX_SUBSTEPS} one control step can take: "
            f"raise {rate_key} or {key}"
        )
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ValueError(
            f"{key} = {plant_step_s} must divide the control period 1/{rate_key} = "
            f"{period:.6g} s into a whole number of steps (got {ratio:.6g})"
        )


class Strict(BaseModel):
    """A schema model that refuses unknown keys and validates its defaults."""

    model_config = ConfigDict(extra="forbid", validate_default=True, allow_inf_nan=False)
