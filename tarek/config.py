"""Experiment configuration: a strict, typed schema for the YAML files in ``configs/``.

Loading (:func:`load_config`) reads a YAML file, merges it onto the file it
``extends:`` (a path relative to the file, or a shipped config's name; recursively; mappings merge key by key
unless their ``type`` differs,
everything else is replaced),
applies command-line overrides (``--set controller.kp=150``; the value is parsed as
YAML), and validates the result. Unknown keys, wrong types, missing required keys
and impossible values raise one :class:`~tarek.errors.ConfigError` that names the
file, the key and what is allowed. Checks that need the robot (list lengths, link
names) happen when the experiment is built (:mod:`tarek.experiment`) and raise the
same error.

Angles are in degrees in the configuration (as in the dissertation) and converted
to radians on load; every other quantity is SI. ``docs/configuration.md`` is
generated from this schema (``python -m tarek.config_docs``).
"""

from __future__ import annotations

import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from .errors import ConfigError

__all__ = [
    "ExperimentConfig",
    "RobotFields",
    "load_config",
    "read_config_data",
    "validate",
    "apply_override",
    "set_key",
    "format_override",
    "shipped_names",
    "CONFIG_DIR",
]

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def _as_list(value):
    return value if isinstance(value, (list, tuple)) or value is None else [value]


PerJoint = Annotated[list[float], BeforeValidator(_as_list)]
"""A number for every joint, or a list with one number per joint (a number is read as a list of one)."""


def _field(default: Any = ..., unit: str = "", description: str = "", **constraints) -> Any:
    extra: dict[str, Any] | None = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **constraints)


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


# ---------------------------------------------------------------- trajectories
class _ProfileBase(Strict):
    offset_deg: PerJoint = _field(0.0, "deg", "added to the profile; a list gives one offset per joint")


class DifficultSpec(_ProfileBase):
    """The difficult trajectory of eqs. (7.1)-(7.3): center + amplitude (cos t + cos 3t)."""

    type: Literal["difficult"]
    center_deg: float = _field(15.0, "deg", "center of the motion")
    amplitude_deg: float = _field(5.0, "deg", "amplitude of each cosine")


class SimpleSpec(_ProfileBase):
    """The simple trajectory of section 7.2.1: 15 deg to 75 deg in 3 s (quintic)."""

    type: Literal["simple"]


class QuinticSpec(_ProfileBase):
    """Point to point with zero velocity and acceleration at both ends."""

    type: Literal["quintic"]
    start_deg: float = _field(..., "deg", "start position")
    end_deg: float = _field(..., "deg", "end position")
    duration_s: float = _field(..., "s", "time to go from start to end", gt=0)
    start_time_s: float = _field(0.0, "s", "when the motion begins", ge=0)


class FourierSpec(_ProfileBase):
    """Finite Fourier series offset + sum_k a_k sin(2 pi k f t) + b_k cos(2 pi k f t)."""

    type: Literal["fourier"]
    frequency_hz: float = _field(..., "Hz", "base frequency f", gt=0)
    sin_deg: list[float] = _field([], "deg", "sine amplitudes a_1, a_2, ...")
    cos_deg: list[float] = _field([], "deg", "cosine amplitudes b_1, b_2, ...")


class ConstantSpec(_ProfileBase):
    """A set-point."""

    type: Literal["constant"]
    value_deg: float = _field(0.0, "deg", "the set-point")


ProfileSpec = Annotated[
    DifficultSpec | SimpleSpec | QuinticSpec | FourierSpec | ConstantSpec, Field(discriminator="type")
]


# ---------------------------------------------------------------- controllers
class PIDSpec(Strict):
    """PID computed torque, eq. (3.21)."""

    type: Literal["pid"]
    kp: PerJoint = _field(..., "1/s^2", "proportional gain (Table 7.2 k_p)")
    kd: PerJoint = _field(..., "1/s", "derivative gain (Table 7.2 k_d, k_v of eq. 3.21)")
    ki: PerJoint = _field(0.0, "1/s^3", "integral gain (Table 7.2 k_i)")
    torque_limit_nm: PerJoint | None = _field(None, "N m", "symmetric torque saturation; null: none")

    @model_validator(mode="after")
    def _limits_positive(self):
        if self.torque_limit_nm is not None and any(t <= 0 for t in self.torque_limit_nm):
            raise ValueError("torque_limit_nm must be > 0")
        return self

    @model_validator(mode="after")
    def _gains_positive(self):
        for name in ("kp", "kd", "ki"):
            values = getattr(self, name)
            if any(g < 0 for g in values):
                raise ValueError(f"{name} must be >= 0")
        return self


