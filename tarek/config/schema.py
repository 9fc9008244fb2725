"""The experiment's schema: the blocks' specs (each beside its block) composed into one
:class:`ExperimentConfig`, with the unions of trajectory profiles and controllers built from
their registries (:data:`tarek.blocks.trajectories.PROFILES`, :data:`tarek.control.CONTROLLERS`),
and the parts that belong to the experiment itself (the models, the plant, the measurement,
the events, the divergence limit and the outputs).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal, Union

from pydantic import Field, model_validator

from tarek.blocks.trajectories import PROFILES, ChirpSpec, FourierSpec
from tarek.control import CONTROLLERS
from tarek.control.base import TorqueLimit, torque_limit_field
from tarek.estimation.ekf import EKFSpec
from tarek.spec import PerJoint, Strict, check_plant_step, spec_field

__all__ = [
    "ExperimentConfig",
    "RobotFields",
    "ProfileSpec",
    "ControllerSpec",
    "EventSpec",
    "PayloadSpec",
    "DisturbanceSpec",
    "PlantSpec",
    "ControllerModelSpec",
    "FrictionSpec",
    "MeasurementSpec",
    "DivergenceSpec",
    "OutputSpec",
]

#: control samples one run may have: every one is recorded (row arrays), so memory bounds it
MAX_SAMPLES = 1e7
#: plant steps at which an event may start or end: times are counted in plant steps (int64 in the
#: generated loop), exactly up to 2^53 (the integers a float holds)
MAX_EVENT_STEP = 2**53

if TYPE_CHECKING:  # what the registries hold, spelled out for the type checker
    from tarek.blocks.trajectories import (
        ConstantSpec,
        DifficultSpec,
        QuinticSpec,
        RampSpec,
        SimpleSpec,
        StepSpec,
        WaypointsSpec,
    )
    from tarek.control.pd_gravity import PDGravitySpec
    from tarek.control.pid import PIDSpec
    from tarek.control.smc import SMCSpec
    from tarek.control.smfc import SMFCSpec

    ProfileSpec = Annotated[
        DifficultSpec
        | SimpleSpec
        | QuinticSpec
        | FourierSpec
        | ConstantSpec
        | StepSpec
        | RampSpec
        | WaypointsSpec
        | ChirpSpec,
        Field(discriminator="type"),
    ]
    ControllerSpec = Annotated[PIDSpec | PDGravitySpec | SMCSpec | SMFCSpec, Field(discriminator="type")]
else:  # one profile or controller kind more is one registry entry more
    ProfileSpec = Annotated[Union[tuple(p.spec for p in PROFILES.values())], Field(discriminator="type")]  # noqa: UP007
    ControllerSpec = Annotated[Union[tuple(c.spec for c in CONTROLLERS.values())], Field(discriminator="type")]  # noqa: UP007


class FrictionSpec(Strict):
    """Joint friction F(v) = viscous v + coulomb sign(v), eqs. (2.28)-(2.31)."""

    viscous: PerJoint = spec_field(0.0, "N m s/rad", "viscous coefficient")
    coulomb: PerJoint = spec_field(0.0, "N m", "Coulomb (dry) friction torque")


class _ArmSpec(Strict):
    link_masses_kg: dict[str, float] = spec_field(
        {}, "kg", "new mass per link (keys: link or joint name, or 1-based joint index); inertia scales with it"
    )
    mass_scale: float = spec_field(1.0, "", "multiplies every link's mass and inertia (after link_masses_kg)", gt=0)


class ControllerModelSpec(_ArmSpec):
    """How the controller's model differs from the URDF (the robot as it is described)."""

    friction: FrictionSpec = spec_field(FrictionSpec(), "", "friction the controller assumes")


