"""A non-editable install (``pip install .``) carries everything tarek reads at run time: the
shipped configs, URDFs and data (under ``tarek/shipped/``), the C of the code generation and of
the FMUs. Before, a wheel had no configs or URDFs: ``tarek run ch7_smfc`` found nothing."""

import subprocess
import sys
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11 and later

ROOT = Path(__file__).resolve().parent.parent


def test_every_package_folder_is_listed_in_pyproject():
    """pyproject.toml lists the packages explicitly (the shipped folders are mapped into the
    package): a new subpackage that is not listed would be missing from a wheel."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {
        ".".join(path.relative_to(ROOT).parts)
        for path in (ROOT / "tarek").rglob("*")
        if path.is_dir() and "__pycache__" not in path.parts and any(p.is_file() for p in path.iterdir())
    }
    assert folders | {"tarek"} <= listed


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """tarek built as a wheel from this checkout and installed (without its dependencies, which
    this environment has) into a folder of its own."""
    import shutil

    folder = tmp_path_factory.mktemp("wheel")
    source = folder / "source"  # a copy: setuptools writes build/ into the tree it builds
    source.mkdir()
    for name in ("pyproject.toml", "README.md", "tarek", "configs", "urdf", "data"):
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(
            ROOT / name,
            source / name,
            **({"ignore": shutil.ignore_patterns("__pycache__")} if copy is shutil.copytree else {}),
        )
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-q", "-w", str(folder)],
        check=True,
        capture_output=True,
    )
    target = folder / "site"
    wheel = next(folder.glob("tarek-*.whl"))
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    return target


def _in_installed(target: Path, code: str, cwd: Path) -> str:
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, env={"PYTHONPATH": str(target)}
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_an_installed_wheel_finds_every_shipped_config_urdf_and_data_file(installed, tmp_path):
    """From a folder outside the checkout, the installed tarek (not this checkout: checked) lists
    the same shipped configs as the checkout, loads experiments with their URDFs, and has the
    TIAGo recording and the C sources."""
    from tarek.config import shipped_names

    code = """
import tarek, tarek.shipped as shipped
from tarek.config import shipped_names
from tarek.config.build import load_experiment
print(tarek.__file__)
print(shipped.SHIPPED_ROOT)
for name in ("ch7_pid_test1", "ch9_tarek_noise", "ur5_pid"):  # a URDF of urdf/ and of example-robot-data
    load_experiment(name)
print(" ".join(shipped_names()))
print(sorted(p.name for p in (shipped.SHIPPED_ROOT / "data" / "tiago").iterdir()))
from tarek.codegen.sources import LOOP_FILES, _C
import tarek.fmu.build as fmu
print(all((_C / f).is_file() for f in LOOP_FILES), (fmu._C / "fmi3.c").is_file())
"""
    lines = _in_installed(installed, code, tmp_path).splitlines()
    assert lines[0].startswith(str(installed)) and lines[1] == str(installed / "tarek" / "shipped")
    assert lines[2].split() == shipped_names()
    assert "tiago_position.csv" in lines[3] and "tiago_48_hey5.urdf" in lines[3]
    assert lines[4] == "True True"
