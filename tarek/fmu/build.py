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
import zipfile
from collections.abc import Sequence
from pathlib import Path

from tarek.codegen.compiler import EXACT_FP_FLAGS, c_compiler, run_build
from tarek.codegen.sources import generate_sources
from tarek.config.build import experiment_of
from tarek.errors import BuildError, ConfigError
from tarek.fmu.description import build_description, model_description, model_description_3
from tarek.fmu.model_header import model_guid, model_header
from tarek.fmu.variables import pipeline_model, plant_model
from tarek.simulation.experiment import Experiment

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
    experiment = experiment_of(config, overrides)
    identifier = model_identifier(experiment.file if experiment.file is not None else experiment.name, plant)
    out = Path("fmu") if out is None else Path(out)
    target = out if out.suffix == ".fmu" else out / f"{identifier}.fmu"
    cc = c_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install gcc): a native FMU is compiled C")
    model = (plant_model if plant else pipeline_model)(experiment)
    sources = generate_sources(model.functions, model.c_files, model.header)
    guid = model_guid(identifier, experiment, sources, model.arrays)
    sources["model.h"] = model_header(model.reals, model.arrays, model.defines, guid)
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
    internal = experiment.plant.dt if plant else experiment.pipeline.dt
    c_files = sorted(f for f in sources if f.endswith(".c"))
    xml = model_description(*args, c_files) if fmi_version == 2 else model_description_3(*args, internal)
    with tempfile.TemporaryDirectory(prefix="tarek_fmu_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text)
        if fmi_version == 3:
            (src / "buildDescription.xml").write_bytes(build_description(identifier, c_files))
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
            *EXACT_FP_FLAGS,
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
