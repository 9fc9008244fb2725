"""The C sources of the pipeline, the plant and the closed loop: CasADi's generated code for the
blocks' functions with the hand-written files of ``c/`` and the layout header
(:func:`tarek.codegen.emit.layout_header`), as ``{file name: text}`` for the compiler
(:mod:`tarek.codegen.compiler`) or an FMU (:mod:`tarek.fmu.build`).

CasADi's code is generated without ``<math.h>`` and includes ``c/fast_trig.h`` instead, which
includes it and maps the code's ``sin``/``cos`` to its own (one reduction by pi/2 and polynomial
kernels, within 1 ulp of glibc's; glibc's beyond 16 rad).

One change to CasADi's text: its dense matrix product is rewritten in column order with
``restrict`` (:func:`_faster_dense_products`), which sums every entry's terms in the same order.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from tarek.codegen.emit import layout_header, pipeline_layouts, plant_layouts

__all__ = [
    "LOOP_FILES",
    "generate_sources",
    "loop_functions",
    "loop_header",
    "loop_sources",
    "pipeline_header",
    "plant_header",
]

_C = Path(__file__).parent / "c"
#: the hand-written C of the closed loop (``c/``)
LOOP_FILES = ("step.c", "advance.c", "driver.c")


def pipeline_header(pipeline) -> str:
    """``layout.h`` of a pipeline's generated step alone."""
    return layout_header(pipeline.n, pipeline_layouts(pipeline), [pipeline.control_function])


def plant_header(plant, terms: ca.Function, step: ca.Function, *functions: ca.Function) -> str:
    """``layout.h`` of a plant's generated step ``step`` and its parameter ``terms``
    (``Plant.step_functions``), and other ``functions`` of the plant's arguments, e.g. its
    derivatives for the Model Exchange FMU."""
    layouts = plant_layouts(plant, step.size1_in(3), terms.size1_out(0))
    return layout_header(plant.n, layouts, [terms, step, *functions])


def loop_functions(pipeline, plant) -> list[ca.Function]:
    # control first: loop_header reads the plant's terms and step after it
    return [pipeline.control_function, *plant.step_functions()]


def loop_header(pipeline, plant, functions: list[ca.Function]) -> str:
    layouts = pipeline_layouts(pipeline) + plant_layouts(plant, functions[2].size1_in(3), functions[1].size1_out(0))
    return layout_header(pipeline.n, layouts, functions)


def loop_sources(pipeline, plant, engine=None) -> dict[str, str]:
    """The C of the closed loop of ``pipeline`` and ``plant`` (what :class:`ClosedLoop` compiles).

    ``engine``: a plant stepped by other code than a generated step (a MuJoCo plant's, in
    :mod:`tarek.simulation.mujoco_plant`): its ``c_file`` of ``c/`` takes the place of
    ``advance.c``, its ``header()`` joins ``layout.h`` and ``n_parameters`` sizes a segment's row."""
    if engine is None:
        functions = loop_functions(pipeline, plant)
        return generate_sources(functions, LOOP_FILES, loop_header(pipeline, plant, functions))
    functions = [pipeline.control_function]
    layouts = pipeline_layouts(pipeline) + plant_layouts(plant, engine.n_parameters)
    head, tail = layout_header(pipeline.n, layouts, functions).rsplit("#endif", 1)
    header = head + engine.header() + "\n\n#endif" + tail
    return generate_sources(functions, ("step.c", engine.c_file, "driver.c"), header)


def generate_sources(functions: list[ca.Function], c_files: tuple[str, ...], header: str) -> dict[str, str]:
    """The C of ``functions`` (``generated.c``, ``generated.h``) with ``fast_trig.h``, ``workspace.h``, ``loop.h``,
    the layout header ``header`` (``layout.h``, :func:`tarek.codegen.emit.layout_header`) and
    ``c_files`` of ``c/``."""
    options = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int", "include_math": False}
    gen = ca.CodeGenerator("generated.c", options)  # type: ignore[arg-type]
    gen.add_include("fast_trig.h", True)  # <math.h> and the sin/cos of the generated code
    for f in functions:
        gen.add(f)
    sources = {
        "generated.c": _faster_dense_products(gen.dump()),
        "generated.h": _header(gen),
        "fast_trig.h": (_C / "fast_trig.h").read_text(),
        "workspace.h": (_C / "workspace.h").read_text(),
        "loop.h": (_C / "loop.h").read_text(),
        "layout.h": header,
    }
    sources.update({file: (_C / file).read_text() for file in c_files})
    return sources


_DENSE_PRODUCT = """void casadi_mtimes_dense(const casadi_real* x, casadi_int nrow_x, casadi_int ncol_x,
    const casadi_real* y, casadi_int ncol_y, casadi_real* z, casadi_int tr) {
  casadi_int i, j, k;
  if (tr) {"""
_DENSE_PRODUCT_FAST = """void casadi_mtimes_dense(const casadi_real* restrict x, casadi_int nrow_x, casadi_int ncol_x,
    const casadi_real* restrict y, casadi_int ncol_y, casadi_real* restrict z, casadi_int tr) {
  casadi_int i, j, k;
  if (!tr) { /* tarek: column order (i, k, j), the same sum order for every entry of z */
    for (i=0; i<ncol_y; ++i) {
      for (k=0; k<ncol_x; ++k) {
        casadi_real yk = y[k + i*ncol_x];
        for (j=0; j<nrow_x; ++j) z[j + i*nrow_x] += x[j + k*nrow_x] * yk;
      }
    }
    return;
  }
  if (tr) {"""


def _faster_dense_products(code: str) -> str:
    """CasADi's dense product runs its inner loop along a row of x with z re-stored at every
    step (z may alias x and y for the compiler); for the Panda filters' 57 x 57 products that
    loop was 80 % of a step. The same products in column order with ``restrict``: every entry
    of z sums the same terms in the same order, so results are unchanged."""
    if _DENSE_PRODUCT not in code:
        return code
    return code.replace(_DENSE_PRODUCT, _DENSE_PRODUCT_FAST)


def _header(gen: ca.CodeGenerator) -> str:
    """The generated header (CasADi writes it next to the C file only through generate())."""
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + "/")
        return Path(tmp, "generated.h").read_text()
