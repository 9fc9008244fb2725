"""What an identification found, typed: :class:`IdentificationReport` and its sections.

:func:`tarek.identification.workflow.report` builds it from the run; ``tarek identify`` prints
it (:func:`tarek.apps.identify.format_report`) and writes :meth:`IdentificationReport.to_dict`
as ``identification.json`` (lists per parameter or per joint, SI units; ``None`` for a value
that is not a number, e.g. a joint that is not fitted). The keys of that file and their order
are a contract: ``to_dict`` keeps them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from tarek.identification.logs import LogReport

__all__ = [
    "IdentificationReport",
    "ExcitationReport",
    "RecordedData",
    "SimulationSettings",
    "SimulationTruth",
    "ValidationReport",
    "DerivativesReport",
    "ConsistentReport",
]

Values = list[float | None]  # per parameter or per joint; None: not a number


def _shallow(section: Any) -> dict[str, Any]:
    """A section's fields as a dict, in declaration order (the JSON keys)."""
    return {f.name: getattr(section, f.name) for f in fields(section)}


@dataclass(frozen=True)
class ExcitationReport:
    """The designed exciting trajectory (simulated data only); angles in degrees."""

    condition_number: float
    initial_condition_number: float
    difficult_trajectory_condition_number: float | None
    iterations: int
    evaluations: int
    optimizer: str
    frequency_hz: float
    harmonics: int
    limits: dict[str, list[float]] | None
    q_min_deg: list[float]
    q_max_deg: list[float]
    v_max_deg_s: list[float]
    a_max_deg_s2: list[float]
    trajectory: list[dict[str, Any]]  # experiment-config ``trajectory:`` entries

    def to_dict(self) -> dict[str, Any]:
        return _shallow(self)


@dataclass(frozen=True)
class RecordedData:
    """How the recorded data were read: the fitting log, and the validation log when it is
    another file or window (else the validation samples are the fitting log's tail)."""

    fit: LogReport
    validation: LogReport | None = None


@dataclass(frozen=True)
class SimulationSettings:
    """The simulated recording's noise, seed, unknown payload and controller."""

    position_noise_deg: list[float]
    torque_noise_nm: list[float]
    seed: int
    payload: dict[str, Any] | None
    controller: str

    def to_dict(self) -> dict[str, Any]:
        return _shallow(self)


@dataclass(frozen=True)
class SimulationTruth:
    """What a simulation lets one check: the true parameters and the estimate's errors."""

    true: Values
    error: Values  # estimate - true
    relative_error: Values
    error_over_std: Values
    fraction_within_3_std: float
    validation_torque_rms_nm: Values  # the validation torques predicted with the true parameters
    simulation: SimulationSettings


@dataclass(frozen=True)
class ValidationReport:
    """The validation torques: RMS per joint of measured - predicted (N m)."""

    samples: int
    torque_rms_nm: Values
    torque_rms_nominal_nm: Values  # with the URDF's own parameters, no friction
    torque_rms_moving_nm: Values
    torque_rms_at_rest_nm: Values
    rest_share: list[float]
    torque_rms_away_from_reversals_nm: Values
    torque_rms_measured_nm: Values  # of the measured torques themselves


@dataclass(frozen=True)
class DerivativesReport:
    """How velocities and accelerations were obtained: the method, the decimation used and the
    other ``data.derivatives`` settings (JSON-ready)."""

    method: str
    decimate: int
    settings: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "decimate": self.decimate, **self.settings}


@dataclass(frozen=True)
class ConsistentReport:
    """The physically consistent estimate (written as ``identified.urdf``)."""

    urdf: str
    estimate: Values
    deviation_over_std: Values
    consistent: bool
    optimizer: str
    validation_torque_rms_nm: Values
    bodies: list[dict[str, Any]]
    standard_parameter_names: list[str]
    standard_parameters: Values
    error: Values | None = None  # estimate - true (simulation only)

    def to_dict(self) -> dict[str, Any]:
        out = _shallow(self)
        if self.error is None:
            del out["error"]
        return out


