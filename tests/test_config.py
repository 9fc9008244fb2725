"""Config loading: extends, overrides, and clear errors for bad configs."""

from pathlib import Path

import pytest

from tarek.config import CONFIG_DIR, load_config
from tarek.config.build import load_experiment
from tarek.config.docs import markdown
from tarek.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent


def _write(tmp_path, text, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD = """
robot: urdf/two_link_arm.urdf
duration: 0.1
trajectory: {type: difficult}
controller: {type: pid, kp: 100, kd: 20, ki: 500}
"""


def test_extends_and_overrides():
    config, _ = load_config(CONFIG_DIR / "ch7_pid_test3.yaml", ["duration=1.0", "controller.ki=900"])
    assert config.controller.kp == [200] and config.controller.kd == [40] and config.controller.ki == [900]
    assert config.duration == 1.0
    assert config.controller_model.link_masses_kg == {"link1": 2.5, "link2": 2.5}  # inherited from test 1


def test_shipped_config_by_name():
    config, file = load_config("ch7_pid_test2")
    assert file.name == "ch7_pid_test2.yaml" and config.controller.kp == [150]


@pytest.mark.parametrize(
    "text, overrides, message",
    [
        (
            GOOD + "durration: 3\n",
            [],
            r"exp.yaml: durration: unknown key; allowed keys here: .*duration",
        ),
        (GOOD.replace("kd: 20", "kd: fast"), [], r"controller.kd: Input should be a valid number.*'fast'"),
        (GOOD.replace("duration: 0.1\n", ""), [], r"duration: required key is missing"),
        (GOOD + "plant_step_s: -1.0e-4\n", [], r"plant_step_s: Input should be greater than 0"),
        (GOOD + "control_rate_hz: 0\n", [], r"control_rate_hz: Input should be greater than 0"),
        (GOOD + "control_rate_hz: 3000\n", [], r"plant_step_s = 0.0001 must divide the control period"),
        (GOOD, ["controller.kp=-5"], r"controller: kp must be >= 0"),
        (GOOD, ["controller.type=lqr"], r"controller: unknown type 'lqr'; allowed: 'pid'"),
        (
            GOOD + "events: [{type: payload, link: link2, mass_kg: 1, start_s: 1, when: 2}]\n",
            [],
            r"events.0.when: unknown key; allowed keys here: end_s, link, mass_kg, position_m, start_s, type",
        ),
        (GOOD, ["duration"], r"expected KEY=VALUE"),
        ("- just\n- a list\n", [], r"top level must be a mapping"),
        ("robot: [unclosed\n", [], r"not valid YAML"),
        ("extends: missing.yaml\n", [], r"extends: file not found: missing.yaml"),
    ],
)
def test_bad_configs_raise_one_clear_error(tmp_path, text, overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_write(tmp_path, text), overrides)


@pytest.mark.parametrize(
    "text, message",
    [
        (GOOD.replace("kp: 100", "kp: [100, 100, 100]"), r"controller.kp: 3 values given, the robot has 2 joints"),
        (
            GOOD + "controller_model: {link_masses_kg: {link1: -2.5}}\n",
            r"controller_model: mass of link 'link1' must be a positive",
        ),
        (GOOD + "controller_model: {link_masses_kg: {link9: 2.5}}\n", r"no joint or link 'link9'"),
        (GOOD.replace("urdf/two_link_arm.urdf", "nowhere.urdf"), r"robot: URDF file not found"),
        (GOOD.replace("urdf/two_link_arm.urdf", "ur55"), r"robot: unknown robot 'ur55'.*did you mean 'ur5'.*names: "),
        (GOOD + "gravity: [0, 0]\n", r"\.yaml: gravity must be a vector of 3 values \(x, y, z in m/s\^2"),
        (
            GOOD + "events: [{type: payload, link: link2, mass_kg: 1, start_s: 2, end_s: 1}]\n",
            r"events.0.end_s: must be after",
        ),
        (
            GOOD + "events: [{type: payload, link: 2, mass_kg: -5, start_s: 1}]\n",
            r"events.0: payload of -5.0 kg .* non-physical",
        ),
        (GOOD + "plant: {initial_q_deg: [1, 2, 3]}\n", r"plant.initial_q_deg: 3 values given, the robot has 2 joints"),
        (GOOD + "plant: {link_masses_kg: {link3: 2.0}}\n", r"plant: .*no joint or link 'link3'"),
        (
            GOOD.replace("{type: difficult}", "[{type: difficult}, {type: simple}, {type: simple}]"),
            r"trajectory: 3 profiles given",
        ),
    ],
)
def test_robot_dependent_errors(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_experiment(_write(tmp_path, text)).run() if "initial_q" in text else load_experiment(
            _write(tmp_path, text)
        )


def test_circular_extends(tmp_path):
    _write(tmp_path, "extends: b.yaml\n", "a.yaml")
    _write(tmp_path, "extends: a.yaml\n", "b.yaml")
    with pytest.raises(ConfigError, match="circular"):
        load_config(tmp_path / "a.yaml")


def test_configuration_docs_are_current():
    committed = (ROOT / "docs" / "configuration.md").read_text()
    assert committed == markdown(), (
        "docs/configuration.md is stale: run python -m tarek.config.docs > docs/configuration.md"
    )


def test_every_config_type_has_exactly_one_registered_class():
    """The registries (one class per controller and profile kind, one builder per
    parametrization) cover exactly the kinds the config schema allows, and each class declares
    the schema of its own kind."""
    import typing

    from tarek import config
    from tarek.blocks.trajectories import PROFILES
    from tarek.control import CONTROLLERS
    from tarek.estimation import PARAMETRIZATIONS

    for registry, union in ((PROFILES, config.ProfileSpec), (CONTROLLERS, config.ControllerSpec)):
        specs = typing.get_args(typing.get_args(union)[0])
        assert {cls.spec for cls in registry.values()} == set(specs)
        for kind, cls in registry.items():
            assert typing.get_args(cls.spec.model_fields["type"].annotation) == (kind,)
    from tarek.estimation.ekf import EKFSpec

    allowed = typing.get_args(EKFSpec.model_fields["parameters"].annotation)
    assert set(PARAMETRIZATIONS) == set(allowed)


def test_the_plant_and_the_controller_model_change_the_urdf_independently(tmp_path):
    """plant.link_masses_kg / mass_scale make the true arm differ from the URDF; the controller's
    model is the URDF changed by controller_model, not the plant's truth."""
    from tarek.dynamics.model import RobotModel

    experiment = load_experiment(
        _write(tmp_path, GOOD),
        ["plant.link_masses_kg={link2: 3.0}", "plant.mass_scale=1.1", "controller_model.link_masses_kg={link1: 2.0}"],
    )

    def masses(robot):
        return [robot.model.inertias[j].mass for j in (1, 2)]

    urdf = masses(RobotModel.load("urdf/two_link_arm.urdf"))
    assert masses(experiment.plant_model) == pytest.approx([1.1 * urdf[0], 1.1 * 3.0], rel=1e-15)
    assert masses(experiment.controller_model) == pytest.approx([2.0, urdf[1]], rel=1e-15)
    assert masses(experiment.plant.segment(0)[0]) == masses(experiment.plant_model)


def test_extends_resolves_like_the_cli_a_relative_path_then_a_shipped_name(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.yaml").write_text(GOOD)
    own = _write(tmp_path, "extends: sub/base.yaml\nduration: 0.5\n")
    assert load_config(own)[0].duration == 0.5
    shipped = tmp_path / "mine.yaml"
    shipped.write_text("extends: ch7_pid_test1\nduration: 0.25\n")
    config, _ = load_config(shipped)
    assert config.duration == 0.25 and config.controller.kp == [100.0]
    beside = tmp_path / "beside.yaml"
    beside.write_text("extends: ch7_pid_test1.yaml\n")
    assert load_config(beside)[0].controller.kp == [100.0]  # the shipped file
    (tmp_path / "ch7_pid_test1.yaml").write_text(GOOD.replace("kp: 100", "kp: 7"))
    assert load_config(beside)[0].controller.kp == [7.0]  # a file of that name beside it comes first
    missing = tmp_path / "missing.yaml"
    missing.write_text("extends: ch7_pid_test99\n")
    with pytest.raises(ConfigError, match=r"extends: file not found: ch7_pid_test99 .*shipped config: .*ch7_pid_test1"):
        load_config(missing)


def test_a_unit_is_written_once_in_its_fmi_spelling_and_read_in_the_configs():
    """config_unit turns a tunable's FMI unit into the config's spelling (the docs show it)."""
    from tarek.control import CONTROLLERS
    from tarek.spec import config_unit

    assert config_unit("1/s2") == "1/s^2" and config_unit("N.m.s/rad") == "N m s/rad"
    assert config_unit("N2.m2.s") == "N^2 m^2 s" and config_unit("rad") == "rad"
    pid = CONTROLLERS["pid"].spec.model_fields
    assert pid["kp"].json_schema_extra == {"unit": "1/s^2"} and pid["ki"].json_schema_extra == {"unit": "1/s^3"}


def test_a_relative_robot_of_an_extended_file_is_relative_to_that_file(tmp_path):
    """base/base.yaml says robot: arm.urdf (its own folder's file); my/exp.yaml in another folder
    extends it. The robot once resolved against my/ (not found, or another arm.urdf there); now
    it is base/arm.urdf, and a robot the extending file writes itself stays relative to it."""
    import shutil

    import numpy as np

    from tarek import RobotModel
    from tarek.shipped import SHIPPED_ROOT

    (tmp_path / "base").mkdir()
    (tmp_path / "my").mkdir()
    urdf = SHIPPED_ROOT / "urdf"
    shutil.copy(urdf / "two_link_arm.urdf", tmp_path / "base" / "arm.urdf")
    shutil.copy(urdf / "two_link_planar.urdf", tmp_path / "my" / "arm.urdf")  # a decoy of the same name
    (tmp_path / "base" / "base.yaml").write_text(GOOD.replace("robot: urdf/two_link_arm.urdf", "robot: arm.urdf"))
    (tmp_path / "my" / "exp.yaml").write_text("extends: ../base/base.yaml\nduration: 0.5\n")
    config, _ = load_config(tmp_path / "my" / "exp.yaml")
    assert Path(config.robot) == (tmp_path / "base" / "arm.urdf").resolve()
    masses = load_experiment(tmp_path / "my" / "exp.yaml").plant.robot.link_masses
    assert np.array_equal(masses, RobotModel.load(tmp_path / "base" / "arm.urdf").link_masses)
    assert not np.array_equal(masses, RobotModel.load(tmp_path / "my" / "arm.urdf").link_masses)
    (tmp_path / "my" / "own.yaml").write_text("extends: ../base/base.yaml\nrobot: arm.urdf\n")
    assert load_config(tmp_path / "my" / "own.yaml")[0].robot == "arm.urdf"  # the extending file's own
