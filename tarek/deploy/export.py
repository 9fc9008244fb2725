"""``tarek export-controller``: a config's pipeline as a self-contained real-time C library.

The folder holds ``include/<name>.h`` (sizes, status bits, the structs: :mod:`tarek.deploy.header`),
``src/`` (CasADi's generated step of the pipeline, the layout header, ``block.c``), a
``manifest.json`` (versions, hashes, every variable with its struct offset, unit and range, the
tunables, the block's size, the files' SHA-256, the flags it was compiled and checked with, the
stack use per call from ``-fstack-usage``; ``tarek bench-controller`` adds the timing),
``CMakeLists.txt``, ``Makefile`` and ``README.md``. The same generated step as the FMU and the
compiled loop (:attr:`Pipeline.control_function`), called through caller-owned memory.
"""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from tarek.codegen.compiler import FLAGS, c_compiler, run_build
from tarek.codegen.emit import layout_header, pipeline_layouts
from tarek.codegen.sources import generate_sources
from tarek.config.build import experiment_of
from tarek.deploy.header import STATUS_BITS, Block, block_config, block_of, public_header
from tarek.errors import BuildError, ConfigError
from tarek.simulation.experiment import Experiment

__all__ = ["export_controller", "block_name", "CHECK_FLAGS", "BUILD_FLAGS"]

_C = Path(__file__).parent / "c"
#: what the library is compiled with (the compiled loop's flags, for a static library)
BUILD_FLAGS = tuple(f for f in FLAGS if f not in ("-fPIC", "-shared", "-fvisibility=hidden"))
#: the warnings it is clean of (tests/test_export_controller.py checks it with gcc and clang)
CHECK_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


def block_name(experiment: Experiment) -> str:
    """The C prefix of a config's block: its name as an identifier."""
    name = re.sub(r"\W", "_", experiment.file.stem if experiment.file is not None else experiment.name).lower()
    return f"_{name}" if name[0].isdigit() else name


