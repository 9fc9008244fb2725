"""The ros2_control adapter (``tarek.deploy.ros2``), compiled and replayed without ROS.

ROS 2's C++ packages are not installable here, so the generated controller is compiled with
g++ (-std=c++17 -Wall -Wextra -Werror) against ``tests/ros2_standin/include``: a minimal
stand-in of the ros2_control / rclcpp / rclcpp_lifecycle / pluginlib headers it uses, with the
names and signatures of ROS 2 Jazzy (ros-controls/ros2_control, branch jazzy). The replay
(``ros2_standin/replay.cpp``) plays the controller manager: init -> configure -> activate ->
update x N -> deactivate, the hardware being tarek's compiled plant step, and counts the
allocations made inside ``update``. The block inside the controller is the one
``tarek export-controller`` writes (compiled with its BUILD_FLAGS, as the compiled loop is), so
the replay must equal ``tarek run`` of the same config bit for bit.
"""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from tarek.config.build import load_experiment
from tarek.deploy.export import BUILD_FLAGS, export_controller
from tarek.deploy.header import block_of
from tarek.deploy.ros2 import BlockApi, block_api, write_package

STANDIN = Path(__file__).parent / "ros2_standin"
CONFIGS = Path(__file__).parents[1] / "configs"
CXXFLAGS = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC"]

pytestmark = pytest.mark.skipif(shutil.which("g++") is None or shutil.which("gcc") is None, reason="needs gcc/g++")


def _build(package: Path, api: BlockApi, tmp: Path) -> Path:
    """The controller plugin (.so): the package's block copy (with the export's BUILD_FLAGS; its
    warnings are the export's tests' business) and its C++ class (-Wall -Wextra -Werror), against
    the stand-in headers."""
    block = package / "block"
    objects = []
    for c_src in sorted((block / "src").glob("*.c")):
        objects.append(str(tmp / f"{c_src.stem}.o"))
        subprocess.run(
            ["gcc", *BUILD_FLAGS, "-fPIC", f"-I{block / 'include'}", f"-I{block / 'src'}"]
            + ["-c", str(c_src), "-o", objects[-1]],
            check=True,
        )
    plugin = tmp / f"lib{api.package}.so"
    subprocess.run(
        ["g++", *CXXFLAGS, "-shared", f"-I{STANDIN / 'include'}", f"-I{package / 'include'}", f"-I{block / 'include'}"]
        + [str(package / "src" / f"{api.package}.cpp"), *objects, "-o", str(plugin), "-lm"],
        check=True,
    )
    return plugin