class BoundsSpec(Strict):
    """A priori bounds the robust controllers are designed for (section 4.2, 6.4, Table 7.1)."""

    mass_error_kg: dict[str, float] = _field(
        {}, "kg", "largest error of the estimated mass per link (keys: link or joint name, or 1-based index)"
    )
    mass_error_fraction: float = _field(0.0, "", "largest relative mass error of every link", ge=0, lt=1)
    payload_kg: dict[str, float] = _field({}, "kg", "payload allowance per link (added to the upper mass bound)")
    torque_bound_nm: PerJoint = _field(0.0, "N m", "bound on unmodelled torques (friction, disturbances)")
    velocity_margin: float = _field(
        0.1, "", "speeds and accelerations of the trajectory are grown by this fraction", ge=0
    )

    @model_validator(mode="after")
    def _nonnegative(self):
        for key in ("mass_error_kg", "payload_kg"):
            if any(v < 0 for v in getattr(self, key).values()):
                raise ValueError(f"{key} values must be >= 0")
        if any(t < 0 for t in self.torque_bound_nm):
            raise ValueError("torque_bound_nm must be >= 0")
        return self


class _SlidingSpec(Strict):
    model_config = ConfigDict(extra="forbid", validate_default=True, populate_by_name=True)

    lam: PerJoint = Field(
        ...,
        alias="lambda",
        description="slope of the sliding surface s = lambda e + e_dot (Table 7.3)",
        json_schema_extra={"unit": "1/s"},
    )
    n: PerJoint = _field(..., "rad/s", "boundary layer half-width of s (Table 7.3)")
    bounds: BoundsSpec = _field(BoundsSpec(), "", "the uncertainty the gains are computed for")
    torque_limit_nm: PerJoint | None = _field(None, "N m", "symmetric torque saturation; null: none")

    @model_validator(mode="after")
    def _positive(self):
        if any(x <= 0 for x in self.lam) or any(x <= 0 for x in self.n):
            raise ValueError("lambda and n must be > 0")
        if self.torque_limit_nm is not None and any(t <= 0 for t in self.torque_limit_nm):
            raise ValueError("torque_limit_nm must be > 0")
        return self


class SMCSpec(_SlidingSpec):
    """Sliding mode control with boundary layer, eq. (4.55); P and Q computed from the bounds."""

    type: Literal["smc"]
    k: PerJoint = _field(..., "N m s/rad", "attractiveness k of the sliding surfaces (Table 7.3), enters P (eq. 4.49)")


class SMFCSpec(_SlidingSpec):
    """Sliding mode fuzzy control, eqs. (6.23)-(6.31), (6.49); K_iFz|max computed from the bounds
    unless given."""

    type: Literal["smfc"]
    K_Fz_max: PerJoint | None = _field(
        None, "rad/s^2", "given maximum fuzzy gains (with G); null: computed from the bounds"
    )
    G: PerJoint | None = _field(None, "", "given gain factors G_i of eq. (6.47) (with K_Fz_max)")
    eta: PerJoint = _field(1.0, "rad/s^2", "reaching margin eta of the sliding condition")
    phi: PerJoint | None = _field(None, "rad/s", "boundary layer of eq. (6.31); null: n/3 (one term spacing)")
    switching: Literal["fuzzy", "sat"] = _field(
        "fuzzy", "", "fuzzy rule table, or sat(s/n) (the SMC with boundary layer of eq. 6.16)"
    )
    terms: int = _field(7, "", "terms per phase-plane variable and of the output (odd)", ge=3)
    implication: Literal["min", "prod"] = _field("min", "", "Mamdani (min) or Larsen (product)")
    defuzzifier: Literal["centroid", "mom", "som"] = _field(
        "centroid", "", "centre of area, mean of maxima, max criterion"
    )
    table_resolution: int = _field(121, "", "grid points per axis of the compiled rule table", ge=2)
    rule3_gain: float = _field(
        0.0, "", "rule 3 of section 6.3: extra output terms per unit distance from the perpendicular line", ge=0
    )

    @model_validator(mode="after")
    def _odd_terms(self):
        if self.terms % 2 == 0:
            raise ValueError(f"terms must be odd (a zero term on the switching line), got {self.terms}")
        if (self.K_Fz_max is None) != (self.G is None):
            raise ValueError("give both K_Fz_max and G, or neither (then they are computed from the bounds)")
        return self


