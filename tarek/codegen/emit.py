"""The generated layout header: the Python layouts and argument structs as C, from one description.

The hand-written C of ``c/`` (``driver.c``, ``advance.c``, ``step.c``) and of the FMU wrapper
reads every vector through the ``#define`` s of ``layout.h``, which this module writes from the
same :class:`~tarek.blocks.layout.Layout` objects the Python side slices by name, with the
:class:`~tarek.blocks.layout.RunStatus` codes. The driver's arguments are one struct
(:data:`RUN_ARGS`, with the plant's event segments :data:`PLANT_SEGMENTS`): its C typedef and
its ``ctypes.Structure`` are both made from the field lists below, so the two cannot drift.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum
from functools import cache

from tarek.blocks.layout import (
    Layout,
    Slot,
    loop_row_layout,
    noise_layout,
    plant_input_layout,
    plant_state_layout,
    reference_layout,
)
from tarek.blocks.status import DRIVER_STATUSES

__all__ = [
    "CStruct",
    "c_double",
    "enum_defines",
    "PLANT_SEGMENTS",
    "RUN_ARGS",
    "function_defines",
    "layout_header",
    "pipeline_layouts",
    "plant_layouts",
]

_CTYPES = {
    "int": ctypes.c_int,
    "long long": ctypes.c_longlong,
    "double": ctypes.c_double,
    "const double *": ctypes.c_void_p,
    "double *": ctypes.c_void_p,
    "const long long *": ctypes.c_void_p,
    "void *": ctypes.c_void_p,
}


@dataclass(frozen=True)
class CStruct:
    """A C struct written once: ``fields`` are (name, C type or another CStruct, comment)."""

    name: str
    fields: tuple[tuple[str, str | CStruct, str], ...]
    description: str

    def c_typedef(self) -> str:
        lines = [f"/* {self.description} */", "typedef struct {"]
        for name, ctype, comment in self.fields:
            spelled = ctype.name if isinstance(ctype, CStruct) else ctype
            gap = "" if spelled.endswith("*") else " "
            lines.append(f"  {spelled}{gap}{name};  /* {comment} */")
        lines.append(f"}} {self.name};")
        return "\n".join(lines)

    def ctypes_structure(self) -> type[ctypes.Structure]:
        """Its ``ctypes.Structure`` (one class per struct, so nested structs match)."""
        return _structure(self)


@cache
def _structure(struct: CStruct) -> type[ctypes.Structure]:
    fields = [
        (name, ctype.ctypes_structure() if isinstance(ctype, CStruct) else _CTYPES[ctype])
        for name, ctype, _ in struct.fields
    ]
    return type(struct.name, (ctypes.Structure,), {"_fields_": fields})


PLANT_SEGMENTS = CStruct(
    "tarek_plant_segments",
    (
        ("n_segments", "int", "event segments, in time order"),
        ("segment_start", "const long long *", "first plant step of each segment"),
        ("segment_pi", "const double *", "inertial parameters of each (rows of TAREK_NPI)"),
        ("segment_disturbance", "const double *", "disturbance torque of each (rows of TAREK_N)"),
        ("plant_p", "const double *", "the plant step's parameters (layout plant_parameters)"),
    ),
    "the plant's event segments and step parameters (advance.c)",
)

RUN_ARGS = CStruct(
    "tarek_run_args",
    (
        ("k0", "long long", "first control step"),
        ("steps", "int", "control steps to run"),
        ("substeps", "int", "plant steps per control step"),
        ("T", "double", "control period (s)"),
        ("max_error", "double", "divergence limit on |q - q_ref| (rad)"),
        ("p", "const double *", "the pipeline's runtime parameters (layout parameters)"),
        ("q", "double *", "in/out: joint positions (TAREK_N)"),
        ("v", "double *", "in/out: joint velocities (TAREK_N)"),
        ("x", "double *", "in/out: the pipeline's state (layout state)"),
        ("noise", "const double *", "a row of layout noise per step"),
        ("plant", PLANT_SEGMENTS, "the plant's segments"),
        ("rec_state", "double *", "out: a row of layout loop_row per step"),
        ("rec_control", "double *", "out: a row of layout record per step"),
        ("rows", "long long", "out: rows written"),
        ("status", "long long", "out: a TAREK_STATUS_* code"),
        ("joint", "long long", "out: 0-based joint of a divergence"),
    ),
    "tarek_run's arguments (driver.c)",
)


def pipeline_layouts(pipeline) -> list[Layout]:
    """The layouts of a pipeline's generated step: reference input, state, record, parameters."""
    return [reference_layout(pipeline.n), pipeline.state_layout, pipeline.record_layout, pipeline.parameters.layout]


def plant_layouts(plant, n_parameters: int, n_terms: int = 0) -> list[Layout]:
    """The layouts of a plant's generated step (``n_parameters``: inertial parameters, 10 a body;
    ``n_terms``: its parameter terms, ``Plant.step_functions``; none for a plant stepped by other
    code) and of a closed-loop row."""
    n = plant.n
    inertia = Layout("plant_inertia", [Slot("pi", n_parameters, "1", "inertial parameters, 10 per body")])
    extra = [Layout("plant_terms", [Slot("terms", n_terms, "1", "the step's parameter terms")])] if n_terms else []
    return [
        *extra,
        plant_state_layout(n),
        plant_input_layout(n),
        plant.parameter_layout,
        inertia,
        loop_row_layout(n),
        noise_layout(n),
    ]


def function_defines(function) -> list[str]:
    """``#define TAREK_<FUNCTION>_IN_<NAME> i`` and ``..._OUT_<NAME> i``: where a generated CasADi
    Function takes each named input and output."""
    prefix = f"TAREK_{function.name().upper()}"
    lines = [f"#define {prefix}_IN_{function.name_in(i).upper()} {i}" for i in range(function.n_in())]
    return lines + [f"#define {prefix}_OUT_{function.name_out(i).upper()} {i}" for i in range(function.n_out())]


def layout_header(n: int, layouts: list[Layout], functions=()) -> str:
    """``layout.h``: the joint count, every layout's offsets and sizes, where each generated
    function takes its inputs and outputs, the run status codes and the argument structs."""
    lines = [
        "/* Generated by tarek/codegen/emit.py from the Python layouts of tarek/blocks/layout.py: do not edit. */",
        "#ifndef TAREK_LAYOUT_H",
        "#define TAREK_LAYOUT_H",
        "",
        f"#define TAREK_N {n}",
    ]
    for layout in layouts:
        lines += ["", f"/* {layout!r} */", *layout.c_defines()]
    if any(layout.name == "plant_inertia" for layout in layouts):
        lines.append("#define TAREK_NPI TAREK_PLANT_INERTIA_SIZE")
    for function in functions:
        lines += ["", *function_defines(function)]
    lines += ["", *enum_defines(DRIVER_STATUSES, "TAREK_STATUS")]
    lines += ["", PLANT_SEGMENTS.c_typedef(), "", RUN_ARGS.c_typedef()]
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def c_double(x) -> str:
    """A double as a C literal (an infinity or NaN as math.h's INFINITY or NAN)."""
    x = float(x)
    if math.isnan(x):
        return "NAN"
    return repr(x) if math.isfinite(x) else ("INFINITY" if x > 0 else "-INFINITY")


def enum_defines(members: Iterable[IntEnum], prefix: str) -> list[str]:
    """``#define <PREFIX>_<MEMBER> value`` for every member (of an enum, or a list of them)."""
    return [f"#define {prefix}_{member.name} {int(member)}" for member in members]
