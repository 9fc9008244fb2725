"""Experiment configuration: a strict, typed schema for the YAML files in ``configs/``.

Three parts: the schema (:mod:`.schema`, composed of the specs that live beside their blocks),
the loading (:mod:`.loading`: find, ``extends:``, ``--set``, validation) and the error messages
(:mod:`.explain`). Angles are in degrees in the configuration (as in the dissertation) and
converted to radians on load; every other quantity is SI. ``docs/configuration.md`` is
generated from the schema (``python -m tarek.config.docs``).
"""

from tarek.config.explain import explain
from tarek.config.loading import (
    CONFIG_DIR,
    OTHER_KINDS,
    apply_override,
    find_config,
    format_override,
    load_config,
    parse_yaml,
    read_config_data,
    read_yaml,
    set_key,
    shipped_names,
    validate,
)
from tarek.config.schema import (
    ControllerModelSpec,
    ControllerSpec,
    DisturbanceSpec,
    DivergenceSpec,
    EventSpec,
    ExperimentConfig,
    FrictionSpec,
    MeasurementSpec,
    OutputSpec,
    PayloadSpec,
    PlantSpec,
    ProfileSpec,
    RobotFields,
)
from tarek.spec import PerJoint, Strict, spec_field

__all__ = [
    "CONFIG_DIR",
    "OTHER_KINDS",
    "ControllerModelSpec",
    "ControllerSpec",
    "DisturbanceSpec",
    "DivergenceSpec",
    "EventSpec",
    "ExperimentConfig",
    "FrictionSpec",
    "MeasurementSpec",
    "OutputSpec",
    "PayloadSpec",
    "PerJoint",
    "PlantSpec",
    "ProfileSpec",
    "RobotFields",
    "Strict",
    "apply_override",
    "explain",
    "find_config",
    "format_override",
    "load_config",
    "parse_yaml",
    "read_config_data",
    "read_yaml",
    "set_key",
    "shipped_names",
    "spec_field",
    "validate",
]
