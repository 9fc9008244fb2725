"""The declared layouts and the C they generate: the header the loop compiles with states the
same offsets as the Python layouts, the driver's argument struct has the same memory layout in
C and in ctypes, and CasADi's dense product is still rewritten (codegen/loop.py)."""

import ctypes
import re
import subprocess

import casadi as ca
import numpy as np
import pytest

from tarek.blocks.layout import Layout, Slot, loop_row_layout, noise_layout, reference_layout
from tarek.blocks.status import DRIVER_STATUSES
from tarek.codegen.compiler import c_compiler
from tarek.codegen.emit import PLANT_SEGMENTS, RUN_ARGS, layout_header
from tarek.codegen.sources import _DENSE_PRODUCT, _DENSE_PRODUCT_FAST, _faster_dense_products, loop_sources
from tarek.config.build import load_experiment
from tarek.errors import ModelError


def test_a_layout_slices_packs_and_splits_by_name():
    layout = Layout("demo", [Slot("a", 2, "rad"), Slot("b", 1), Slot("c", 3, "N.m")])
    assert layout.size == 6 and layout.slice("c") == slice(3, 6) and layout.offset("b") == 2
    vector = layout.pack({"a": [1.0, 2.0], "b": 3.0, "c": 0.5})
    assert vector.tolist() == [1.0, 2.0, 3.0, 0.5, 0.5, 0.5]
    parts = layout.split(vector)
    assert parts["a"].tolist() == [1.0, 2.0] and parts["c"].tolist() == [0.5] * 3
    rows = layout.split(np.tile(vector, (4, 1)))
    assert rows["b"].shape == (4, 1)
    with pytest.raises(KeyError, match="slots: a, b, c"):
        layout.slice("d")
    with pytest.raises(ModelError, match="twice"):
        Layout("bad", [Slot("a", 1), Slot("a", 2)])
    with pytest.raises(ModelError, match="missing"):
        layout.pack({"a": [1.0, 2.0]})


def _defines(header: str) -> dict[str, int]:
    return {name: int(value) for name, value in re.findall(r"#define (TAREK_\w+) (-?\d+)\s*$", header, re.M)}


@pytest.mark.parametrize("config", ["ch9_tarek", "ch7_smc_payload", "ch7_pid_test1"])
def test_the_generated_layout_header_matches_the_python_layouts(config):
    experiment = load_experiment(config, ["duration=0.01"])
    pipeline, plant = experiment.pipeline, experiment.plant
    header = loop_sources(pipeline, plant)["layout.h"]
    defines = _defines(header)
    n = pipeline.n
    layouts = [
        reference_layout(n),
        pipeline.state_layout,
        pipeline.record_layout,
        pipeline.parameters.layout,
        plant.state_layout,
        plant.parameter_layout,
        loop_row_layout(n),
        noise_layout(n),
    ]
    assert defines["TAREK_N"] == n
    for layout in layouts:
        prefix = f"TAREK_{layout.name.upper()}"
        assert defines[f"{prefix}_SIZE"] == layout.size
        for slot in layout:
            assert defines[f"{prefix}_{slot.name.upper()}"] == layout.offset(slot.name), (layout.name, slot.name)
            assert defines[f"{prefix}_{slot.name.upper()}_SIZE"] == slot.size
    for status in DRIVER_STATUSES:  # the codes the C driver returns (an interrupted run is Python's)
        assert defines[f"TAREK_STATUS_{status.name}"] == status
    assert "TAREK_STATUS_INTERRUPTED" not in defines
    control = pipeline.control_function
    for i in range(control.n_in()):
        assert defines[f"TAREK_CONTROL_IN_{control.name_in(i).upper()}"] == i
    for i in range(control.n_out()):
        assert defines[f"TAREK_CONTROL_OUT_{control.name_out(i).upper()}"] == i


@pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")
def test_the_argument_structs_have_the_same_memory_layout_in_c_and_ctypes(tmp_path):
    """offsetof and sizeof of every field, printed by a C program compiled with the generated
    header, against the ctypes Structures the Python side passes."""
    (tmp_path / "layout.h").write_text(layout_header(2, [reference_layout(2)]))
    lines = ["#include <stddef.h>", "#include <stdio.h>", '#include "layout.h"', "int main(void) {"]
    for struct in (PLANT_SEGMENTS, RUN_ARGS):
        lines.append(f'  printf("{struct.name} size %zu\\n", sizeof({struct.name}));')
        for name, _, _ in struct.fields:
            lines.append(f'  printf("{struct.name} {name} %zu\\n", offsetof({struct.name}, {name}));')
    lines += ["  return 0;", "}"]
    (tmp_path / "probe.c").write_text("\n".join(lines) + "\n")
    subprocess.run([c_compiler(), "-std=c99", "-o", str(tmp_path / "probe"), str(tmp_path / "probe.c")], check=True)
    printed = subprocess.run([str(tmp_path / "probe")], check=True, capture_output=True, text=True).stdout.split("\n")
    measured = {tuple(line.split()[:2]): int(line.split()[2]) for line in printed if line}
    for struct in (PLANT_SEGMENTS, RUN_ARGS):
        structure = struct.ctypes_structure()
        assert measured[(struct.name, "size")] == ctypes.sizeof(structure)
        for name, _, _ in struct.fields:
            assert measured[(struct.name, name)] == getattr(structure, name).offset, (struct.name, name)


def test_casadis_dense_product_is_still_rewritten():
    """The column-order rewrite of casadi_mtimes_dense (what made the Panda filters fast) matches
    the code this CasADi generates: if an upgrade changes CasADi's text, this fails instead of the
    rewrite silently stopping."""
    X, Y, Z = (ca.MX.sym(name, 5, 5) for name in "XYZ")
    gen = ca.CodeGenerator("g.c", {"casadi_real": "double", "casadi_int": "long long int"})
    gen.add(ca.Function("f", [X, Y, Z], [Z + ca.mtimes(X, Y)]))
    code = gen.dump()
    assert _DENSE_PRODUCT in code, "CasADi's casadi_mtimes_dense changed: update _DENSE_PRODUCT in codegen/loop.py"
    rewritten = _faster_dense_products(code)
    assert _DENSE_PRODUCT_FAST in rewritten and _DENSE_PRODUCT not in rewritten