ControllerSpec = Annotated[PIDSpec | SMCSpec | SMFCSpec, Field(discriminator="type")]


# ---------------------------------------------------------------- estimator
class EKFSpec(Strict):
    """Extended Kalman filter of joint states and inertial parameters (chapters VIII-IX);
    the controller then runs on its estimates (TAREK)."""

    type: Literal["ekf"]
    parameters: Literal["base", "planar", "link", "consistent"] = _field(
        "base",
        "",
        "what theta is: all base parameters, p1..p4 of section 9.4 (horizontal two-link arm), one link's, "
        "or every body's 10 log-Cholesky parameters (any estimate is a physically consistent mass distribution)",
    )
    link: str | None = _field(
        None,
        "",
        "the link (name or 1-based index) for parameters: link, or for consistent "
        "to estimate only that link's log-Cholesky parameters (null: every link's)",
    )
    initial_estimate: list[float] | None = _field(
        None, "", "theta_0 in the parametrization's units; null: the controller model's"
    )
    R: PerJoint = _field(1e-4, "rad^2", "measurement noise variance (section 9.3.2)")
    Q1: PerJoint = _field(0.01, "N^2 m^2 s", "torque noise spectral density (model confidence)")
    Q2: PerJoint = _field(0.0025, "theta^2/s", "parameter random-walk spectral density")
    P0_q: PerJoint = _field(1e-4, "rad^2", "initial variance of q (section 9.3.1)")
    P0_v: PerJoint = _field(1e-4, "rad^2/s^2", "initial variance of v (start at rest)")
    P0_theta: PerJoint = _field(1e-4, "theta^2", "initial variance of theta")
    theta_min: list[float] | None = _field(None, "", "a priori lower bounds of theta (sigma-modification, section 9.2)")
    theta_max: list[float] | None = _field(None, "", "a priori upper bounds of theta")
    alpha: float = _field(0.0, "1/s", "gain of the sigma-modification (0: off)", ge=0)

    @model_validator(mode="after")
    def _checks(self):
        if self.parameters == "link" and self.link is None:
            raise ValueError("parameters: link needs link: <link name or index>")
        for key in ("R", "Q1", "Q2", "P0_q", "P0_v", "P0_theta"):
            if any(x < 0 for x in getattr(self, key)):
                raise ValueError(f"{key} must be >= 0")
        if any(x <= 0 for x in self.R):
            raise ValueError("R must be > 0")
        return self


# ---------------------------------------------------------------- models, plant, events
class FrictionSpec(Strict):
    """Joint friction F(v) = viscous v + coulomb sign(v), eqs. (2.28)-(2.31)."""

    viscous: PerJoint = _field(0.0, "N m s/rad", "viscous coefficient")
    coulomb: PerJoint = _field(0.0, "N m", "Coulomb (dry) friction torque")


class _ArmSpec(Strict):
    link_masses_kg: dict[str, float] = _field(
        {}, "kg", "new mass per link (keys: link or joint name, or 1-based joint index); inertia scales with it"
    )
    mass_scale: float = _field(1.0, "", "multiplies every link's mass and inertia (after link_masses_kg)", gt=0)


class ControllerModelSpec(_ArmSpec):
    """How the controller's model differs from the URDF (the robot as it is described)."""

    friction: FrictionSpec = _field(FrictionSpec(), "", "friction the controller assumes")


class PlantSpec(_ArmSpec):
    """The simulated arm: the URDF's model changed as given here (the true arm), integrated by
    fixed-step RK4."""

    friction: FrictionSpec = _field(FrictionSpec(), "", "the plant's joint friction")
    initial_q_deg: list[float] | None = _field(None, "deg", "initial positions; null: on the trajectory at t = 0")
    initial_v_deg_s: list[float] | None = _field(None, "deg/s", "initial velocities; null: at rest")


class MeasurementSpec(Strict):
    """Sensor model: Gaussian noise on the sampled joint positions and velocities."""

    position_noise_deg: PerJoint = _field(0.0, "deg", "standard deviation of the position noise")
    velocity_noise_deg_s: PerJoint = _field(0.0, "deg/s", "standard deviation of the velocity noise")