@pytest.fixture(scope="module")
def replay_exe(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("replay") / "replay"
    subprocess.run(
        ["g++", *CXXFLAGS, "-rdynamic", f"-I{STANDIN / 'include'}", str(STANDIN / "replay.cpp")]
        + ["-o", str(exe), "-ldl"],
        check=True,
    )
    return exe


def _case(experiment, steps: int, nan_step: int = -1) -> tuple[str, Path]:
    from tarek.codegen.loop import PlantStep

    plant, pipeline = experiment.plant, experiment.pipeline
    assert not np.any(experiment.position_noise) and not np.any(experiment.velocity_noise)
    q0 = pipeline.trajectory(np.zeros(1))[0][0] if experiment.q0 is None else experiment.q0
    v0 = np.zeros(plant.n) if experiment.v0 is None else experiment.v0
    starts, pis, disturbances = plant.segments()
    plant_p = np.asarray(plant.step_parameters(), float)
    rate = round(1.0 / pipeline.dt)
    substeps = round(pipeline.dt / plant.dt)
    fmt = lambda a: " ".join(repr(float(x)) for x in np.ravel(a))  # noqa: E731
    pis = np.asarray(pis, float)
    lines = [
        f"{plant.n} {steps} {substeps} {rate}",
        fmt(q0),
        fmt(v0),
        fmt(np.zeros((steps, 2 * plant.n))),
        str(len(starts)),
        " ".join(str(int(s)) for s in starts),
        str(pis.shape[1]),
        fmt(pis),
        fmt(disturbances),
        str(plant_p.size),
        fmt(plant_p),
        str(nan_step),
    ]
    return "\n".join(lines) + "\n", Path(PlantStep(plant)._lib._name)


def _replay(exe, plugin, plant_so, case: str, tmp: Path, options=(), returncode: int = 0):
    """The replay's rows, the efforts after deactivation, update's allocations and its stderr;
    ``options`` are the replay's (``--parameter NAME=VALUE``, ``--publish-every K``). With
    another expected ``returncode`` (4: configure refused) only (None, None, None, stderr)."""
    (tmp / "case.txt").write_text(case)
    command = [exe, plugin, plant_so, tmp / "case.txt", tmp / "out.txt", tmp / "status.txt", *options]
    run = subprocess.run(command, capture_output=True, text=True)
    assert run.returncode == returncode, run.stderr
    if returncode != 0:
        return None, None, None, run.stderr
    lines = (tmp / "out.txt").read_text().splitlines()
    rows = np.array([[float(x) for x in line.split()] for line in lines[:-2]])
    deactivated = np.array([float(x) for x in lines[-2].split()[1:]])
    allocations, configure_allocations = (int(x) for x in lines[-1].split()[1:])
    assert configure_allocations > 0  # the counter counts (configure copies parameters, calloc's the work memory)
    return rows, deactivated, allocations, run.stderr


EQUIVALENCE_CONFIGS = ("ch7_smfc", "ch9_tarek", "ur5_smfc", "panda_tarek")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """config name -> (experiment, api, package, plugin): exported with --ros2-control, built once."""
    built: dict = {}

    def get(config: str):
        if config not in built:
            experiment = load_experiment(CONFIGS / f"{config}.yaml", ["duration=0.5"])
            out = export_controller(experiment, tmp_path_factory.mktemp("export") / config, ros2_control=True)
            block = block_of(experiment, config, experiment.pipeline.control_function)
            api = block_api(block, experiment.controller_model.joint_names)
            package = out / "ros2" / api.package
            built[config] = experiment, api, package, _build(package, api, out)
        return built[config]

    return get


@pytest.fixture
def ch7(exported):
    return exported("ch7_smfc")


@pytest.mark.parametrize("config", EQUIVALENCE_CONFIGS)
def test_replay_equals_tarek_run_without_allocation(config, exported, replay_exe, tmp_path):
    """init -> configure -> activate -> update x N -> deactivate (0.5 s of the config) equals
    tarek run bit for bit (q, v before each plant interval and the effort written), with 0
    allocations in update."""
    experiment, api, package, plugin = exported(config)
    result = experiment.run()
    steps = len(result.t)
    case, plant_so = _case(experiment, steps)
    rows, deactivated, allocations, _ = _replay(replay_exe, plugin, plant_so, case, tmp_path)
    n = experiment.plant.n
    assert rows.shape == (steps, 1 + 3 * n)
    assert np.all(rows[:, 0] == 0)  # return_type::OK every step
    np.testing.assert_array_equal(rows[:, 1 : 1 + n], result.q)
    np.testing.assert_array_equal(rows[:, 1 + n : 1 + 2 * n], result.v)
    np.testing.assert_array_equal(rows[:, 1 + 2 * n :], result.tau)
    assert np.any(result.tau != 0)  # a run that commands something
    assert allocations == 0  # with ~/status published every sample
    np.testing.assert_array_equal(deactivated, np.zeros(n))  # on_deactivate writes zero effort
    _check_status(experiment, api, result, tmp_path / "status.txt")


def _check_status(experiment, api, result, path: Path):
    """~/status: one message a sample (the stand-in's publishing thread runs between updates),
    [status, s, nis] as the block has them, equal to tarek run's signals; the status bits
    recomputed from them (|s| > phi, |tau| at the torque limit, NIS above the manifest's bound)."""
    messages = np.array([[float(x) for x in line.split()] for line in path.read_text().splitlines()])
    steps, n = len(result.t), experiment.plant.n
    pipeline = experiment.pipeline
    np.testing.assert_array_equal(messages[:, 0], np.arange(steps))  # published after every update
    status, at = messages[:, 1].astype(int), 2
    expected = np.zeros(steps, dtype=int)
    for field, size in api.status_signals:
        values = result.signals[field].reshape(steps, size)
        np.testing.assert_array_equal(messages[:, at : at + size], values)
        at += size
        if field == "s":
            phi = pipeline.parameters.vector()[pipeline.parameters.layout.slice("phi")]
            expected |= 8 * np.any(np.abs(values) > phi, axis=1)
        else:
            from scipy.stats import chi2  # n positions measured, a false alarm rate of 1e-6 per sample

            expected |= 4 * (values[:, 0] > chi2.ppf(1 - 1e-6, n))
    assert messages.shape[1] == at
    if pipeline.torque_limit is not None:
        expected |= 2 * np.any(np.abs(result.tau) >= pipeline.torque_limit, axis=1)
    np.testing.assert_array_equal(status, expected)


def test_error_status_returns_error_and_holds_the_last_good_torque(ch7, replay_exe, tmp_path):
    """A NaN position at step 7: do_step's non-finite-input bit -> update returns ERROR (on which
    Jazzy's controller manager deactivates the controller) with the last good torque (step 6's),
    never NaN; on_deactivate then writes zero effort."""
    experiment, api, package, plugin = ch7
    case, plant_so = _case(experiment, 20, nan_step=7)
    rows, deactivated, allocations, _ = _replay(replay_exe, plugin, plant_so, case, tmp_path)
    n = experiment.plant.n
    assert len(rows) == 8
    assert np.all(rows[:7, 0] == 0) and rows[7, 0] == 1  # return_type::ERROR
    assert np.all(rows[6, 1 + 2 * n :] != 0)
    np.testing.assert_array_equal(rows[7, 1 + 2 * n :], rows[6, 1 + 2 * n :])
    np.testing.assert_array_equal(deactivated, np.zeros(n))
    assert allocations == 0
    # ~/status of that sample: INPUT_NOT_FINITE (1), the surfaces held from the sample before
    messages = np.loadtxt(tmp_path / "status.txt")
    np.testing.assert_array_equal(messages[:, 0], np.arange(8))
    assert np.all(messages[:7, 1] == 0) and messages[7, 1] == 1
    np.testing.assert_array_equal(messages[7, 2:], messages[6, 2:])


def test_ros_parameters_recalibrate_the_block_all_or_nothing(exported, replay_exe, tmp_path):
    """The tunables' ROS parameters (what the controller manager reads from controllers.yaml) go
    to recalibrate in on_configure: the replay with K_Fz_max and R set equals tarek run with the
    same config overrides, bit for bit; one value out of its range (R = 0: a variance must be
    positive) refuses configure, naming the status, and nothing runs."""
    experiment, api, package, plugin = exported("ch9_tarek")
    assert {t.field for t in api.tunables} >= {"K_Fz_max", "R"}
    changed = load_experiment(
        CONFIGS / "ch9_tarek.yaml", ["duration=0.5", "controller.K_Fz_max=[100.0, 120.0]", "estimator.R=2.0e-4"]
    )
    result = changed.run()
    default = experiment.run()
    assert not np.array_equal(result.tau, default.tau)  # the parameters change the run
    steps = len(result.t)
    case, plant_so = _case(changed, steps)
    options = ["--parameter", "K_Fz_max=100.0,120.0", "--parameter", "R=2.0e-4,2.0e-4"]
    rows, _, allocations, _ = _replay(replay_exe, plugin, plant_so, case, tmp_path, options)
    n = changed.plant.n
    np.testing.assert_array_equal(rows[:, 1 : 1 + n], result.q)
    np.testing.assert_array_equal(rows[:, 1 + 2 * n :], result.tau)
    assert allocations == 0
    refused = ["--parameter", "K_Fz_max=100.0,120.0", "--parameter", "R=2.0e-4,0.0"]
    *_, stderr = _replay(replay_exe, plugin, plant_so, case, tmp_path, refused, returncode=4)
    assert "ch9_tarek_recalibrate refused the parameters (status 32): none applied" in stderr
    wrong_size = ["--parameter", "R=2.0e-4"]
    *_, stderr = _replay(replay_exe, plugin, plant_so, case, tmp_path, wrong_size, returncode=4)
    assert "parameter R needs 2 values, got 1" in stderr


def test_status_publishing_off_and_busy(ch7, replay_exe, tmp_path):
    """publish_status false: no ~/status messages, the same efforts, no allocation. A publishing
    thread that runs only after every third update: the updates that find it busy skip their
    sample (trylock fails, update does not wait) and still allocate nothing; each message
    carries the status of the sample that took the lock."""
    experiment, api, package, plugin = ch7
    result = experiment.run()
    steps, n = len(result.t), experiment.plant.n
    case, plant_so = _case(experiment, steps)
    rows, _, allocations, _ = _replay(
        replay_exe, plugin, plant_so, case, tmp_path, ["--parameter", "publish_status=false"]
    )
    np.testing.assert_array_equal(rows[:, 1 + 2 * n :], result.tau)
    assert allocations == 0
    assert (tmp_path / "status.txt").read_text() == ""
    rows, _, allocations, _ = _replay(replay_exe, plugin, plant_so, case, tmp_path, ["--publish-every", "3"])
    np.testing.assert_array_equal(rows[:, 1 + 2 * n :], result.tau)
    assert allocations == 0
    messages = np.loadtxt(tmp_path / "status.txt", ndmin=2)
    published_after = np.arange(2, steps, 3)  # the thread's turns: after updates 2, 5, 8, ...
    np.testing.assert_array_equal(messages[:, 0], published_after)
    taken = published_after - 2  # the sample that took the lock: the first after the thread's turn
    np.testing.assert_array_equal(messages[:, 2 : 2 + n], result.signals["s"].reshape(steps, n)[taken])


def test_package_files(ch7):
    """package.xml, the plugin description, the CMake and the YAML name the same class and joints."""
    experiment, api, package, _ = ch7
    manifest = ET.parse(package / "package.xml").getroot()
    assert manifest.findtext("name") == api.package == "ch7_smfc_controller"
    depends = {d.text for d in manifest.findall("depend")}
    assert {"controller_interface", "hardware_interface", "pluginlib", "rclcpp", "rclcpp_lifecycle"} <= depends
    assert {"realtime_tools", "std_msgs"} <= depends  # the ~/status publisher
    assert manifest.find("export/build_type").text == "ament_cmake"
    plugin = ET.parse(package / f"{api.package}.xml").getroot()
    cls = plugin.find("class")
    assert plugin.get("path") == api.package
    assert cls.get("type") == f"{api.package}::{api.class_name}"
    assert cls.get("base_class_type") == "controller_interface::ControllerInterface"
    cmake = (package / "CMakeLists.txt").read_text()
    assert f"pluginlib_export_plugin_description_file(controller_interface {api.package}.xml)" in cmake
    assert "target_compile_options(ch7_smfc_block PRIVATE -ffp-contract=off -fno-tree-slp-vectorize)" in cmake
    source = (package / "src" / f"{api.package}.cpp").read_text()
    export = f"PLUGINLIB_EXPORT_CLASS({api.package}::{api.class_name}, controller_interface::ControllerInterface)"
    assert export in source
    for joint in experiment.pipeline.controller.model.joint_names:
        assert f'"{joint}"' in source
    yaml_text = (package / "controllers.yaml").read_text()
    assert f"type: {api.package}/{api.class_name}" in yaml_text
    assert f"update_rate: {round(1 / api.sample_period)}" in yaml_text
    assert "publish_status: true  # ~/status, std_msgs/Float64MultiArray: [status, s[0], s[1]]" in yaml_text
    assert (package / "block" / "include" / "ch7_smfc.h").is_file()


def test_missing_block_is_one_clear_error(tmp_path):
    from tarek.errors import ConfigError

    api = BlockApi("x", ("j1",), 0.001, ())
    with pytest.raises(ConfigError, match="run tarek export-controller first"):
        write_package(api, tmp_path, "test", "x.yaml")


def test_cli_option(tmp_path, capsys):
    """``tarek export-controller CONFIG -o DIR --ros2-control`` writes the package; without the
    option there is none."""
    from tarek.apps.cli import main

    assert main(["export-controller", "ch7_smfc", "-o", str(tmp_path / "a"), "--ros2-control"]) == 0
    package = tmp_path / "a" / "ros2" / "ch7_smfc_controller"
    assert (package / "package.xml").is_file() and (package / "src" / "ch7_smfc_controller.cpp").is_file()
    assert main(["export-controller", "ch7_smfc", "-o", str(tmp_path / "b")]) == 0
    assert not (tmp_path / "b" / "ros2").exists()
