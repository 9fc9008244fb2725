"""The identification configuration: a strict YAML schema of its own (not an experiment config).

``tarek identify CONFIG.yaml`` reads one mapping with the keys of
:class:`IdentificationConfig`; ``extends:`` and ``--set KEY=VALUE`` work as for experiment
configs (:mod:`tarek.config`). Unknown keys, wrong types and impossible values raise one
:class:`~tarek.errors.ConfigError` naming the file, the key and what is allowed. Angles
are in degrees, everything else SI. Checks that need the robot (list lengths) happen when
the identification runs and raise the same error.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from pydantic import model_validator

from tarek.config import ControllerModelSpec, ControllerSpec, FrictionSpec, RobotFields, load_config
from tarek.control.pid import PIDSpec
from tarek.spec import PerJoint, Strict, check_plant_step, spec_field

__all__ = ["IdentificationConfig", "load_identification_config"]


class LimitsSpec(Strict):
    """Joint limits the exciting (and validation) motion must respect."""

    lower_deg: PerJoint | None = spec_field(
        None, "deg", "lowest position per joint; null: the URDF's (+-180 deg if unbounded)"
    )
    upper_deg: PerJoint | None = spec_field(None, "deg", "highest position per joint; null: the URDF's")
    margin_deg: float = spec_field(0.0, "deg", "kept from both position limits", ge=0)
    velocity_deg_s: PerJoint | None = spec_field(
        None, "deg/s", "largest |v| per joint; null: the URDF's velocity limit"
    )
    velocity_fraction: float = spec_field(1.0, "", "multiplies the velocity limits", gt=0, le=1)
    acceleration_deg_s2: PerJoint = spec_field(..., "deg/s^2", "largest |a| per joint (URDF files have none)")


class ExcitationSpec(Strict):
    """The exciting trajectory: a finite Fourier series per joint, coefficients optimized for
    the condition number of the stacked base regressor (Swevers et al.)."""

    harmonics: int = spec_field(5, "", "number of harmonics N per joint", ge=1, le=20)
    frequency_hz: float = spec_field(0.1, "Hz", "fundamental frequency f (period 1/f)", gt=0)
    periods: int = spec_field(2, "", "periods recorded for fitting", ge=1)
    center_deg: PerJoint | None = spec_field(
        None, "deg", "offset q0 the optimizer starts from; null: the middle of the limits"
    )
    limits: LimitsSpec
    start_at_rest: bool = spec_field(True, "", "v(0) = a(0) = 0 (the first harmonic follows from the others)")
    optimize: bool = spec_field(True, "", "optimize the coefficients; false: a random feasible trajectory (seeded)")
    samples: int = spec_field(
        100, "", "instants per period of the stacked regressor whose condition number is minimized", ge=5
    )
    max_iterations: int = spec_field(50, "", "SLSQP iterations", ge=1)
    restarts: int = spec_field(1, "", "random starts optimized; the best is kept", ge=1)
    seed: int = spec_field(0, "", "seed of the random start", ge=0, lt=2**64)


class DerivativeSpec(Strict):
    """How velocities and accelerations are obtained from positions (zero phase)."""

    method: Literal["savgol", "butterworth"] = spec_field(
        "savgol", "", "Savitzky-Golay polynomial fit, or Butterworth filtfilt plus central differences"
    )
    window_s: float = spec_field(
        0.2,
        "s",
        "Savitzky-Golay window (keep its cutoff, about (polyorder + 1) / (3 window_s) Hz, above the motion's "
        "highest harmonic)",
        gt=0,
    )
    polyorder: int = spec_field(4, "", "Savitzky-Golay polynomial order", ge=2)
    cutoff_hz: float = spec_field(10.0, "Hz", "Butterworth cutoff", gt=0)
    order: int = spec_field(4, "", "Butterworth order", ge=1)
    decimate: int | None = spec_field(
        None,
        "",
        "keep every k-th filtered sample; null: one per filter window (independent rows), or more when that "
        "would give fewer than 10 equations (samples x fitted joints) per parameter",
        ge=1,
    )


def _pair(values, key: str, kind=float):
    if values is not None and (len(values) != 2 or not kind(values[0]) < kind(values[1])):
        raise ValueError(f"{key} takes [first, last] with first < last, got {values}")


class DataSpec(Strict):
    """Recorded data (instead of simulating): one log (CSV, Parquet or ROS bag) or several CSV or
    Parquet files (one per signal) joined on their time column, columns found by joint name,
    resampled, windowed and converted to joint torques (``tarek.identification.logs``)."""

    file: str | list[str] | None = spec_field(
        None,
        "",
        "log to identify from (CSV, Parquet or ROS bag), or a list of CSV or Parquet files joined on their time "
        "column (relative to this config); null: simulate; --data overrides",
    )
    format: Literal["auto", "csv", "parquet", "rosbag"] = spec_field(
        "auto",
        "",
        "the log's format; auto: by its name (.parquet/.pq: Parquet; .bag, .mcap, .db3 or a folder with "
        "metadata.yaml: ROS bag; anything else: CSV, with ',', ';' or tab, quotes and # comment lines)",
    )
    topic: str | None = spec_field(
        None,
        "",
        "a ROS bag's sensor_msgs/JointState topic (joints matched by name, effort as torque); null: the bag's "
        "only JointState topic",
    )
    time_column: str = spec_field("time", "", "the time column of every file (s); a ROS bag has its own clock")
    validation_file: str | None = spec_field(None, "", "log to validate on; null: validation_window_s or fraction")
    validation_window_s: list[float] | None = spec_field(
        None, "s", "[start, end] of the log kept for validation (outside window_s); null: validation_fraction"
    )
    validation_fraction: float = spec_field(0.25, "", "share of the data kept for validation (not fitted)", gt=0, lt=1)
    position_column: str = spec_field(
        "q",
        "",
        "the position columns: a prefix (q: q[1]..q[n]; tarek run's q or q_meas) or a pattern with {joint} "
        "(URDF joint name) or {i} (1-based index), e.g. '- {joint}_position'",
    )
    torque_column: str = spec_field("tau", "", "the torque (or effort) columns: a prefix or a pattern")
    velocity_column: str | None = spec_field(
        "v", "", "velocity columns: a prefix (used when present) or a pattern (required); null: differentiate q"
    )
    acceleration_column: str | None = spec_field(
        "a", "", "acceleration columns: a prefix (used when present) or a pattern; null: differentiate"
    )
    resample_hz: float | Literal["auto"] | None = spec_field(
        "auto",
        "Hz",
        "resample onto a uniform clock at this rate (linear interpolation, exact repeated rows dropped first); "
        "auto: the median step's rate, and a uniform single-file log is kept as it is; null: refuse a "
        "non-uniform log",
    )
    rows: list[int] | None = spec_field(
        None, "", "[first, last] data rows kept (1-based, inclusive, of the first file)"
    )
    window_s: list[float] | None = spec_field(None, "s", "[start, end] of the log kept for fitting (its own clock)")
    torque_gain: PerJoint = spec_field(
        1.0, "", "per joint: torque = gain * recorded effort (e.g. reduction ratio * motor constant)"
    )
    transmission: list[list[float]] | None = spec_field(
        None,
        "",
        "n x n matrix R when the log is motor-side: q = R^-1 q_motor, tau = R^T tau_motor (a coupled wrist: "
        "R not diagonal); null: joint-side",
    )
    derivatives: DerivativeSpec = spec_field(DerivativeSpec(), "", "filtering and differentiation")

    @model_validator(mode="after")
    def _ranges(self):
        if isinstance(self.resample_hz, float) and not self.resample_hz > 0:
            raise ValueError("resample_hz must be > 0 (or auto, or null)")
        _pair(self.rows, "rows", int)
        _pair(self.window_s, "window_s")
        _pair(self.validation_window_s, "validation_window_s")
        if self.validation_file is not None and self.validation_window_s is not None:
            raise ValueError("give validation_file or validation_window_s, not both")
        if self.rows is not None and self.rows[0] < 1:
            raise ValueError(f"rows are 1-based, got {self.rows}")
        return self


class PayloadSpec(Strict):
    """An unknown point mass carried by a link of the simulated arm (the model does not know it)."""

    link: str | int = spec_field(..., "", "link or joint name, or 1-based joint index")
    mass_kg: float = spec_field(..., "kg", "its mass", gt=0)
    position_m: list[float] | None = spec_field(
        None, "m", "position in the link's joint frame; null: the link's centre of mass"
    )


class SimulationSpec(Strict):
    """The simulated recording: the arm tracks the exciting trajectory in closed loop
    (tarek.simulation.simulate), with noisy position measurements and torque readings."""

    duration_s: float | None = spec_field(
        None, "s", "length of the fitting run; null: excitation.periods / frequency_hz"
    )
    control_rate_hz: float = spec_field(1000.0, "Hz", "controller rate = sample rate of the recording", gt=0)
    plant_step_s: float = spec_field(2e-4, "s", "RK4 step of the plant; must divide the control period", gt=0)
    controller: ControllerSpec = spec_field(
        PIDSpec(type="pid", kp=[100.0], kd=[20.0], ki=[0.0]), "", "the control law (as in an experiment config)"
    )
    controller_model: ControllerModelSpec = spec_field(ControllerModelSpec(), "", "the controller's model")
    friction: FrictionSpec = spec_field(FrictionSpec(), "", "friction of the simulated arm")
    payload: PayloadSpec | None = spec_field(None, "", "an unknown payload of the simulated arm")
    position_noise_deg: PerJoint = spec_field(0.0, "deg", "standard deviation of the position measurement noise")
    torque_noise_nm: PerJoint = spec_field(0.0, "N m", "standard deviation of the torque measurement noise")
    seed: int = spec_field(0, "", "seed of the noise (torque noise: the seed sequence [seed, 1])", ge=0, lt=2**64)


class ValidationSpec(Strict):
    """The validation run (simulation only): a random Fourier motion within the same limits."""

    duration_s: float = spec_field(10.0, "s", "length", gt=0)
    frequency_hz: float | None = spec_field(None, "Hz", "fundamental frequency; null: the excitation's")
    seed: int = spec_field(1, "", "seed of the random coefficients and of the noise", ge=0, lt=2**64)
    fill: float = spec_field(0.7, "", "share of the most restrictive limit used", gt=0, le=1)


class EstimationSpec(Strict):
    """Least squares on the stacked base regressor."""

    weighted: bool = spec_field(True, "", "weighted least squares (per-joint noise from OLS residuals); false: OLS")
    friction: bool = spec_field(False, "", "identify viscous and Coulomb friction per joint too")
    coulomb: Literal["sign", "tanh"] = spec_field(
        "sign", "", "the Coulomb law: sign(v), or the smooth tanh(v / coulomb_speed_deg_s) (sticking and slow samples)"
    )
    coulomb_speed_deg_s: float = spec_field(1.0, "deg/s", "velocity scale of the tanh Coulomb law", gt=0)
    stribeck: bool = spec_field(
        False, "", "with friction: a Stribeck term exp(-(v / stribeck_speed_deg_s)^2) sign(v) per joint, >= 0"
    )
    stribeck_speed_deg_s: float = spec_field(3.0, "deg/s", "velocity scale of the Stribeck term", gt=0)
    offsets: bool = spec_field(False, "", "a constant torque offset per joint (sensor bias, cable forces)")
    armature: bool = spec_field(False, "", "the rotor inertia I_a per joint (adds I_a q'' to its torque), >= 0")
    rest_speed_deg_s: float = spec_field(
        2.0,
        "deg/s",
        "validation: a joint slower than this is at rest; the torque RMS is reported moving and at rest "
        "(at rest the Coulomb torque has the sign of a noise-level velocity)",
        gt=0,
    )
    fit_joints: list[str] | None = spec_field(
        None,
        "",
        "the joints whose torques are fitted (all recorded joints still move the model; e.g. leave out a joint "
        "whose effort is not a torque); null: every joint",
    )
    max_condition_number: float = spec_field(
        100.0,
        "",
        "stop when the column-normalized stacked regressor's condition number is above this: the log does not "
        "excite every parameter (a 1 % torque error could move the least excited combination by more than this "
        "many %); designed excitations give 5 to 30",
        gt=1,
    )
    friction_min_speed_deg_s: float = spec_field(
        1.0,
        "deg/s",
        "with friction: a joint's samples slower than this are left out of the fit (where it sticks or crawls, "
        "the sign of the filtered velocity does not give the Coulomb torque's)",
        ge=0,
    )


class ConsistentSpec(Strict):
    """A physically consistent estimate of all standard parameters (log-Cholesky) mapping onto
    the base estimate, written as a URDF."""

    enabled: bool = spec_field(True, "", "compute it and write identified.urdf")
    regularization: float = spec_field(
        1e-2, "", "weight of the pull towards the prior in the null space of the base map", ge=0
    )
    prior_mass_scale: float = spec_field(1.0, "", "the prior is the URDF with masses and inertias times this", gt=0)


class IdentificationConfig(RobotFields):
    """One identification: robot, exciting trajectory, data (simulated or recorded), estimation."""

    joints: list[str] | None = spec_field(
        None, "", "the joints that move (every other joint of the URDF is locked); null: all but locked_joints"
    )
    locked_positions: dict[str, float | Literal["recorded"]] = spec_field(
        {},
        "rad or m",
        "where locked joints are frozen (default: the URDF's neutral position); recorded: the mean of the joint's "
        "position column in the log",
    )
    excitation: ExcitationSpec | None = spec_field(
        None, "", "the exciting trajectory to design and simulate; not needed for recorded data"
    )
    data: DataSpec = spec_field(DataSpec(), "", "recorded data; without data.file (or --data) the arm is simulated")
    simulation: SimulationSpec = spec_field(SimulationSpec(), "", "the simulated recording")
    validation: ValidationSpec = spec_field(ValidationSpec(), "", "the validation run of a simulation")
    estimation: EstimationSpec = spec_field(EstimationSpec(), "", "least squares")
    physically_consistent: ConsistentSpec = spec_field(ConsistentSpec(), "", "consistent standard parameters and URDF")

    @model_validator(mode="after")
    def _plant_step_divides_control_period(self):
        check_plant_step(
            self.simulation.control_rate_hz,
            self.simulation.plant_step_s,
            "simulation.plant_step_s",
            "simulation.control_rate_hz",
        )
        return self


def load_identification_config(path: str | Path, overrides: Sequence[str] = ()) -> tuple[IdentificationConfig, Path]:
    """Load (with ``extends:`` and ``KEY=VALUE`` overrides) and validate; returns the config
    and its resolved file. ``path`` may name a shipped config (``identify_ur5``)."""
    return load_config(path, overrides, schema=IdentificationConfig, shipped="identify_*.yaml")
