"""The dynamics generator: Pinocchio's C++ algorithms on ``casadi::SX``, built once per machine.

``generator_binary()`` compiles ``generator/*.cpp`` against the pip-installed wheels (Pinocchio's
headers and libraries from ``libpinocchio``, ``cmeel-boost`` and ``cmeel-eigen``, CasADi's from the
``casadi`` wheel) into ``<cache>/generator/<hash>/tarek-dyngen`` the first time it is needed, with
a progress bar. The hash covers the sources, the compiler, the flags and the library versions,
but not where the wheels are installed: the binary carries no path of the environment that built
it (no rpath) and :func:`generate` runs it with the current environment's libraries on the
loader's path, so every virtual environment with the same wheels shares one build, and an
upgrade rebuilds it. What keeps the build short (measured in docs/performance.md, "The first
run"): the algorithms are instantiated for the 8 joint types tarek's arms use (revolute and
prismatic, ``generator/joints.hpp``) instead of Pinocchio's 25, at ``-O0`` (the generator then
runs for tens of milliseconds per arm, as at ``-O1``), and the model reaches it as text
(:func:`model_text`), built there with Pinocchio's ``addJoint``: reading Pinocchio's binary
serialization would instantiate it for all 25 joint types.
``generate(model, folder)`` runs it on a ``pin.Model`` (its joints, placements, armature and
gravity written exactly, so locked joints and gravity are exactly Python's) and writes one
``.casadi`` file per function:
``aba_pi``, ``rnea_pi``, ``nle_pi`` and ``crba_pi``, with the inertial parameters as a last
argument (10 per body in Pinocchio's ``toDynamicParameters`` order), so the model's own inertias
do not enter.
"""

from __future__ import annotations

import os
import sys
import sysconfig
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from tarek.codegen.compiler import compiler_version, cxx_compiler, run_build
from tarek.errors import BuildError
from tarek.store.cache import cached_entry, content_hash

__all__ = ["generator_binary", "generate", "FUNCTION_NAMES"]

FUNCTION_NAMES = ("aba_pi", "rnea_pi", "nle_pi", "crba_pi")
# At -O0 a source's time is mostly parsing Pinocchio's and CasADi's headers (26 of aba.cpp's 32 CPU s):
# the four sources compile as two translation units (each includes its sources), one per core of
# a 2-core machine, of about equal time.
_UNITS = (("aba.cpp", "crba.cpp"), ("rnea.cpp", "main.cpp"))
_SOURCES = tuple(name for unit in _UNITS for name in unit)
_SOURCE_DIR = Path(__file__).parent / "generator"
_DEFINES = (
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
    "-DBOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT",  # see generator/joints.hpp
)
_LIBS = ("pinocchio_default", "casadi", "boost_serialization", "boost_filesystem")


def _prefixes() -> tuple[Path, Path]:
    site = Path(sysconfig.get_paths()["purelib"])
    import casadi

    return site / "cmeel.prefix", Path(casadi.__file__).parent


