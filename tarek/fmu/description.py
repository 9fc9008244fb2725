"""``modelDescription.xml`` of an FMU, FMI 2.0 and FMI 3.0, written from one variable table
(:mod:`tarek.fmu.variables`), and FMI 3's ``buildDescription.xml``.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement, indent, tostring

from tarek.fmu.units import DISPLAY_UNITS, QUANTITIES, base_units
from tarek.fmu.variables import Model, Real

__all__ = ["model_description", "model_description_3", "build_description"]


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


def _variable_attributes(vr: int, r: Real, pipeline: bool) -> dict:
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


def _real_attributes(r: Real) -> dict[str, str]:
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


def model_description(identifier, guid, description, model: Model, duration, dt, c_files: list[str]) -> bytes:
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


def model_description_3(identifier, token, description, model: Model, duration, dt, internal_step) -> bytes:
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


def build_description(identifier: str, sources: list[str]) -> bytes:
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
