"""The variables of an FMU, one table for FMI 2 and FMI 3: every scalar of a pipeline or plant FMU
with its value reference, causality, variability, unit, start value and where its value lives in
the instance (:class:`VariableKind`), made from the blocks' declared layouts; the plant's
dependency lists; the pipeline's torque bound (:mod:`tarek.blocks.limits`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from tarek.blocks.layout import (
    Layout,
    pipeline_input_layout,
    plant_input_layout,
    plant_state_layout,
)
from tarek.blocks.limits import TORQUE_BOUND_FACTOR, torque_bound
from tarek.codegen.emit import layout_header, pipeline_layouts
from tarek.codegen.sources import plant_header
from tarek.errors import ConfigError
from tarek.fmu.units import fmi_unit, squared_per_second
from tarek.simulation.experiment import Experiment
from tarek.simulation.plant import Plant

__all__ = ["VariableKind", "Real", "Model", "pipeline_model", "plant_model", "TORQUE_BOUND_FACTOR"]


class VariableKind(IntEnum):
    """Where an FMU variable's value lives in the instance (the VR table of ``model.h``)."""

    INPUT = 0
    PARAMETER = 1
    RECORD = 2
    STATE = 3
    DERIVATIVE = 4  # a state's time derivative, computed when read (the plant's der(q), der(v))


@dataclass
class Real:
    name: str
    causality: str  # input, output, parameter
    kind: VariableKind
    index: int
    unit: str
    description: str
    start: float | None = None
    variability: str | None = None
    initial: str | None = None
    derivative: int | None = None  # the value reference of the state this is the derivative of
    minimum: float | None = None  # the physical range: >= minimum (> minimum when positive)
    positive: bool = False


@dataclass
class Model:
    """What an FMU wraps: its generated functions and C, variables, arrays and defines of
    ``model.h``, ``layout.h``, and each output's and derivative's dependencies (value references
    of the inputs and states it depends on, by its value reference)."""

    functions: list
    c_files: tuple[str, ...]  # the C of tarek/codegen/c it needs
    reals: list[Real]
    arrays: dict[str, np.ndarray]
    defines: dict[str, object]
    header: str
    dependencies: dict[int, list[int]]

    @property
    def pipeline(self) -> bool:
        """True for a pipeline (a sampled controller), False for a plant."""
        return self.defines["TAREK_PIPELINE"] == 1

    @property
    def model_exchange(self) -> bool:
        """True for a model with continuous states (the plant): also a Model Exchange FMU."""
        return any(r.derivative is not None for r in self.reals)


def _indexed(name, count, causality, kind, first, unit, what, starts=None, variability=None, labels=None):
    """The scalars ``name[1..count]``; ``unit`` one for all, or a list with one per scalar."""
    return [
        Real(
            f"{name}[{i + 1}]",
            causality,
            kind,
            first + i,
            unit if isinstance(unit, str) else unit[i],
            f"{what} ({labels[i] if labels is not None else i + 1})",
            None if starts is None else float(starts[i]),
            variability,
        )
        for i in range(count)
    ]


def _slot_reals(layout: Layout, name: str, causality: str, kind: VariableKind, values=None, labels=None, units=None):
    """The scalar variables of slot ``name`` of ``layout`` (its unit, or ``units`` per scalar, and
    description); ``values``: the whole vector of the layout, whose slot gives the start values."""
    slot, where = layout[name], layout.slice(name)
    starts = None if values is None else values[where]
    unit = slot.unit if units is None else units
    return _indexed(name, slot.size, causality, kind, where.start, unit, slot.description, starts, None, labels)


def pipeline_model(experiment: Experiment) -> Model:
    pipeline = experiment.pipeline
    n, ekf = pipeline.n, pipeline.estimator
    U, R, layout = pipeline_input_layout(n), pipeline.record_layout, pipeline.parameters
    q_ref0, v_ref0, a_ref0 = pipeline.trajectory(0.0)
    u0 = U.pack({"q_meas": q_ref0, "v_meas": 0.0, "q_ref": q_ref0, "v_ref": v_ref0, "a_ref": a_ref0})
    reals: list[Real] = []
    for name in U.names:
        if name != "v_meas" or ekf is None:  # with an estimator the measured velocity is not used
            reals += _slot_reals(U, name, "input", VariableKind.INPUT, u0)
    y0 = np.zeros(R.size)
    outputs = ["tau"]
    if ekf is not None:
        y0[R.slice("theta_hat")] = ekf.theta0
        outputs += list(ekf.fmu_signals)
    outputs += pipeline.controller.signal_names
    labels = {} if ekf is None else {"theta_hat": ekf.parameter_names}
    # theta's scalars carry their own units (kg, kg m, kg m^2; 1 for a logarithm), Q2 theta^2/s
    theta = [] if ekf is None else [fmi_unit(u) for u in ekf.param.units]
    units = {} if ekf is None else {"theta_hat": theta, "theta_0": theta, "Q2": [squared_per_second(u) for u in theta]}
    for name in outputs:
        reals += _slot_reals(R, name, "output", VariableKind.RECORD, labels=labels.get(name), units=units.get(name))
    tunables = list(pipeline.controller.tunables) + ([] if ekf is None else list(ekf.tunables))
    for t in tunables:
        values = layout[t.name]
        first = len(reals)
        reals += _indexed(
            t.name,
            values.size,
            "parameter",
            VariableKind.PARAMETER,
            layout.slices[t.name].start,
            units.get(t.name, t.unit),
            t.description,
            values,
            t.variability,
            t.labels,
        )
        for r in reals[first:]:
            r.minimum, r.positive = t.minimum, t.positive
    arrays = {"U0": u0, "P0": layout.vector(), "X0": pipeline.initial_state_vector(), "Y0": y0}
    arrays["TAU_BOUND"] = torque_bound(experiment.plant_model.effort_limit)
    defines = {"TAREK_PIPELINE": 1, "TAREK_USES_V_MEAS": int(ekf is None), "TAREK_DT": repr(pipeline.dt)}
    defines["TAREK_TORQUE_BOUND_FACTOR"] = repr(TORQUE_BOUND_FACTOR)
    header = layout_header(n, [*pipeline_layouts(pipeline), U], [pipeline.control_function])
    defines["TAREK_MODEL_WORK_SIZE"] = "(TAREK_REFERENCE_SIZE + TAREK_N)"  # the reference input and tau
    defines["TAREK_CONTINUOUS_STATES"] = 0
    # no output depends directly on an input: they change at the samples, in doStep
    dependencies: dict[int, list[int]] = {vr: [] for vr, r in enumerate(reals) if r.causality == "output"}
    return Model([pipeline.control_function], ("step.c",), reals, arrays, defines, header, dependencies)