def _renamed(function: ca.Function, name: str) -> ca.Function:
    """``function`` under another name (a call of it: the same generated body), so that two
    exported controllers link into one program."""
    args = [ca.MX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    return ca.Function(name, args, function.call(args), function.name_in(), function.name_out())


def _sources(experiment: Experiment, name: str) -> tuple[dict[str, str], str, Block]:
    pipeline = experiment.pipeline
    try:
        control = pipeline.control_function
    except (NotImplementedError, TypeError) as error:  # a block without a CasADi law (Python-only)
        raise ConfigError(
            f"{experiment.name}: its pipeline cannot be exported as C ({type(pipeline.controller).__name__}"
            f"{'' if pipeline.estimator is None else ' + ' + type(pipeline.estimator).__name__}: {error}); "
            "export-controller needs every block's law as CasADi expressions"
        ) from error
    function = _renamed(control, f"{name}_control")
    header = layout_header(pipeline.n, pipeline_layouts(pipeline), [control])
    generated = generate_sources([function], (), header)
    # CasADi leaves its functions' memory argument unused: said so, for -Wextra -Werror
    generated["generated.c"] = re.sub(r"(\bint mem\) \{)", r"\1 (void)mem;", generated["generated.c"])
    for file in ("generated.c", "generated.h"):  # CasADi's helpers under the block's prefix, as its functions
        generated[file] = re.sub(r"\bgenerated_", f"{name}_", generated[file])
    block = block_of(experiment, name, function)
    sources = {
        f"include/{name}.h": public_header(block),
        "src/generated.c": generated["generated.c"],
        "src/generated.h": generated["generated.h"],
        "src/fast_trig.h": generated["fast_trig.h"],
        "src/layout.h": generated["layout.h"],
        "src/block_config.h": block_config(block, function.name()),
        "src/block.c": (_C / "block.c").read_text(),
    }
    return sources, function.name(), block


def _sha256(text: str | bytes) -> str:
    return hashlib.sha256(text.encode() if isinstance(text, str) else text).hexdigest()


def _model_sha256(experiment: Experiment) -> str | None:
    """The SHA-256 of the URDF the controller's model is read from (its bytes; not the meshes,
    which carry no dynamics): the config's ``robot``, a file or an example-robot-data name,
    found as :func:`~tarek.dynamics.urdf.load_urdf` finds it. ``None`` for an experiment
    built without a config."""
    if experiment.config is None:
        return None
    from tarek.dynamics.urdf import example_robot_urdf, resolve_urdf

    robot = experiment.config.robot
    path = resolve_urdf(robot, None if experiment.file is None else experiment.file.parent)
    return _sha256((path or example_robot_urdf(robot)).read_bytes())


def _struct_offsets(out: Path, name: str, block: Block, cc: str) -> dict:
    """offsetof of every field and sizeof of each struct, from the compiler (not computed here)."""
    structs = {
        "inputs": [*(s.name for s in block.inputs if s.size), "use_reference"],
        "outputs": [s.name for s in block.outputs if s.size],
        "tunables": [t.name for t in block.tunables],
        "block": ["k", "x", "p", "record", "tau_last", "w"],
    }
    lines = ["#include <stddef.h>", "#include <stdio.h>", f'#include "{name}.h"', "int main(void) {"]
    for struct, fields in structs.items():
        lines.append(f'  printf("{struct} sizeof %zu\\n", sizeof({name}_{struct}));')
        lines += [f'  printf("{struct} {f} %zu\\n", offsetof({name}_{struct}, {f}));' for f in fields]
    lines += ["  return 0;", "}"]
    with tempfile.TemporaryDirectory(prefix="tarek_offsets_") as tmp:
        (Path(tmp) / "offsets.c").write_text("\n".join(lines) + "\n")
        run_build([cc, "-std=c99", f"-I{out / 'include'}", f"{tmp}/offsets.c", "-o", f"{tmp}/offsets"], "offsets")
        text = subprocess.run([f"{tmp}/offsets"], capture_output=True, text=True, check=True).stdout
    table: dict = {}
    for line in text.splitlines():
        struct, field, value = line.split()
        table.setdefault(struct, {})[field] = int(value)
    return table


def _stack_use(out: Path, cc: str) -> dict[str, int]:
    """Bytes of stack per function, from ``-fstack-usage`` (gcc) compiling src/ with the build flags."""
    with tempfile.TemporaryDirectory(prefix="tarek_stack_") as tmp:
        use: dict[str, int] = {}
        for source in ("block.c", "generated.c"):
            obj = Path(tmp) / source.replace(".c", ".o")
            cmd = [cc, *BUILD_FLAGS, "-fstack-usage", "-c", str(out / "src" / source), f"-I{out / 'include'}"]
            run_build([*cmd, f"-I{out / 'src'}", "-o", str(obj)], "measuring the stack use")
            su = obj.with_suffix(".su")
            if not su.is_file():
                return {}
            for line in su.read_text().splitlines():
                where, size, _ = line.split("\t")
                use[where.rsplit(":", 1)[-1]] = int(size)
        return use


def _variables(block: Block, offsets: dict) -> list[dict]:
    """Every struct field of the API with its offset, unit and range."""
    ranges = {t.name: t for t in block.tunables}
    rows = []
    for struct, layout in (("inputs", block.inputs), ("outputs", block.outputs)):
        for s in layout:
            if s.size:
                rows.append(
                    {
                        "struct": struct,
                        "name": s.name,
                        "size": s.size,
                        "unit": s.unit,
                        "offset": offsets[struct][s.name],
                        "description": s.description,
                    }
                )
    for t in block.tunables:
        rows.append(
            {
                "struct": "tunables",
                "name": t.name,
                "size": block.parameters[t.name].size,
                "unit": t.unit,
                "offset": offsets["tunables"][t.name],
                "description": t.description,
                "minimum": ranges[t.name].minimum,
                "minimum_exclusive": ranges[t.name].positive,
                "start": block.p0[block.parameters.slice(t.name)].tolist(),
            }
        )
    return rows


def export_controller(
    config: str | Path | Experiment, out: str | Path, overrides: Sequence[str] = (), ros2_control: bool = False
) -> Path:
    """Write the real-time C library of ``config``'s pipeline into the folder ``out`` (a config
    file or name, with ``overrides``, or an :class:`Experiment`); returns the folder.
    ``ros2_control``: add the ROS 2 package around it, ``out/ros2/<name>_controller``
    (:mod:`tarek.deploy.ros2`)."""
    experiment = experiment_of(config, overrides)
    cc = c_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install gcc): the exported controller is C")
    name = block_name(experiment)
    sources, _, block = _sources(experiment, name)
    out = Path(out)
    for rel, text in sources.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text(text)
    (out / "bench").mkdir(exist_ok=True)
    (out / "bench" / "bench.c").write_text((_C / "bench.c").read_text().replace("TAREK_NAME", name))
    (out / "CMakeLists.txt").write_text(_cmake(name))
    (out / "Makefile").write_text(_makefile(name))
    (out / "README.md").write_text(_readme(name, block))
    offsets = _struct_offsets(out, name, block, cc)
    config_text = experiment.config.model_dump_json() if experiment.config is not None else experiment.name
    from tarek import __version__

    stack = _stack_use(out, cc)

    manifest = {
        "name": name,
        "tarek_version": __version__,
        "source_config": str(experiment.file.name) if experiment.file is not None else experiment.name,
        "config_sha256": _sha256(config_text),
        "model_sha256": _model_sha256(experiment),
        "model_code_sha256": _sha256(sources["src/generated.c"]),
        "sample_period_s": block.dt,
        "joints": block.n,
        "sizes": {"state": block.state_size, "parameters": block.parameters.size, "record": block.record_size},
        "sizeof": {struct: table["sizeof"] for struct, table in offsets.items()},
        "variables": _variables(block, offsets),
        "status_bits": [{"name": k, "value": v, "meaning": m} for k, v, m in STATUS_BITS],
        "nis_bound": block.nis_bound if block.estimator else None,
        "files": {rel: _sha256((out / rel).read_bytes()) for rel in sorted(sources) + ["bench/bench.c"]},
        "compiler": subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0],
        "build_flags": list(BUILD_FLAGS),
        "check_flags": list(CHECK_FLAGS),
        "stack_bytes": stack,
        # a bound on one do_step's stack: every function of src/ but the other three calls, once each (no recursion)
        "do_step_stack_bytes": sum(
            v for k, v in stack.items() if k not in {f"{name}_{call}" for call in ("startup", "recalibrate", "reinit")}
        ),
        "timing": None,
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    if ros2_control:
        from tarek.deploy.ros2 import block_api, write_package

        api = block_api(block, experiment.controller_model.joint_names)
        write_package(api, out, __version__, str(manifest["source_config"]))
    return out


