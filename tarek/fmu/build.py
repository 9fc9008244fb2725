"""``tarek export-fmu``: native FMI 2.0 / 3.0 co-simulation FMUs of a config's pipeline or plant.

An FMU is the generated pipeline (or plant) plus a hand-written FMI wrapper (``c/fmi2.c`` or
``c/fmi3.c`` on ``c/fmu_core.h``, the same for every config), compiled to a shared library that
needs nothing but libc and libm: an importer needs no Python, Pinocchio or CasADi.
``build_fmu(config, out, plant=False, fmi_version=2)`` writes ``<modelIdentifier>.fmu`` holding
``modelDescription.xml``, ``binaries/<platform>/<modelIdentifier>.so`` and ``sources/`` (all of its
C and the FMI headers, FMI 3 also ``buildDescription.xml``), so an importer elsewhere can build it:
``cc -shared -fPIC -fvisibility=hidden -DTAREK_EXPORT= sources/*.c -lm``. The variables are those
of the round-1 FMUs (names, units, descriptions); parameters start at the config's values;
DefaultExperiment is the config's run.
"""

from __future__ import annotations

import re
import sys
import tempfile
import uuid
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import numpy as np

from tarek.blocks.layout import (
    Layout,
    VariableKind,
    enum_defines,
    pipeline_input_layout,
    plant_input_layout,
    plant_state_layout,
)
from tarek.codegen.compiler import c_compiler, run_build
from tarek.codegen.emit import layout_header, pipeline_layouts
from tarek.codegen.sources import generate_sources, plant_header
from tarek.errors import BuildError, ConfigError
from tarek.fmu.units import DISPLAY_UNITS, QUANTITIES, base_units, fmi_unit, squared_per_second
from tarek.simulation.experiment import Experiment, load_experiment
from tarek.store.cache import content_hash

__all__ = ["build_fmu", "model_identifier", "platform_folder"]

_C = Path(__file__).parent / "c"


def model_identifier(name: str | Path, plant: bool) -> str:
    """FMI model identifier (also the slave class name): ``<config>_pipeline`` or ``<config>_plant``
    (``name``: the config file, or an experiment's name)."""
    name = re.sub(r"\W", "_", name.stem if isinstance(name, Path) else name)
    return f"{'_' if name[0].isdigit() else ''}{name}_{'plant' if plant else 'pipeline'}"


def platform_folder(fmi_version: int = 2) -> str:
    """The binaries/ folder of this platform in an FMI 2 or FMI 3 FMU."""
    if fmi_version == 3:
        import platform

        machine = platform.machine().lower().replace("amd64", "x86_64")
        return f"{machine}-{ {'win32': 'windows'}.get(sys.platform, sys.platform) }"
    return {"linux": "linux64", "darwin": "darwin64", "win32": "win64"}.get(sys.platform, sys.platform)