class PlantSpec(_ArmSpec):
    """The simulated arm: the URDF's model changed as given here (the true arm), integrated by
    fixed-step RK4; or (``engine: mujoco``) the MuJoCo model at ``model``, stepped by MuJoCo."""

    friction: FrictionSpec = spec_field(FrictionSpec(), "", "the plant's joint friction")
    initial_q_deg: list[float] | None = spec_field(None, "deg", "initial positions; null: on the trajectory at t = 0")
    initial_v_deg_s: list[float] | None = spec_field(None, "deg/s", "initial velocities; null: at rest")
    torque_limit_nm: TorqueLimit = torque_limit_field(
        "the actuators' symmetric torque limit: the joints get at most this, whatever they are sent (then the "
        "events' disturbance is added)"
    )
    joint_limits: Literal["stop", "warn"] = spec_field(
        "warn",
        "",
        "at the URDF's position limits: stop (an inelastic hard stop; joints without limits never stop) or warn "
        "(the joint moves on and the run warns)",
    )
    engine: Literal["pinocchio", "mujoco"] = spec_field(
        "pinocchio",
        "",
        "pinocchio: the URDF's model by tarek's RK4; mujoco: the MuJoCo model at plant.model, its joints matched by "
        "name (docs/mujoco.md)",
    )
    model: str | None = spec_field(
        None, "", "engine mujoco: the MJCF (.xml) or URDF MuJoCo simulates (relative like robot:)"
    )
    integrator: Literal["RK4", "Euler", "implicit", "implicitfast"] | None = spec_field(
        None, "", "engine mujoco: MuJoCo's integrator; null: the model's (<option integrator>)"
    )
    keep_model_timestep: bool = spec_field(
        False,
        "",
        "engine mujoco: step with the model's own <option timestep> instead of plant_step_s (it must divide the "
        "control period)",
    )
    armature: PerJoint | None = spec_field(
        None,
        "kg m^2",
        "engine mujoco: rotor inertia of the driven joints (one for all or one per joint), set after loading; null: "
        "the model's (kg for a slide joint)",
    )
    damping: PerJoint | None = spec_field(
        None,
        "N m s/rad",
        "engine mujoco: viscous damping of the driven joints (one for all or one per joint), set after loading; "
        "null: the model's (N s/m for a slide joint)",
    )

    @model_validator(mode="after")
    def _a_model_for_mujoco(self):
        if self.engine == "mujoco" and self.model is None:
            raise ValueError("plant.engine: mujoco needs plant.model, the MJCF or URDF MuJoCo simulates")
        if self.engine == "pinocchio":
            given = [k for k in ("model", "integrator", "armature", "damping") if getattr(self, k) is not None]
            given += ["keep_model_timestep"] if self.keep_model_timestep else []
            if given:
                raise ValueError(
                    f"plant.{given[0]} is for plant.engine: mujoco; the pinocchio plant is the URDF's model by RK4"
                )
        return self


class MeasurementSpec(Strict):
    """Sensor model: Gaussian noise on the sampled joint positions and velocities."""

    position_noise_deg: PerJoint = spec_field(0.0, "deg", "standard deviation of the position noise")
    velocity_noise_deg_s: PerJoint = spec_field(0.0, "deg/s", "standard deviation of the velocity noise")


class PayloadSpec(Strict):
    """A point mass carried by a link of the plant (section 7.2.3)."""

    type: Literal["payload"]
    link: str | int = spec_field(..., "", "link or joint name, or 1-based joint index")
    mass_kg: float = spec_field(..., "kg", "mass added (negative removes)")
    start_s: float = spec_field(..., "s", "when it is picked up", ge=0)
    end_s: float | None = spec_field(None, "s", "when it is put down; null: never")
    position_m: list[float] | None = spec_field(
        None, "m", "position in the link's joint frame; null: the link's centre of mass"
    )


class DisturbanceSpec(Strict):
    """A step disturbance torque added to the plant input."""

    type: Literal["disturbance"]
    torque_nm: PerJoint = spec_field(..., "N m", "torque per joint")
    start_s: float = spec_field(..., "s", "when it starts", ge=0)
    end_s: float | None = spec_field(None, "s", "when it ends; null: never")


EventSpec = Annotated[PayloadSpec | DisturbanceSpec, Field(discriminator="type")]


class DivergenceSpec(Strict):
    """When a run is stopped as diverged (non-finite values always stop it)."""

    max_position_error_deg: float = spec_field(45.0, "deg", "largest allowed |q - q_ref| on any joint", gt=0)


class OutputSpec(Strict):
    """What a run writes besides summary.json (whose metrics always use every control sample)."""

    record_rate_hz: float | None = spec_field(
        None,
        "Hz",
        "rate of the rows of the time series (every k-th control sample, "
        "k = control_rate_hz / record_rate_hz rounded); null: every sample",
        gt=0,
    )
    format: Literal["csv", "parquet"] = spec_field(
        "csv", "", "timeseries.csv (text) or timeseries.parquet (binary, smaller and faster to write and read)"
    )