@dataclass(frozen=True)
class IdentificationReport:
    """An identification's results; :meth:`to_dict` is the content of ``identification.json``."""

    config: str  # the config file's name
    description: str
    robot: str
    joints: list[str]
    source: str  # "simulation" or the data files
    names: list[str]  # of the parameters
    expressions: list[str]
    estimate: Values
    std: Values
    relative_std: Values
    method: str  # "wls" or "ols"
    ols_estimate: Values
    ols_relative_std: Values
    condition_number: float
    fit_samples: int
    fit_equations: int
    fit_torque_rms_nm: Values
    sigma_joint_nm: Values
    validation: ValidationReport
    derivatives: DerivativesReport
    timings_s: dict[str, float]
    excitation: ExcitationReport | None = None  # simulated data
    truth: SimulationTruth | None = None  # simulated data
    recorded: RecordedData | None = None  # recorded data
    consistent: ConsistentReport | None = None  # physically_consistent.enabled
    normalized_condition_number: float | None = None  # of the column-normalized regressor (the stop's)
    warnings: tuple[str, ...] = ()  # e.g. a joint predicted worse than by the URDF, a failed consistent step
    consistent_failed: str | None = None  # why the enabled consistent step failed (its cause)

    def to_dict(self) -> dict[str, Any]:
        """The content of ``identification.json``: these keys, in this order."""
        v, truth = self.validation, self.truth
        out: dict[str, Any] = {
            "config": self.config,
            "description": self.description,
            "robot": self.robot,
            "joints": self.joints,
            "source": self.source,
            "names": self.names,
            "expressions": self.expressions,
            "true": None if truth is None else truth.true,
            "estimate": self.estimate,
            "std": self.std,
            "relative_std": self.relative_std,
            "method": self.method,
            "ols_estimate": self.ols_estimate,
            "ols_relative_std": self.ols_relative_std,
            "condition_number": self.condition_number,
            "fit_samples": self.fit_samples,
            "fit_equations": self.fit_equations,
            "fit_torque_rms_nm": self.fit_torque_rms_nm,
            "sigma_joint_nm": self.sigma_joint_nm,
            "validation_samples": v.samples,
            "validation_torque_rms_nm": v.torque_rms_nm,
            "validation_torque_rms_true_nm": None if truth is None else truth.validation_torque_rms_nm,
            "validation_torque_rms_nominal_nm": v.torque_rms_nominal_nm,
            "validation_torque_rms_moving_nm": v.torque_rms_moving_nm,
            "validation_torque_rms_at_rest_nm": v.torque_rms_at_rest_nm,
            "validation_rest_share": v.rest_share,
            "validation_torque_rms_away_from_reversals_nm": v.torque_rms_away_from_reversals_nm,
            "validation_torque_rms_measured_nm": v.torque_rms_measured_nm,
            "derivatives": self.derivatives.to_dict(),
            "timings_s": self.timings_s,
        }
        if self.recorded is not None:
            out["data"] = self.recorded.fit.as_dict()
            if self.recorded.validation is not None:
                out["validation_data"] = self.recorded.validation.as_dict()
        if truth is not None:
            out["error"] = truth.error
            out["relative_error"] = truth.relative_error
            out["error_over_std"] = truth.error_over_std
            out["fraction_within_3_std"] = truth.fraction_within_3_std
            out["simulation"] = truth.simulation.to_dict()
        if self.excitation is not None:
            out["excitation"] = self.excitation.to_dict()
        if self.consistent is not None:
            out["physically_consistent"] = self.consistent.to_dict()
        if self.consistent_failed is not None:
            out["physically_consistent_failed"] = self.consistent_failed
        out["condition_number_normalized"] = self.normalized_condition_number
        out["warnings"] = list(self.warnings)
        return out