def _versions() -> list[str]:
    out = []
    for dist in ("libpinocchio", "casadi", "cmeel-boost", "cmeel-eigen"):
        try:
            out.append(f"{dist}=={metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            out.append(f"{dist}==missing")
    return out


@cache
def generator_binary() -> Path:
    """The generator executable, compiled now if this environment has none yet."""
    cxx = cxx_compiler()
    if cxx is None:
        raise BuildError(
            "no C++ compiler found (set CXX or install g++): tarek builds its dynamics "
            "generator from Pinocchio's C++ once per machine"
        )
    cmeel, casadi_dir = _prefixes()
    version = compiler_version(cxx)
    sources = [(_SOURCE_DIR / name).read_bytes() for name in (*_SOURCES, "generator.hpp", "common.hpp", "joints.hpp")]
    flags = _flags(Path("<cmeel>"), Path("<casadi>"))  # the flags, without this environment's paths
    key = content_hash([*sources, version, *_versions(), *flags, *_LIBS, sys.platform])
    build = lambda tmp: _build(cxx, cmeel, casadi_dir, tmp)  # noqa: E731
    folder, _ = cached_entry("generator", key, build, ["tarek-dyngen"], executables=["tarek-dyngen"])
    return folder / "tarek-dyngen"


def _library_dirs(cmeel: Path, casadi_dir: Path) -> list[Path]:
    """Where this environment's Pinocchio, Boost and CasADi libraries are."""
    return [cmeel / "lib", casadi_dir]


def _flags(cmeel: Path, casadi_dir: Path) -> list[str]:
    include = cmeel / "include"
    return [
        "-std=c++17",
        "-O0",
        "-fPIC",
        *_DEFINES,
        f"-I{include}",
        f"-I{include / 'eigen3'}",
        f"-I{casadi_dir / 'include'}",
    ]


def _build(cxx: str, cmeel: Path, casadi_dir: Path, out: Path) -> None:
    flags = _flags(cmeel, casadi_dir)
    print(
        "tarek: building the dynamics generator from Pinocchio's C++ (once per machine, "
        "about 1 min and 1.5 GB of memory on 2 cores) ...",
        file=sys.stderr,
        flush=True,
    )
    start = time.perf_counter()
    from tqdm import tqdm

    # a bar over the translation units and the link, its elapsed time ticking (a unit takes about 35 CPU s)
    bar = tqdm(total=len(_UNITS) + 1, desc="dynamics generator", unit="unit", mininterval=1.0, leave=False)
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(1.0):
            bar.refresh()

    ticker = threading.Thread(target=tick, daemon=True)
    ticker.start()

    def compile_one(unit: tuple[str, ...]) -> Path:
        source = out / ("unit-" + "-".join(Path(name).stem for name in unit) + ".cpp")
        source.write_text("".join(f'#include "{_SOURCE_DIR / name}"\n' for name in unit))
        obj = source.with_suffix(".o")
        run_build([cxx, *flags, "-c", str(source), "-o", str(obj)], f"compiling the generator's {', '.join(unit)}")
        source.unlink()
        bar.update(1)
        return obj

    try:
        jobs = max(1, min(len(_UNITS), os.cpu_count() or 1))
        with ThreadPoolExecutor(jobs) as pool:
            objects = list(pool.map(compile_one, _UNITS))
        link = [cxx, *map(str, objects), "-o", str(out / "tarek-dyngen")]
        link += [f"-L{d}" for d in _library_dirs(cmeel, casadi_dir)]  # no rpath: generate() says where
        link += [f"-l{lib}" for lib in _LIBS]
        run_build(link, "linking the generator")
        bar.update(1)
    finally:
        stop.set()
        ticker.join()
        bar.close()
    for obj in objects:
        obj.unlink()
    print(f"tarek: dynamics generator built in {time.perf_counter() - start:.0f} s", file=sys.stderr)


def model_text(model: pin.Model) -> str:
    """What the dynamics depend on of ``model``, in the generator's input format (``generator/main.cpp``):
    gravity, then per joint its parent, type, axis, placement and armature, every number exact
    (``float.hex``)."""

    def numbers(values) -> str:
        return " ".join(float(x).hex() for x in np.ravel(values))

    lines = [f"gravity {numbers(model.gravity.linear)} {numbers(model.gravity.angular)}"]
    for j in range(1, model.njoints):
        joint = model.joints[j]
        axis = getattr(joint.extract(), "axis", np.zeros(3))
        armature = model.armature[model.idx_vs[j]] if model.nvs[j] else 0.0
        placement = model.jointPlacements[j]
        lines.append(
            f"joint {model.parents[j]} {joint.shortname()} {numbers(axis)} {numbers(placement.rotation)} "
            f"{numbers(placement.translation)} {numbers([armature])}"
        )
    return "\n".join(lines) + "\n"


def generate(model: pin.Model, folder: Path) -> None:
    """Write ``folder/<name>.casadi`` for every name in FUNCTION_NAMES from ``model``."""
    folder.mkdir(parents=True, exist_ok=True)
    model_file = folder / "model.txt"
    model_file.write_text(model_text(model))
    cmeel, casadi_dir = _prefixes()
    variable = "DYLD_LIBRARY_PATH" if sys.platform == "darwin" else "LD_LIBRARY_PATH"
    path = os.pathsep.join([*map(str, _library_dirs(cmeel, casadi_dir)), os.environ.get(variable, "")])
    run_build([str(generator_binary()), str(model_file), str(folder)], "generating the dynamics", {variable: path})
    model_file.unlink()