class RobotFields(Strict):
    """The arm a config is about (shared by experiments and identifications)."""

    description: str = spec_field("", "", "what the config is for")
    robot: str = spec_field(
        ...,
        "",
        "URDF path (relative to the working directory, the config or the repository) or example-robot-data name",
    )
    locked_joints: list[str] = spec_field(
        [], "", "joints frozen at the neutral configuration (e.g. the Panda's fingers)"
    )
    gravity: list[float] | None = spec_field(None, "m/s^2", "gravity vector in the base frame; null: (0, 0, -9.81)")


class ExperimentConfig(RobotFields):
    """One closed-loop experiment."""

    duration: float = spec_field(..., "s", "simulated time", gt=0)
    control_rate_hz: float = spec_field(
        1000.0, "Hz", "controller sampling rate (zero-order hold between samples)", gt=0
    )
    plant_step_s: float = spec_field(1e-4, "s", "RK4 step of the plant; must divide the control period", gt=0)
    seed: int = spec_field(0, "", "seed of the measurement noise", ge=0, lt=2**64)
    trajectory: list[ProfileSpec] = spec_field(
        ..., "", "one profile for every joint, or a list of one profile per joint (a single mapping is a list of one)"
    )
    controller: ControllerSpec = spec_field(..., "", "the control law")
    estimator: Annotated[EKFSpec, Field(discriminator="type")] | None = spec_field(
        None, "", "state and parameter estimator; null: the controller sees the measured q and v"
    )
    controller_model: ControllerModelSpec = spec_field(ControllerModelSpec(), "", "the controller's estimated model")
    plant: PlantSpec = spec_field(PlantSpec(), "", "the simulated arm")
    measurement: MeasurementSpec = spec_field(MeasurementSpec(), "", "sensor noise")
    events: list[EventSpec] = spec_field([], "", "payloads and disturbances during the run")
    divergence: DivergenceSpec = spec_field(DivergenceSpec(), "", "when to stop a run as diverged")
    output: OutputSpec = spec_field(OutputSpec(), "", "the time series a run writes")
    backend: Literal["compiled", "vm"] = spec_field(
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
        if rate is not None and not self.control_rate_hz / rate <= MAX_SAMPLES:
            raise ValueError(
                f"output.record_rate_hz = {rate:g} keeps every {self.control_rate_hz / rate:.3g}-th control sample, "
                f"more than the {MAX_SAMPLES:.0e} samples a run may have: the lowest rate is control_rate_hz / "
                f"{MAX_SAMPLES:.0e} = {self.control_rate_hz / MAX_SAMPLES:.3g} Hz"
            )
        return self

    @model_validator(mode="after")
    def _a_run_that_fits_in_memory(self):
        samples = self.duration * self.control_rate_hz
        if samples > MAX_SAMPLES:
            raise ValueError(
                f"duration x control_rate_hz = {samples:.3g} control samples, more than the {MAX_SAMPLES:.0e} a run "
                "keeps in memory (every sample is recorded): shorten the run or lower the rate"
            )
        return self

    @model_validator(mode="after")
    def _trajectories_below_the_nyquist_rate(self):
        nyquist = 0.5 * self.control_rate_hz
        for i, spec in enumerate(self.trajectory):
            if isinstance(spec, FourierSpec):
                highest, what = spec.frequency_hz * max(1, len(spec.sin_deg), len(spec.cos_deg)), "harmonic"
            elif isinstance(spec, ChirpSpec):
                highest, what = spec.highest_frequency_hz, "frequency"
            else:  # the only profiles with a frequency
                continue
            if highest >= nyquist:
                raise ValueError(
                    f"trajectory.{i}: its highest {what}, {highest:.4g} Hz, is not below half the control rate "
                    f"({nyquist:.4g} Hz): the controller could not follow it"
                )
        return self

    @model_validator(mode="after")
    def _plant_step_divides_control_period(self):
        check_plant_step(self.control_rate_hz, self.plant_step_s)
        return self

    @model_validator(mode="after")
    def _event_times_count_as_plant_steps(self):
        h = self.plant_step_s
        for i, event in enumerate(self.events):
            for name in ("start_s", "end_s"):
                t = getattr(event, name)
                if t is not None and not t / h <= MAX_EVENT_STEP:  # a negative end_s: _events says why
                    raise ValueError(
                        f"events.{i}.{name} = {t:g} s is {t / h:.3g} plant steps of plant_step_s = {h:g} s, "
                        f"more than the {MAX_EVENT_STEP:.3g} a run counts"
                        + (" (null: never)" if name == "end_s" else "")
                    )
        return self
