"""Shared fixtures: robot models are loaded once per session (they are read-only in tests)."""

import atexit
import os
import shutil
import tempfile

# tiny matrices: BLAS threads only contend (measured 80x slower small linear algebra under load)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
from fmu_support import CONFIGS  # noqa: E402
from hypothesis import settings  # noqa: E402

#: the hypothesis profiles (docs/testing.md): "ci", the default, draws the same examples on every run
#: (derandomized: a red run means the code changed); "explore" draws new ones on every run, to look
#: for failures (each one found becomes an @example row of its test). TAREK_FUZZ chooses.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, database=None, print_blob=True)
FUZZ_PROFILE = os.environ.get("TAREK_FUZZ", "ci")
if FUZZ_PROFILE not in ("ci", "explore"):
    raise pytest.UsageError(f"TAREK_FUZZ={FUZZ_PROFILE!r}: the hypothesis profiles are 'ci' and 'explore'")
settings.load_profile(FUZZ_PROFILE)

from tarek import RobotModel  # noqa: E402


def pytest_configure(config):
    """Hypothesis keeps files (a cache of constants) in ``.hypothesis/`` of the working folder from
    the moment a test module is collected: in a temporary folder instead, removed at exit (the
    fuzz tests also run with ``database=None``)."""
    from hypothesis.configuration import set_hypothesis_home_dir

    folder = tempfile.mkdtemp(prefix="tarek-hypothesis-")
    atexit.register(shutil.rmtree, folder, True)
    set_hypothesis_home_dir(folder)


def pytest_report_header(config):
    return f"hypothesis profile: {FUZZ_PROFILE} (TAREK_FUZZ=ci|explore, docs/testing.md)"


PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture(scope="session")
def two_link():
    return RobotModel.load("urdf/two_link_arm.urdf")


@pytest.fixture(scope="session")
def planar():
    return RobotModel.load("urdf/two_link_planar.urdf")


@pytest.fixture(scope="session")
def ur5():
    return RobotModel.load("ur5")


@pytest.fixture(scope="session")
def panda():
    return RobotModel.load("panda", locked_joints=PANDA_FINGERS)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """The FMI 2 pipeline and plant FMUs of every config of fmu_support.CONFIGS, built once."""
    from tarek.fmu import build_fmu

    folder = tmp_path_factory.mktemp("fmu")
    return {c: (build_fmu(c, folder), build_fmu(c, folder, plant=True)) for c in CONFIGS}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory):
    """The same as FMI 3 FMUs."""
    from tarek.fmu import build_fmu

    folder = tmp_path_factory.mktemp("fmu3")
    return {c: (build_fmu(c, folder, fmi_version=3), build_fmu(c, folder, plant=True, fmi_version=3)) for c in CONFIGS}