def _cmake(name: str) -> str:
    flags = " ".join(f for f in BUILD_FLAGS if f != "-std=c99")
    return f"""cmake_minimum_required(VERSION 3.10)
project({name} C)
# the real-time block: a static library, no dependency but libm
add_library({name} STATIC src/block.c src/generated.c)
target_include_directories({name} PUBLIC include PRIVATE src)
set_target_properties({name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON POSITION_INDEPENDENT_CODE ON)
target_compile_options({name} PRIVATE {flags})
target_link_libraries({name} PUBLIC m)
add_executable({name}_bench bench/bench.c)
target_link_libraries({name}_bench {name})
"""


def _makefile(name: str) -> str:
    flags = " ".join(BUILD_FLAGS)
    return f"""# the real-time block {name}: lib{name}.a (make), its timing (make bench)
CC ?= cc
CFLAGS ?= {flags}
all: lib{name}.a
lib{name}.a: src/block.o src/generated.o
\tar rcs $@ $^
src/%.o: src/%.c include/{name}.h src/block_config.h src/layout.h src/generated.h src/fast_trig.h
\t$(CC) $(CFLAGS) -fPIC -Iinclude -Isrc -c $< -o $@
{name}_bench: bench/bench.c lib{name}.a
\t$(CC) $(CFLAGS) -Iinclude $< lib{name}.a -lm -o $@
bench: {name}_bench
\t./{name}_bench
clean:
\trm -f src/*.o lib{name}.a {name}_bench
.PHONY: all bench clean
"""


def _readme(name: str, block: Block) -> str:
    N = name.upper()
    return f"""# {name}: a tarek pipeline as a real-time C block

Generated by `tarek export-controller`. Plain C99, no dependency but libm, no allocation, lock,
log or I/O in any call; every byte of state is in `{name}_block`, which you own (several blocks
are independent). Sample period {block.dt!r} s ({N}_DT), {block.n} joints. Build with `make`
(or CMake) and link `lib{name}.a`; `make bench` measures the step. `manifest.json` maps every
struct field to its variable, unit and range; docs/deployment.md of tarek says more.

    int {name}_startup({name}_block *b);                                  /* once, not real-time */
    int {name}_recalibrate({name}_block *b, const {name}_tunables *p);     /* between steps */
    int {name}_reinit({name}_block *b, const {name}_inputs *u);            /* before the first step; to restart */
    int {name}_do_step({name}_block *b, const {name}_inputs *u, {name}_outputs *y);  /* each sample */

`reinit` starts from the measured state without a torque jump: the integrators zeroed; a
running estimator's mean at `q_meas` and at `v_meas` (when finite; NaN: 0), its parameter estimate
kept, its covariance at the start; a filter that has not stepped yet starts at the first
measurement, as `tarek run`. The time goes on (the built-in trajectory continues).

Every call returns status bits ({N}_OK is 0): {", ".join(f"{N}_{k} {v}" for k, v, _ in STATUS_BITS)}.

```c
#include "{name}.h"

static {name}_block block; /* or on the heap: it is about manifest.json's sizeof.block bytes */

int read_joints(double *q, double *v);    /* your robot's I/O */
void command_torque(const double *tau);
int wait_next_period(void);               /* {N}_DT; 0 when the run is to end */
void stop_robot(void);

int main(void) {{
  {name}_inputs u = {{0}};
  {name}_outputs y;
  {name}_startup(&block);
  read_joints(u.q_meas, u.v_meas);
  if ({name}_reinit(&block, &u)) return 1;
  while (wait_next_period()) {{
    read_joints(u.q_meas, u.v_meas);
    int status = {name}_do_step(&block, &u, &y);
    command_torque(y.tau); /* never NaN: on an error, the last good torque */
    if (status & ({N}_INPUT_NOT_FINITE | {N}_STEP_FAILED)) {{
      stop_robot(); /* brake: see docs/deployment.md */
      return 1;
    }}
  }}
  stop_robot();
  return 0;
}}
```
"""