@dataclass
class _Real:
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
class _Model:
    """What an FMU wraps: its generated functions and C, variables, arrays and defines of
    ``model.h``, ``layout.h``, and each output's and derivative's dependencies (value references
    of the inputs and states it depends on, by its value reference)."""

    functions: list
    c_files: tuple[str, ...]  # the C of tarek/codegen/c it needs
    reals: list[_Real]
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
        _Real(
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


def _pipeline_model(experiment: Experiment):
    pipeline = experiment.pipeline
    n, ekf = pipeline.n, pipeline.estimator
    U, R, layout = pipeline_input_layout(n), pipeline.record_layout, pipeline.parameters
    q_ref0, v_ref0, a_ref0 = pipeline.trajectory(0.0)
    u0 = U.pack({"q_meas": q_ref0, "v_meas": 0.0, "q_ref": q_ref0, "v_ref": v_ref0, "a_ref": a_ref0})
    reals: list[_Real] = []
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
    arrays["TAU_BOUND"] = _torque_bound(experiment.plant_model.effort_limit)
    defines = {"TAREK_PIPELINE": 1, "TAREK_USES_V_MEAS": int(ekf is None), "TAREK_DT": repr(pipeline.dt)}
    defines["TAREK_TORQUE_BOUND_FACTOR"] = repr(TORQUE_BOUND_FACTOR)
    header = layout_header(n, [*pipeline_layouts(pipeline), U], [pipeline.control_function])
    defines["TAREK_MODEL_WORK_SIZE"] = "(TAREK_REFERENCE_SIZE + TAREK_N)"  # the reference input and tau
    defines["TAREK_CONTINUOUS_STATES"] = 0
    # no output depends directly on an input: they change at the samples, in doStep
    dependencies: dict[int, list[int]] = {vr: [] for vr, r in enumerate(reals) if r.causality == "output"}
    return _Model([pipeline.control_function], ("step.c",), reals, arrays, defines, header, dependencies)


#: a pipeline FMU's torque beyond this many times its joint's effort limit is an error, not an output
TORQUE_BOUND_FACTOR = 1000.0


def _torque_bound(effort_limit: np.ndarray) -> np.ndarray:
    """The largest |tau[i]| a pipeline FMU outputs (a larger one fails its doStep): a thousand
    times the joint's effort limit, far beyond any torque the arm could be given, so that only a
    tunable off by orders of magnitude (``G = 1e300``) reaches it; infinite (only a non-finite
    torque fails) for a joint whose URDF declares no limit."""
    effort = np.asarray(effort_limit, dtype=float)
    declared = np.isfinite(effort) & (effort > 0)
    return np.where(declared, TORQUE_BOUND_FACTOR * np.where(declared, effort, 0.0), np.inf)


def _plant_model(experiment: Experiment):
    plant, n = experiment.plant, experiment.plant_model.n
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
        _Real(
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
        "TAREK_PLANT_H": repr(plant.h),
        "TAREK_NSEG": len(starts),
        "TAREK_MODEL_WORK_SIZE": "TAREK_ADVANCE_SCRATCH_SIZE",
        "TAREK_CONTINUOUS_STATES": X.size,
    }
    step, ode = plant.step_function(), plant.derivative_function()
    header, dependencies = plant_header(plant, step, ode), _plant_dependencies(ode, reals)
    return _Model([step, ode], ("advance.c",), reals, arrays, defines, header, dependencies)


def _plant_dependencies(ode, reals: list[_Real]) -> dict[int, list[int]]:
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


def _c_double(x) -> str:
    """A double as a C literal (an infinity or NaN as math.h's INFINITY or NAN)."""
    x = float(x)
    if np.isnan(x):
        return "NAN"
    return repr(x) if np.isfinite(x) else ("INFINITY" if x > 0 else "-INFINITY")


def _model_header(reals, arrays, defines, guid) -> str:
    lines = [
        "/* Generated by tarek export-fmu: this FMU's sizes, defaults and value references. */",
        "#ifndef TAREK_MODEL_H",
        "#define TAREK_MODEL_H",
        f'#define TAREK_GUID "{guid}"',
    ]
    for name in ("U0", "P0", "X0", "Y0"):
        lines.append(f"#define TAREK_N{name[0]} {arrays[name].size}")
    lines += [f"#define {k} {v}" for k, v in defines.items()]
    lines += enum_defines(VariableKind, "TAREK_KIND")
    lines.append(f"#define TAREK_NVR {len(reals)}")
    for name, values in arrays.items():  # integer arrays (the segments' first steps) as long long
        if np.issubdtype(values.dtype, np.integer):
            ctype, body = "long long", ", ".join(str(int(x)) for x in values) or "0"
        else:
            ctype, body = "double", ", ".join(_c_double(x) for x in values) or "0.0"
        lines.append(f"static const {ctype} TAREK_{name}[] = {{{body}}};")
    lines.append("static const int TAREK_VR_KIND[] = {" + ", ".join(str(int(r.kind)) for r in reals) + "};")
    lines.append("static const int TAREK_VR_INDEX[] = {" + ", ".join(str(r.index) for r in reals) + "};")
    fixed = ", ".join("1" if r.variability == "fixed" else "0" for r in reals)
    lines.append("static const int TAREK_VR_FIXED[] = {" + fixed + "};  /* 1: set only before initialization ends */")
    minimum = ", ".join("-INFINITY" if r.minimum is None else repr(float(r.minimum)) for r in reals)
    lines.append("static const double TAREK_VR_MIN[] = {" + minimum + "};  /* the physical range */")
    positive = ", ".join("1" if r.positive else "0" for r in reals)
    lines.append("static const int TAREK_VR_POSITIVE[] = {" + positive + "};  /* 1: above TAREK_VR_MIN, not at it */")
    names = ", ".join(f'"{r.name}"' for r in reals)
    lines.append("static const char *const TAREK_VR_NAME[] = {" + names + "};")
    return "\n".join(lines) + "\n#endif\n"


def _header_elements(root, reals, duration, dt, version: int, extra_units=()) -> Element:
    """UnitDefinitions, TypeDefinitions (a type per physical quantity: angle, angular velocity
    and acceleration, torque), LogCategories and DefaultExperiment; returns the ModelVariables
    element."""
    units = SubElement(root, "UnitDefinitions")
    for name in sorted({r.unit for r in reals} | set(extra_units)):
        unit = SubElement(units, "Unit", name=name)
        SubElement(unit, "BaseUnit", base_units(name))
        if name in DISPLAY_UNITS:
            display, factor = DISPLAY_UNITS[name]
            SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))
    types = SubElement(root, "TypeDefinitions")
    for name in sorted({r.unit for r in reals if r.unit in QUANTITIES}, key=list(QUANTITIES).index):
        attrib = {"quantity": QUANTITIES[name], "unit": name}
        if name in DISPLAY_UNITS:
            attrib["displayUnit"] = DISPLAY_UNITS[name][0]
        if version == 2:
            SubElement(SubElement(types, "SimpleType", name=QUANTITIES[name]), "Real", attrib)
        else:
            SubElement(types, "Float64Type", name=QUANTITIES[name], **attrib)
    categories = SubElement(root, "LogCategories")
    SubElement(categories, "Category", name="logStatusError", description="an error, with what failed and why")
    SubElement(categories, "Category", name="logStatusDiscard", description="a call that did nothing (logging on)")
    SubElement(root, "DefaultExperiment", startTime="0", stopTime=repr(float(duration)), stepSize=repr(float(dt)))
    return SubElement(root, "ModelVariables")