class PayloadSpec(Strict):
    """A point mass carried by a link of the plant (section 7.2.3)."""

    type: Literal["payload"]
    link: str | int = _field(..., "", "link or joint name, or 1-based joint index")
    mass_kg: float = _field(..., "kg", "mass added (negative removes)")
    start_s: float = _field(..., "s", "when it is picked up", ge=0)
    end_s: float | None = _field(None, "s", "when it is put down; null: never")
    position_m: list[float] | None = _field(
        None, "m", "position in the link's joint frame; null: the link's centre of mass"
    )


class DisturbanceSpec(Strict):
    """A step disturbance torque added to the plant input."""

    type: Literal["disturbance"]
    torque_nm: PerJoint = _field(..., "N m", "torque per joint")
    start_s: float = _field(..., "s", "when it starts", ge=0)
    end_s: float | None = _field(None, "s", "when it ends; null: never")


EventSpec = Annotated[PayloadSpec | DisturbanceSpec, Field(discriminator="type")]


class DivergenceSpec(Strict):
    """When a run is stopped as diverged (non-finite values always stop it)."""

    max_position_error_deg: float = _field(45.0, "deg", "largest allowed |q - q_ref| on any joint", gt=0)


class OutputSpec(Strict):
    """What a run writes besides summary.json (whose metrics always use every control sample)."""

    record_rate_hz: float | None = _field(
        None,
        "Hz",
        "rate of the rows of the time series (every k-th control sample, "
        "k = control_rate_hz / record_rate_hz rounded); null: every sample",
        gt=0,
    )
    format: Literal["csv", "parquet"] = _field(
        "csv", "", "timeseries.csv (text) or timeseries.parquet (binary, smaller and faster to write and read)"
    )


class RobotFields(Strict):
    """The arm a config is about (shared by experiments and identifications)."""

    description: str = _field("", "", "what the config is for")
    robot: str = _field(
        ...,
        "",
        "URDF path (relative to the working directory, the config or the repository) or example-robot-data name",
    )
    locked_joints: list[str] = _field([], "", "joints frozen at the neutral configuration (e.g. the Panda's fingers)")
    gravity: list[float] | None = _field(None, "m/s^2", "gravity vector in the base frame; null: (0, 0, -9.81)")


class ExperimentConfig(RobotFields):
    """One closed-loop experiment."""

    duration: float = _field(..., "s", "simulated time", gt=0)
    control_rate_hz: float = _field(1000.0, "Hz", "controller sampling rate (zero-order hold between samples)", gt=0)
    plant_step_s: float = _field(1e-4, "s", "RK4 step of the plant; must divide the control period", gt=0)
    seed: int = _field(0, "", "seed of the measurement noise")
    trajectory: list[ProfileSpec] = _field(
        ..., "", "one profile for every joint, or a list of one profile per joint (a single mapping is a list of one)"
    )
    controller: ControllerSpec = _field(..., "", "the control law")
    estimator: Annotated[EKFSpec, Field(discriminator="type")] | None = _field(
        None, "", "state and parameter estimator; null: the controller sees the measured q and v"
    )
    controller_model: ControllerModelSpec = _field(ControllerModelSpec(), "", "the controller's estimated model")
    plant: PlantSpec = _field(PlantSpec(), "", "the simulated arm")
    measurement: MeasurementSpec = _field(MeasurementSpec(), "", "sensor noise")
    events: list[EventSpec] = _field([], "", "payloads and disturbances during the run")
    divergence: DivergenceSpec = _field(DivergenceSpec(), "", "when to stop a run as diverged")
    output: OutputSpec = _field(OutputSpec(), "", "the time series a run writes")
    backend: Literal["compiled", "vm"] = _field(
        "compiled",
        "",
        "compiled: the closed loop as generated C (needs a C compiler); vm: the same "
        "functions in CasADi's virtual machine, much slower",
    )

    @model_validator(mode="before")
    @classmethod
    def _one_profile_is_a_list_of_one(cls, data):
        if isinstance(data, dict) and isinstance(data.get("trajectory"), dict):
            data = {**data, "trajectory": [data["trajectory"]]}
        return data

    @model_validator(mode="after")
    def _record_rate_at_most_the_control_rate(self):
        rate = self.output.record_rate_hz
        if rate is not None and rate > self.control_rate_hz * (1 + 1e-9):
            raise ValueError(
                f"output.record_rate_hz = {rate:g} is above control_rate_hz = {self.control_rate_hz:g}: "
                "rows are control samples"
            )
        return self

    @model_validator(mode="after")
    def _plant_step_divides_control_period(self):
        ratio = 1.0 / (self.control_rate_hz * self.plant_step_s)
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ValueError(
                f"plant_step_s = {self.plant_step_s} must divide the control period 1/control_rate_hz = "
                f"{1.0 / self.control_rate_hz:.6g} s into a whole number of steps (got {ratio:.6g})"
            )
        return self


