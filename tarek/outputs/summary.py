"""The summary of a run, typed: what ``summary.json`` holds and what a sweep tabulates.

A :class:`Summary` has the run's description (config, robot, joints, controller and its
parameters, backend), its metrics (errors, torques, timings; declared with
``metadata={"metric": True}``), how it ended (a :class:`~tarek.blocks.layout.RunStatus` and a message)
and its warnings, with one section per block that has more to say: :class:`SurfaceSummary` for
sliding controllers, :class:`EstimatorSummary` for a filter and :class:`LimitsSummary` for a run
with torque limits or hard stops. :meth:`Summary.to_dict` writes
``summary.json`` (its keys and their order are a contract: the ``status`` key holds the
message, ``ok`` or why the run stopped, and ``run_status`` the status's name, e.g.
``error_limit``); :meth:`Summary.metrics` gives the sweep its columns, so a new text field can
never become a column by accident.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from tarek.blocks.status import RunStatus

__all__ = ["Summary", "SurfaceSummary", "EstimatorSummary", "StepResponseSummary", "LimitsSummary"]


def _metric(**kwargs) -> Any:
    return field(metadata={"metric": True}, **kwargs)


def _metrics_of(section) -> dict[str, Any]:
    return {f.name: getattr(section, f.name) for f in fields(section) if f.metadata.get("metric")}


@dataclass
class SurfaceSummary:
    """Of a sliding controller: when every |s_i| <= n_i first held (``None``: never), the largest
    |s_i| after that (rad/s), and the layers n (rad/s)."""

    surface_reached_time_s: float | None = _metric()
    max_abs_s_after_reaching: list[float] | None = _metric()
    boundary_layer_n: list[float] = _metric()


@dataclass
class EstimatorSummary:
    """Of a filter: the parameters' names, units, true, initial and final values, the filter's
    errors (estimate minus true; deg, deg/s), its mean NIS and the base-parameter errors."""

    theta_names: list[str]
    theta_units: list[str]
    theta_true: list[float] = _metric()
    theta_initial: list[float] = _metric()
    theta_hat_final: list[float] = _metric()
    max_abs_filter_position_error_deg: list[float] | None = _metric()
    max_abs_filter_velocity_error_deg_s: list[float] | None = _metric()
    max_abs_filter_position_error_after_1s_deg: list[float] | None = _metric()
    max_abs_filter_velocity_error_after_1s_deg_s: list[float] | None = _metric()
    filter_nis_mean: float | None = _metric()
    base_parameter_relative_error_initial: float = _metric()
    base_parameter_relative_error_final: float = _metric()
    base_regressor_condition_number: float = _metric()


@dataclass
class StepResponseSummary:
    """Of a step or waypoints reference, per joint (None for a joint without a move, or a metric
    the response never reached): the response to the last move (:mod:`tarek.outputs.step_response`),
    which begins at ``step_time_s``; rise time 10-90 % and settling time (2 % band, from the move's
    start) in s, overshoot in % of the move, steady-state error q - target (deg, the mean over the
    last 10 % of the response)."""

    step_time_s: list[float | None] = _metric()
    step_rise_time_s: list[float | None] = _metric()
    step_overshoot_percent: list[float | None] = _metric()
    step_settling_time_s: list[float | None] = _metric()
    step_steady_state_error_deg: list[float | None] = _metric()


@dataclass
class LimitsSummary:
    """Of a run with limits (per joint; ``None`` where the run does not have that limit), from the
    recorded samples (every control period T): the plant's actuator limit (N m) and how long
    (s, and the fraction of the samples) and by how much (max and RMS over the run of
    max(|tau| - limit, 0), N m) the torque sent to the plant exceeded it; how long the
    controller's output was at its own ``torque_limit_nm``; with hard stops, the contacts with
    the position limits (a contact: a run of samples at a limit), the time at a limit and the first
    contact's time (``None``: none)."""

    plant_torque_limit_nm: list[float] | None = _metric(default=None)
    torque_over_limit_time_s: list[float] | None = _metric(default=None)
    torque_over_limit_fraction: list[float] | None = _metric(default=None)
    max_torque_excess_nm: list[float] | None = _metric(default=None)
    rms_torque_excess_nm: list[float] | None = _metric(default=None)
    controller_saturation_time_s: list[float] | None = _metric(default=None)
    hard_stop_contacts: list[int] | None = _metric(default=None)
    hard_stop_contact_time_s: list[float] | None = _metric(default=None)
    hard_stop_first_contact_s: list[float | None] | None = _metric(default=None)


@dataclass
class Summary:
    """One run's summary (lists have one value per joint; errors in degrees)."""

    config: str
    robot: str
    joints: list[str]
    controller: str
    controller_parameters: dict
    duration_s: float = _metric()
    control_rate_hz: float = _metric()
    plant_step_s: float = _metric()
    max_abs_position_error_deg: list[float] = _metric()
    rms_position_error_deg: list[float] = _metric()
    max_abs_velocity_error_deg_s: list[float] = _metric()
    max_abs_torque_nm: list[float] = _metric()
    steps: int = _metric()
    wall_time_s: float = _metric()
    backend: str = "compiled"
    #: what stepped the plant: ``pinocchio`` (tarek's own) or ``mujoco: <model file>``
    plant_engine: str = "pinocchio"
    build_time_s: float = _metric(default=0.0)
    run_status: RunStatus = RunStatus.OK
    message: str = "ok"
    surface: SurfaceSummary | None = None
    estimator: EstimatorSummary | None = None
    step_response: StepResponseSummary | None = None
    limits: LimitsSummary | None = None
    warnings: list[str] = field(default_factory=list)

    _SECTIONS = ("surface", "estimator", "step_response", "limits")
    _NOT_IN_JSON = ("run_status", "message", "warnings", *_SECTIONS)

    @property
    def ok(self) -> bool:
        return self.run_status is RunStatus.OK

    def to_dict(self) -> dict:
        """``summary.json``: the fields in order, ``status`` (the message) and ``run_status``
        after ``build_time_s``, then the sections' fields and the warnings."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in self._NOT_IN_JSON}
        out["status"] = self.message
        out["run_status"] = self.run_status.name.lower()
        for name in self._SECTIONS:
            section = getattr(self, name)
            if section is not None:
                out.update({f.name: getattr(section, f.name) for f in fields(section)})
        out["warnings"] = list(self.warnings)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Summary:
        """Read back :meth:`to_dict` (a ``summary.json``)."""
        own = {f.name for f in fields(cls)} - set(cls._NOT_IN_JSON)
        sections: dict[str, Any] = {}
        for name, kind in (
            ("surface", SurfaceSummary),
            ("estimator", EstimatorSummary),
            ("step_response", StepResponseSummary),
            ("limits", LimitsSummary),
        ):
            keys = [f.name for f in fields(kind)]
            if keys[0] in data:
                sections[name] = kind(**{k: data[k] for k in keys})
        return cls(
            **{k: data[k] for k in own if k in data},
            run_status=RunStatus[data["run_status"].upper()],
            message=data["status"],
            warnings=list(data.get("warnings", [])),
            **sections,
        )

    def metrics(self) -> dict[str, Any]:
        """The numbers a sweep tabulates: every field declared a metric, of the run and its sections."""
        out = _metrics_of(self)
        for name in self._SECTIONS:
            section = getattr(self, name)
            if section is not None:
                out.update(_metrics_of(section))
        return out
