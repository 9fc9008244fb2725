"""Several runs of one structure in one C call, vectorized across runs.

A sweep runs thousands of runs of the same generated code that differ only in their numbers
(the plant's masses, the gains, the noise). :class:`LaneLoop` runs up to :data:`LANES` of them
at once: every number of a run is one lane of a vector (``c/lanes.h``: GCC's and Clang's vector
extension, one AVX-512 register for 8 doubles), and each operation of the loop's generated
functions applies to all lanes. The lane functions are written from the same CasADi functions
as the scalar loop (:func:`lane_source`: one C statement per instruction of the function's SX
algorithm), and ``c/driver_lanes.c`` is ``c/driver.c``'s step order on every lane, so each run
gets the bits ``tarek run`` gives it (tests/test_lanes.py).

What cannot be written in lanes is refused with :class:`LanesUnsupported`, and the caller runs
those runs one by one: an MX function (a pipeline whose filter's products are dense matrix
calls: expanded to SX, its sums would run in another order than the scalar code's), an SX
operation outside :data:`_OPERATIONS`, or a call to more than one function.
A call (the SMFC's rule table, an interpolant) is made lane by lane through a scalar wrapper.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from tarek.blocks.status import RunStatus
from tarek.codegen.emit import RUN_ARGS, c_double
from tarek.errors import TarekError

__all__ = ["LANES", "LANE_FILES", "LaneLoop", "LaneRun", "LanesUnsupported", "lane_source", "lane_sources"]

#: runs per call (TAREK_LANES of c/lanes.h)
LANES = 8
#: the hand-written files of ``c/`` a lane loop is compiled with
LANE_FILES = ("advance.c", "driver_lanes.c", "lanes.h")


class LanesUnsupported(TarekError):
    """The functions cannot be run in lanes (the runs are then run one by one)."""


#: CasADi's SX operations and their lane form: ``{0}``, ``{1}`` are the operands' variables.
#: Each gives every lane what CasADi's scalar C gives it (casadi_sq: x*x, casadi_sign, ...).
_OPERATIONS = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "{0}+{1}",
    ca.OP_SUB: "{0}-{1}",
    ca.OP_MUL: "{0}*{1}",
    ca.OP_DIV: "{0}/{1}",
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0}*{0}",
    ca.OP_TWICE: "2.*{0}",
    ca.OP_INV: "1./{0}",
    ca.OP_FABS: "tarek_lane_fabs({0})",
    ca.OP_SIGN: "tarek_lane_sign({0})",
    ca.OP_SIN: "tarek_lane_trig({0}, 0)",
    ca.OP_COS: "tarek_lane_trig({0}, 1)",
    ca.OP_LT: "tarek_lane_bool({0}<{1})",
    ca.OP_LE: "tarek_lane_bool({0}<={1})",
    ca.OP_EQ: "tarek_lane_bool({0}=={1})",
    ca.OP_NE: "tarek_lane_bool({0}!={1})",
    ca.OP_NOT: "tarek_lane_bool({0}==0.)",
    ca.OP_AND: "tarek_lane_bool(({0}!=0.)&({1}!=0.))",
    ca.OP_OR: "tarek_lane_bool(({0}!=0.)|({1}!=0.))",
    ca.OP_IF_ELSE_ZERO: "tarek_lane_if_else_zero({0}, {1})",
    # C's math functions lane by lane. Not fmin and fmax: CasADi's call C99's, whose result for
    # (0, -0) is either zero; the compiled lanes gave the other sign than the scalar code
    **{
        op: f"tarek_lane_{name}({{0}})"
        for op, name in (
            (ca.OP_SQRT, "sqrt"),
            (ca.OP_EXP, "exp"),
            (ca.OP_LOG, "log"),
            (ca.OP_TAN, "tan"),
            (ca.OP_ASIN, "asin"),
            (ca.OP_ACOS, "acos"),
            (ca.OP_ATAN, "atan"),
            (ca.OP_SINH, "sinh"),
            (ca.OP_COSH, "cosh"),
            (ca.OP_TANH, "tanh"),
            (ca.OP_FLOOR, "floor"),
            (ca.OP_CEIL, "ceil"),
        )
    },
    **{
        op: f"tarek_lane_{name}({{0}}, {{1}})"
        for op, name in (
            (ca.OP_POW, "pow"),
            (ca.OP_CONSTPOW, "pow"),
            (ca.OP_ATAN2, "atan2"),
            (ca.OP_FMOD, "fmod"),
            (ca.OP_COPYSIGN, "copysign"),
        )
    },
}
_NAMES = {getattr(ca, name): name for name in dir(ca) if name.startswith("OP_")}


@dataclass(frozen=True)
class LaneCode:
    """The C of a function's lane version ``name``, and the scalar functions it calls lane by lane
    (to be generated with the loop's functions, by these names)."""

    name: str
    text: str
    calls: tuple[ca.Function, ...]


def lane_source(function: ca.Function, name: str) -> LaneCode:
    """``int name(const tarek_lane **arg, tarek_lane **res, tarek_workspace *ws)``: ``function``
    on every lane (arg[i][j]: entry j of input i, dense as ``function``'s inputs; likewise res).
    Returns 1 when a call fails. Raises :class:`LanesUnsupported` (see the module docstring)."""
    if not function.is_a("SXFunction"):  # expanded, its sums would run in another order than its MX code's
        raise LanesUnsupported(f"{function.name()} is an MX function")
    _dense(function)
    called = function.get_function()
    if len(called) > 1:
        raise LanesUnsupported(f"{function.name()} calls {len(called)} functions")
    calls: list[ca.Function] = []
    body: list[str] = []
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        ins, outs = function.instruction_input(k), function.instruction_output(k)
        if op == ca.OP_INPUT:
            body.append(f"  a{outs[0]}=arg[{ins[0]}][{ins[1]}];")
        elif op == ca.OP_OUTPUT:
            body.append(f"  res[{outs[0]}][{outs[1]}]=a{ins[0]};")
        elif op == ca.OP_CONST:
            body.append(f"  a{outs[0]}=tarek_lane_of({c_double(function.instruction_constant(k))});")
        elif op == ca.OP_CALL:
            if not calls:
                calls.append(_scalar_wrapper(function.get_function(called[0]), f"{name}_call"))
            body.append(_call(calls[0], ins, outs))
        elif op in _OPERATIONS:
            body.append(f"  a{outs[0]}={_OPERATIONS[op].format(*(f'a{i}' for i in ins))};")
        else:
            raise LanesUnsupported(f"{function.name()}: no lane form of {_NAMES.get(op, op)}")
    variables = function.sz_w()
    head = [
        f"/* {function.name()} on TAREK_LANES runs (tarek/codegen/lanes.py) */",
        f"int {name}(const tarek_lane **arg, tarek_lane **res, tarek_workspace *ws) {{",
    ]
    if variables:
        head.append("  tarek_lane " + ", ".join(f"a{i}" for i in range(variables)) + ";")
    if not calls:
        head.append("  (void)ws;")
    return LaneCode(name, "\n".join([*head, *body, "  return 0;", "}", ""]), tuple(calls))


def _scalar_wrapper(called: ca.Function, name: str) -> ca.Function:
    """``called`` under a name of this lane function's own (generated with the loop's functions)."""
    _dense(called)
    inputs = [ca.MX.sym(f"i{i}", called.sparsity_in(i)) for i in range(called.n_in())]
    return ca.Function(name, inputs, called.call(inputs))


def _dense(function: ca.Function) -> None:
    """Refuses a function with a sparse input or output (the lanes take every entry)."""
    for kind, count, sparsity in (
        ("input", function.n_in(), function.sparsity_in),
        ("output", function.n_out(), function.sparsity_out),
    ):
        for i in range(count):
            if not sparsity(i).is_dense():
                raise LanesUnsupported(f"{function.name()}: {kind} {i} is sparse")


def _call(wrapper: ca.Function, ins, outs) -> str:
    """The call lane by lane: inputs gathered into scalars, the wrapper called, outputs scattered."""
    n_in, n_out = wrapper.nnz_in(), wrapper.nnz_out()
    if len(ins) != n_in or len(outs) != n_out:
        raise LanesUnsupported(f"a call of {wrapper.name()} with {len(ins)} inputs and {len(outs)} outputs")
    lines = ["  for (int l = 0; l < TAREK_LANES; ++l) {", f"    double in[{n_in}], out[{n_out}];"]
    lines += [f"    in[{j}]=a{i}[l];" for j, i in enumerate(ins)]
    offsets = np.cumsum([0] + [wrapper.nnz_in(i) for i in range(wrapper.n_in())])
    lines += [f"    ws->arg[{i}]=in+{offsets[i]};" for i in range(wrapper.n_in())]
    offsets = np.cumsum([0] + [wrapper.nnz_out(i) for i in range(wrapper.n_out())])
    lines += [f"    ws->res[{i}]=out+{offsets[i]};" for i in range(wrapper.n_out())]
    lines.append(f"    if ({wrapper.name()}(ws->arg, ws->res, ws->iw, ws->w, 0)) return 1;")
    lines += [f"    a{i}[l]=out[{j}];" for j, i in enumerate(outs) if i >= 0]
    lines.append("  }")
    return "\n".join(lines)


def lane_sources(pipeline, plant) -> dict[str, str]:
    """The C of :class:`LaneLoop` for ``pipeline`` and ``plant`` (a generated plant step): the
    loop's functions and the scalar wrappers of their calls (``generated.c``), their lane versions
    (``lanes.c``), ``c/lanes.h`` and ``c/driver_lanes.c``. Raises :class:`LanesUnsupported`."""
    from tarek.codegen.sources import generate_sources, loop_functions, loop_header

    functions = loop_functions(pipeline, plant)
    control, _, step = functions
    codes = [lane_source(control, "control_lanes"), lane_source(step, "plant_lanes")]
    calls = [call for code in codes for call in code.calls]
    header = loop_header(pipeline, plant, functions)
    sources = generate_sources([*functions, *calls], LANE_FILES, header)
    work = "".join(f"{call.name()}_work, " for call in calls)
    sources["lanes.c"] = "\n".join(
        [
            "/* Generated by tarek/codegen/lanes.py: the loop's functions on TAREK_LANES runs at once. */",
            '#include "lanes.h"',
            '#include "loop.h"',
            "",
            *(code.text for code in codes),
            "/* the work size functions of the scalar functions the lane functions call (tarek_allocate) */",
            f"const int tarek_lane_call_count = {len(calls)};",
            f"const tarek_work_fn tarek_lane_call_work[{len(calls) + 1}] = {{{work}0}};",
            "",
        ]
    )
    return sources


@dataclass
class LaneRun:
    """One run of a :meth:`LaneLoop.run` call: its plant (the segments and step parameters are
    its own), its pipeline context (state and parameters), initial state, noise rows (steps,
    noise layout) and divergence limit."""

    plant: Any
    context: Any
    q0: np.ndarray
    v0: np.ndarray
    noise: np.ndarray
    max_error: float


class LaneLoop:
    """The closed loop of one structure (``pipeline``'s generated code, ``plant``'s dynamics and
    limits) on up to :data:`LANES` runs per C call; raises :class:`LanesUnsupported` for code
    it cannot run so (a MuJoCo plant, functions the lanes cannot write). ``build_time_s`` as
    :class:`~tarek.codegen.loop.ClosedLoop`'s."""

    def __init__(self, pipeline, plant):
        from tarek.codegen.compiler import shared_library
        from tarek.codegen.dynamics import Dynamics
        from tarek.codegen.loop import load_library
        from tarek.store.build_context import current

        if not hasattr(plant, "step_functions"):
            raise LanesUnsupported("only a generated plant step runs in lanes")
        self.pipeline, self.plant = pipeline, plant
        loops = current().loops
        # the scalar loop's key with its dynamics marked: the lane library of the same structure
        key = (pipeline.code_key, "lanes " + Dynamics.of(plant.robot).key, plant.structure)
        self.build_time_s = 0.0
        if key in loops:
            self._lib = loops[key]
            return
        start = time.perf_counter()
        path, compiled = shared_library(lane_sources(pipeline, plant), "lanes")
        self._lib = load_library(path, LANE_FILES[:2])
        self.build_time_s = time.perf_counter() - start if compiled else 0.0
        loops[key] = self._lib

    def run(self, steps: int, runs: list[LaneRun]) -> tuple[list[tuple], float]:
        """Run ``steps`` control steps of each of ``runs`` (at most :data:`LANES`); returns, per run,
        ``(rows, state_rows, control_rows, status, joint)`` as :meth:`ClosedLoop.run
        <tarek.codegen.loop.ClosedLoop.run>` does, and the wall seconds of the call."""
        from tarek.blocks.layout import loop_row_layout
        from tarek.codegen.loop import run_arguments

        if not 1 <= len(runs) <= LANES:
            raise ValueError(f"1 to {LANES} runs per call, got {len(runs)}")
        Args = RUN_ARGS.ctypes_structure()
        args = (Args * len(runs))()
        keep: list = []
        rows = []
        row_size, record_size = loop_row_layout(self.pipeline.n).size, self.pipeline.record_layout.size
        for a, run in zip(args, runs, strict=True):
            keep += run_arguments(a, self.pipeline, run.plant, run.context, run.q0, run.v0, run.max_error)
            noise = np.ascontiguousarray(run.noise, dtype=float)
            state_rows, control_rows = np.empty((steps, row_size)), np.empty((steps, record_size))
            a.steps, a.noise = steps, noise.ctypes.data
            a.rec_state, a.rec_control = state_rows.ctypes.data, control_rows.ctypes.data
            keep.append(noise)
            rows.append((state_rows, control_rows))
        start = time.perf_counter()
        failed = self._lib.tarek_run_lanes(args, len(runs))
        wall = time.perf_counter() - start
        if failed:
            from tarek.errors import BuildError

            raise BuildError("the compiled loop failed to evaluate a generated function")
        del keep
        out = []
        for a, (state_rows, control_rows) in zip(args, rows, strict=True):
            done = int(a.rows)
            out.append((done, state_rows[:done], control_rows[:done], RunStatus(a.status), int(a.joint)))
        return out, wall