# ---------------------------------------------------------------- loading
def load_config(
    path: str | Path, overrides: Sequence[str] = (), schema: type[BaseModel] | None = None, shipped: str = "*.yaml"
) -> tuple[Any, Path]:
    """Load, merge ``extends:``, apply ``KEY=VALUE`` overrides and validate against ``schema``
    (default :class:`ExperimentConfig`).

    Returns the config and the resolved path of its file. ``path`` may also be the
    name of a shipped config (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``); ``shipped`` is the
    pattern listing them in the not-found message.
    """
    data, file = read_config_data(path, shipped)
    for override in overrides:
        apply_override(data, override, file)
    return validate(data, file, schema), file


def validate(data: dict, file: Path | str, schema: type[BaseModel] | None = None) -> Any:
    """Validate merged config data; errors name ``file``, the key and what is allowed."""
    schema = ExperimentConfig if schema is None else schema
    try:
        return schema.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_explain(exc, data, file, schema)) from None


def apply_override(data: dict, override: str, file: Path | str = "<command line>") -> None:
    """Set ``a.b.c=value`` in nested ``data`` (list items by index: ``events.0.mass_kg=1``);
    the value is parsed as YAML."""
    key, sep, text = override.partition("=")
    if not sep or not key:
        raise ConfigError(f"{file}: --set {override!r}: expected KEY=VALUE, e.g. controller.kp=150")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{file}: --set {override!r}: the value is not valid YAML ({exc})") from None
    set_key(data, key, value, file)


def set_key(data: dict, key: str, value: Any, file: Path | str = "<command line>") -> None:
    """Set the dotted ``key`` (as ``--set`` takes it) to ``value`` in nested ``data``."""
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        node = _child(node, part, parts[: i + 1], file, create=True)
    last = parts[-1]
    if isinstance(node, list):
        index = _list_index(node, last, key, file)
        node[index] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError(f"{file}: --set {key}: {'.'.join(parts[:-1])} is not a mapping or list")