def _variable_attributes(vr: int, r: _Real, pipeline: bool) -> dict:
    """A variable's attributes common to both versions (name, reference, causality, variability,
    initial)."""
    attrib: dict[str, str] = {"name": r.name, "valueReference": str(vr), "causality": r.causality}
    attrib["description"] = r.description
    if r.causality in ("output", "local"):
        attrib["variability"] = "discrete" if pipeline else "continuous"
    elif r.causality == "parameter":
        attrib["variability"] = r.variability or "tunable"
    if r.initial is not None:
        attrib["initial"] = r.initial
    return attrib


def _real_attributes(r: _Real) -> dict[str, str]:
    """A real's type attributes of both versions: its quantity's declared type, unit, display
    unit, minimum, start."""
    attrib = {"declaredType": QUANTITIES[r.unit]} if r.unit in QUANTITIES else {}
    attrib["unit"] = r.unit
    if r.unit in DISPLAY_UNITS:
        attrib["displayUnit"] = DISPLAY_UNITS[r.unit][0]
    if r.minimum is not None:  # FMI's min is inclusive: "positive" is said in the description
        attrib["min"] = repr(float(r.minimum))
    if r.start is not None:
        attrib["start"] = repr(r.start)
    return attrib


_USE_REFERENCE = (
    "true: take q_ref, v_ref, a_ref from the inputs; false: evaluate the config's trajectory at the FMU time"
)