def plant_model(experiment: Experiment) -> Model:
    plant, n = experiment.plant, experiment.plant_model.n
    if not isinstance(plant, Plant):
        raise ConfigError(
            f"{experiment.file or experiment.name}: a plant FMU is tarek's own plant (plant.engine: pinocchio); "
            "a MuJoCo plant has none: export the pipeline FMU and step it against MuJoCo"
        )
    q0, v0 = experiment.initial_state()
    q0 = experiment.pipeline.trajectory(0.0)[0] if q0 is None else q0
    v0 = np.zeros(n) if v0 is None else v0
    U, X = plant_input_layout(n), plant_state_layout(n)
    u0, x0 = U.pack({"tau": 0.0}), X.pack({"q": q0, "v": v0})
    reals = _slot_reals(U, "tau", "input", VariableKind.INPUT, u0)
    states = [r for name in ("q", "v") for r in _slot_reals(X, name, "output", VariableKind.STATE, x0)]
    first_state = len(reals)
    for r in states:
        r.initial = "exact"
    reals += states
    derivative_units = {"rad": "rad/s", "rad/s": "rad/s2"}
    reals += [
        Real(
            f"der({r.name})",
            "local",
            VariableKind.DERIVATIVE,
            r.index,
            derivative_units[r.unit],
            f"time derivative of {r.name}",
            derivative=first_state + i,
        )
        for i, r in enumerate(states)
    ]
    starts, pis, disturbances = plant.segments()
    arrays = {
        "U0": u0,
        "P0": np.zeros(0),
        "X0": x0,
        "Y0": np.zeros(0),
        "SEG_START": np.asarray(starts, dtype=np.int64),
        "SEG_PI": pis.ravel(),
        "SEG_DIST": disturbances.ravel(),
        "PLANT_P": plant.step_parameters(),
    }
    defines = {
        "TAREK_PIPELINE": 0,
        "TAREK_PLANT_H": repr(plant.dt),
        "TAREK_NSEG": len(starts),
        "TAREK_MODEL_WORK_SIZE": 1,  # none: a step's scratch is its tarek_plant_run (loop.h)
        "TAREK_CONTINUOUS_STATES": X.size,
    }
    (terms, step), ode = plant.step_functions(), plant.derivative_function()
    header, dependencies = plant_header(plant, terms, step, ode), _plant_dependencies(ode, reals)
    return Model([terms, step, ode], ("advance.c",), reals, arrays, defines, header, dependencies)


def _plant_dependencies(ode, reals: list[Real]) -> dict[int, list[int]]:
    """The plant's outputs (q, v: each its own state) and derivatives: the value references each
    depends on, from the structural sparsity of the generated dynamics (``ode``'s Jacobians; q'
    = v, and v' = ABA depends on the q, v and tau it reads: for an arm whose first joint turns
    about gravity, not on q[1])."""
    import casadi as ca

    vr = {(r.kind, r.index): k for k, r in enumerate(reals) if r.kind != VariableKind.DERIVATIVE}
    n = ode.size1_in(0)
    knowns = [[vr[(VariableKind.STATE, j)] for j in range(n)], [vr[(VariableKind.STATE, n + j)] for j in range(n)]]
    knowns.append([vr[(VariableKind.INPUT, j)] for j in range(n)])
    # pattern[output][i]: which entries of known i each row of q_dot (output 0) or v_dot (1) reads
    pattern = [[np.array(ca.DM(ode.sparsity_jac(i, output), 1)) != 0 for i in range(3)] for output in range(2)]
    dependencies: dict[int, list[int]] = {k: [k] for k, r in enumerate(reals) if r.causality == "output"}
    for k, r in enumerate(reals):
        if r.kind != VariableKind.DERIVATIVE:
            continue
        output, row = divmod(r.index, n)  # q_dot or v_dot, and which joint
        pairs = zip(knowns, pattern[output], strict=True)
        dependencies[k] = sorted(ref for refs, used in pairs for ref, u in zip(refs, used[row], strict=True) if u)
    return dependencies