def format_override(key: str, value: Any) -> str:
    """``KEY=VALUE`` that :func:`apply_override` reads back as exactly ``value`` (YAML text)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9).strip()
    return f"{key}={text.removesuffix('...').strip()}"


def read_config_data(path: str | Path, shipped: str = "*.yaml") -> tuple[dict, Path]:
    """The merged data (``extends:`` applied, not validated) of a config file or shipped name."""
    file = _find(path, shipped)
    return _read_with_extends(file, ()), file


def _child(node, part, path, file, create):
    if isinstance(node, list):
        return node[_list_index(node, part, ".".join(path), file)]
    if not isinstance(node, dict):
        raise ConfigError(f"{file}: --set {'.'.join(path)}: {'.'.join(path[:-1])} is not a mapping or list")
    if part not in node or node[part] is None:
        node[part] = {}
    return node[part]


def _list_index(node: list, part: str, key: str, file) -> int:
    try:
        index = int(part)
        node[index]
    except (ValueError, IndexError):
        raise ConfigError(f"{file}: --set {key}: {part!r} is not an index of a list of {len(node)} items") from None
    return index


#: prefixes of the shipped files that are not experiments (``tarek identify``, ``tarek sweep``)
OTHER_KINDS = ("identify_", "sweep_")


def shipped_names(pattern: str = "*.yaml") -> list[str]:
    """Names of the shipped configs matching ``pattern``; the default lists the experiments."""
    names = sorted(p.stem for p in CONFIG_DIR.glob(pattern))
    return [n for n in names if not n.startswith(OTHER_KINDS)] if pattern == "*.yaml" else names


def _config_file(name: str | Path, first: Path) -> Path | None:
    """``first`` if it is a file, else the shipped config ``name`` (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``)."""
    for candidate in (first, CONFIG_DIR / name, CONFIG_DIR / f"{name}.yaml"):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _find(path: str | Path, shipped: str = "*.yaml") -> Path:
    found = _config_file(path, Path(path))
    if found is not None:
        return found
    names = ", ".join(shipped_names(shipped))
    raise ConfigError(f"config file not found: {str(path)!r}; shipped configs: {names}")


def _read_with_extends(file: Path, chain: tuple[Path, ...]) -> dict:
    if file in chain:
        raise ConfigError(f"{file}: extends: circular chain {' -> '.join(str(p) for p in (*chain, file))}")
    try:
        data = yaml.safe_load(file.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{file}: not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: the top level must be a mapping of keys, got {type(data).__name__}")
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"{file}: extends: must be the path of another config file, got {parent!r}")
    parent_file = _extended(file, parent)
    return _merge(_read_with_extends(parent_file, (*chain, file)), data)


def _extended(file: Path, parent: str) -> Path:
    """What ``extends: parent`` in ``file`` names: a path relative to the file, else a shipped
    config (``ch7_pid_test1`` or ``ch7_pid_test1.yaml``), as ``tarek run`` finds them."""
    found = _config_file(parent, file.parent / parent)
    if found is not None:
        return found
    raise ConfigError(
        f"{file}: extends: file not found: {parent} (a path relative to this file, or a shipped "
        f"config: {', '.join(shipped_names())})"
    )


def _merge(base: dict, update: dict) -> dict:
    out = dict(base)
    for key, value in update.items():
        old = out.get(key)
        if isinstance(value, dict) and isinstance(old, dict) and value.get("type", old.get("type")) == old.get("type"):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _explain(exc: ValidationError, data: dict, file, schema: type[BaseModel]) -> str:
    lines = []
    for error in exc.errors():
        is_value_error = error["type"] == "value_error"
        path = ".".join(_walk(error["loc"], data, keep_missing_last=not is_value_error)[0])
        message = error["msg"].removeprefix("Value error, ")
        if error["type"] == "extra_forbidden":
            allowed = _allowed_keys(error["loc"], data, schema)
            message = f"unknown key; allowed keys here: {', '.join(allowed)}" if allowed else "unknown key"
        elif error["type"] == "missing":
            message = "required key is missing"
        elif error["type"] == "union_tag_invalid":
            message = f"unknown type {error['input'].get('type')!r}; allowed: {error['ctx']['expected_tags']}"
        elif error["type"] == "union_tag_not_found":
            message = f"needs a 'type' key; allowed: {error['ctx']['discriminator']}"
        elif "input" in error and not isinstance(error["input"], dict) and not is_value_error:
            message = f"{message} (got {error['input']!r})"
        lines.append(f"{path}: {message}" if path else message)
    unique = list(dict.fromkeys(lines))
    return f"{file}: invalid configuration:\n  " + "\n  ".join(unique)


def _walk(loc, data, keep_missing_last: bool = True):
    """Follow an error location through ``data``: the keys a user wrote and the node
    reached. Pydantic inserts union member labels (``pid``, ``float``, ...) in the
    location; they are skipped."""
    node, keys = data, []
    for i, part in enumerate(loc):
        if isinstance(node, dict):
            if part in node:
                keys.append(str(part))
                node = node[part]
            elif keep_missing_last and i == len(loc) - 1:
                keys.append(str(part))
                node = None
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            keys.append(str(part))
            node = node[part]
        else:
            break
    return keys, node


def _allowed_keys(loc, data, schema: type[BaseModel]) -> list[str]:
    """Keys allowed beside the unknown key at ``loc``: those of the schema class there."""
    keys = _walk(loc, data)[0][:-1]
    annotation: Any = schema
    node: Any = data
    for key in keys:
        model = _resolve_model(annotation, node)
        node = node[int(key)] if isinstance(node, list) else node.get(key) if isinstance(node, dict) else None
        field = model.model_fields.get(key) if model is not None else None
        annotation = field.annotation if field is not None else annotation if key.isdigit() else None
    model = _resolve_model(annotation, node)
    return sorted(f.alias or name for name, f in model.model_fields.items()) if model else []


def _resolve_model(annotation, node):
    """The schema class among those in ``annotation`` that validates the mapping ``node``."""
    candidates = []
    stack = [annotation]
    while stack:
        a = stack.pop()
        if isinstance(a, type) and issubclass(a, BaseModel):
            candidates.append(a)
        elif a is not None:
            stack.extend(typing.get_args(a))
    if isinstance(node, dict) and "type" in node:
        for c in candidates:
            tag = c.model_fields.get("type")
            if tag is not None and node["type"] in typing.get_args(tag.annotation):
                return c
    return candidates[0] if len(candidates) == 1 else None