def _model_description(identifier, guid, description, model: _Model, duration, dt, c_files: list[str]) -> bytes:
    """The FMI 2.0 modelDescription: co-simulation, and Model Exchange for a model with continuous
    states (the plant). Both list the C in sources/ for importers that build the binary
    themselves (fmpy's build_platform_binary)."""
    reals, pipeline = model.reals, model.pipeline
    root = Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=identifier,
        guid=guid,
        description=description,
        generationTool="tarek",
        variableNamingConvention="structured",
        numberOfEventIndicators="0",
    )
    common = {"modelIdentifier": identifier, "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
    common["canNotUseMemoryManagementFunctions"] = "true"
    interfaces = []
    if model.model_exchange:
        interfaces.append(SubElement(root, "ModelExchange", common, completedIntegratorStepNotNeeded="true"))
    interfaces.append(SubElement(root, "CoSimulation", common, canHandleVariableCommunicationStepSize="true"))
    for interface in interfaces:
        files = SubElement(interface, "SourceFiles")
        for name in c_files:
            SubElement(files, "File", name=name)
    variables = _header_elements(root, reals, duration, dt, 2)
    for vr, r in enumerate(reals):
        real = _real_attributes(r)
        if r.derivative is not None:
            real["derivative"] = str(r.derivative + 1)  # FMI 2: the state's 1-based index
        SubElement(SubElement(variables, "ScalarVariable", _variable_attributes(vr, r, pipeline)), "Real", real)
    if pipeline:
        boolean = SubElement(
            variables,
            "ScalarVariable",
            name="use_reference_inputs",
            valueReference="0",
            causality="parameter",
            variability="fixed",
            description=_USE_REFERENCE,
        )
        SubElement(boolean, "Boolean", start="false")
    # FMI 2 names variables by their 1-based index in ModelVariables (the reals come first)
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    derivatives = SubElement(structure, "Derivatives") if model.model_exchange else None
    initial = SubElement(structure, "InitialUnknowns")
    for vr in sorted(model.dependencies):
        r, dependencies = reals[vr], [str(k + 1) for k in model.dependencies[vr]]
        parent = outputs if r.causality == "output" else derivatives
        _structure_entry(parent, "Unknown", {"index": str(vr + 1)}, dependencies)
        if r.initial != "exact":  # the states start at their start values; the rest is calculated
            _structure_entry(initial, "Unknown", {"index": str(vr + 1)}, dependencies)
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def _structure_entry(parent, tag: str, attrib: dict[str, str], dependencies: list[str] | None) -> None:
    """A ModelStructure unknown and what it depends on (an empty list: on no input or state;
    None: no list, which says on every known); the plant's derivatives are nonlinear
    (``dependent``)."""
    if dependencies is not None:
        attrib = {**attrib, "dependencies": " ".join(dependencies)}
        if dependencies:
            attrib["dependenciesKind"] = " ".join("dependent" for _ in dependencies)
    SubElement(parent, tag, attrib)


def _model_description_3(identifier, token, description, model: _Model, duration, dt, internal_step) -> bytes:
    """The FMI 3.0 modelDescription: the same variables (Float64 scalars; use_reference_inputs a
    Boolean with the next value reference, FMI 3 references being unique across types), Model
    Exchange too for the plant."""
    reals, pipeline = model.reals, model.pipeline
    root = Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=identifier,
        instantiationToken=token,
        description=description,
        generationTool="tarek",
        variableNamingConvention="structured",
    )
    common = {"modelIdentifier": identifier, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true"}
    if model.model_exchange:
        SubElement(root, "ModelExchange", common, completedIntegratorStepNotNeeded="true")
    SubElement(
        root,
        "CoSimulation",
        common,
        canHandleVariableCommunicationStepSize="true",
        fixedInternalStepSize=repr(float(internal_step)),
    )
    variables = _header_elements(root, reals, duration, dt, 3, extra_units=("s",))
    SubElement(
        variables,
        "Float64",
        name="time",
        valueReference=str(len(reals) + int(pipeline)),
        causality="independent",
        variability="continuous",
        unit="s",
        description="simulation time",
    )
    for vr, r in enumerate(reals):
        attrib = {**_variable_attributes(vr, r, pipeline), **_real_attributes(r)}
        if r.derivative is not None:
            attrib["derivative"] = str(r.derivative)  # FMI 3: the state's value reference
        SubElement(variables, "Float64", attrib)
    if pipeline:
        SubElement(
            variables,
            "Boolean",
            name="use_reference_inputs",
            valueReference=str(len(reals)),
            causality="parameter",
            variability="fixed",
            start="false",
            description=_USE_REFERENCE,
        )
    # as in the FMI 2 description, except that the derivatives list no dependencies (which says:
    # on every known, a superset of the exact list FMI 2 gives): OMSimulator reads FMI 3
    # dependencies as 1-based indexes, and a derivative depends on tau[1], value reference 0
    structure = SubElement(root, "ModelStructure")
    outputs = [vr for vr in sorted(model.dependencies) if reals[vr].causality == "output"]
    derivatives = [vr for vr in sorted(model.dependencies) if reals[vr].causality != "output"]

    def entry(tag: str, vr: int) -> None:
        listed = [str(k) for k in model.dependencies[vr]] if vr in outputs else None
        _structure_entry(structure, tag, {"valueReference": str(vr)}, listed)

    for vr in outputs:
        entry("Output", vr)
    for vr in derivatives:
        entry("ContinuousStateDerivative", vr)
    for vr in outputs + derivatives:
        if reals[vr].initial != "exact":  # the states start at their start values; the rest is calculated
            entry("InitialUnknown", vr)
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def _build_description(identifier: str, sources: list[str]) -> bytes:
    """FMI 3.0 sources/buildDescription.xml: how to compile the C in sources/."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        SubElement(files, "SourceFile", name=name)
    SubElement(files, "PreprocessorDefinition", name="TAREK_EXPORT", value="")
    SubElement(files, "IncludeDirectory", name=".")
    SubElement(configuration, "Library", name="m")
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def _guid(identifier: str, experiment: Experiment, sources: dict[str, str], arrays: dict) -> str:
    """The FMU's GUID: from the config (stable across builds of one config), else from the code
    and the defaults it was built with."""
    if experiment.config is not None:
        content = experiment.config.model_dump_json()
    else:
        content = content_hash(
            [*(sources[k] for k in sorted(sources)), *(repr(arrays[k].tolist()) for k in sorted(arrays))]
        )
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"tarek:{identifier}:{content}"))


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def build_fmu(
    config: str | Path | Experiment,
    out=None,
    plant: bool = False,
    overrides: Sequence[str] = (),
    fmi_version: int = 2,
) -> Path:
    """Build the FMI 2.0 (or, with ``fmi_version=3``, FMI 3.0) FMU of ``config``'s pipeline (or
    plant); ``config`` a config file or name (with ``overrides``) or an :class:`Experiment`;
    ``out`` a folder (default ``fmu/``) or an ``.fmu`` path. Returns the FMU's path."""
    if fmi_version not in (2, 3):
        raise ConfigError(f"--fmi-version must be 2 or 3, got {fmi_version}")
    if isinstance(config, Experiment):
        if overrides:
            raise ConfigError("overrides apply to a config file, not to an experiment made from objects")
        experiment = config
    else:
        experiment = load_experiment(config, list(overrides))
    identifier = model_identifier(experiment.file if experiment.file is not None else experiment.name, plant)
    out = Path("fmu") if out is None else Path(out)
    target = out if out.suffix == ".fmu" else out / f"{identifier}.fmu"
    cc = c_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install gcc): a native FMU is compiled C")
    model = (_plant_model if plant else _pipeline_model)(experiment)
    sources = generate_sources(model.functions, model.c_files, model.header)
    guid = _guid(identifier, experiment, sources, model.arrays)
    sources["model.h"] = _model_header(model.reals, model.arrays, model.defines, guid)
    wrapper = f"fmi{fmi_version}.c"
    sources[wrapper] = (_C / wrapper).read_text()
    sources["fmu_core.h"] = (_C / "fmu_core.h").read_text()
    model_file = "model_plant.c" if plant else "model_pipeline.c"
    sources[model_file] = (_C / model_file).read_text()
    headers = _fmi_headers()
    names = ("Functions.h", "FunctionTypes.h", "TypesPlatform.h" if fmi_version == 2 else "PlatformTypes.h")
    for header in (f"fmi{fmi_version}{name}" for name in names):
        sources[header] = (headers / header).read_text()
    what = "plant (exact model, RK4, events; also Model Exchange)" if plant else "pipeline"
    source = experiment.file.name if experiment.file is not None else experiment.name
    args = (identifier, guid, f"tarek {what} FMU of {source}", model, experiment.duration, experiment.pipeline.dt)
    # the internal grid: the control period (pipeline), the RK4 step (plant)
    internal = experiment.plant.h if plant else experiment.pipeline.dt
    c_files = sorted(f for f in sources if f.endswith(".c"))
    xml = _model_description(*args, c_files) if fmi_version == 2 else _model_description_3(*args, internal)
    with tempfile.TemporaryDirectory(prefix="tarek_fmu_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text)
        if fmi_version == 3:
            (src / "buildDescription.xml").write_bytes(_build_description(identifier, c_files))
        binary = root / "binaries" / platform_folder(fmi_version) / f"{identifier}.so"
        binary.parent.mkdir(parents=True)
        cmd = [
            cc,
            "-O2",
            "-std=c99",
            "-fPIC",
            "-shared",
            "-fvisibility=hidden",
            "-fno-math-errno",
            "-DTAREK_EXPORT=",
            f"-I{src}",
            *(str(src / f) for f in c_files),
            "-o",
            str(binary),
            "-lm",
        ]
        run_build(cmd, "compiling the FMU")
        (root / "modelDescription.xml").write_bytes(xml)
        target.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as fmu:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    fmu.write(path, path.relative_to(root).as_posix())
    return target
