"""``tarek list --robots``: example-robot-data's robots by kind, arms first; the maintained table
(tarek/dynamics/robot_kinds.py) checked against the models' structure, which it does not come from."""

import xml.etree.ElementTree as ET

import pinocchio as pin
import pytest

from tarek import RobotModel
from tarek.apps.cli import main
from tarek.dynamics.robot_kinds import KIND_ORDER, KINDS, robots_by_kind
from tarek.dynamics.urdf import continuous_joints, example_robot_names, example_robot_urdf

NAMES = example_robot_names()


def _listing(capsys) -> dict[str, list[str]]:
    assert main(["list", "--robots"]) == 0
    groups: dict[str, list[str]] = {}
    for line in capsys.readouterr().out.splitlines()[1:]:
        if not line.startswith(" "):
            groups[line.removesuffix(":")] = []
        else:
            groups[list(groups)[-1]].append(line.split()[0])
    return groups


def test_every_robot_is_listed_once_under_its_kind_arms_first(capsys):
    groups = _listing(capsys)
    assert list(groups)[0] == "arms" and list(groups) == [k for k in KIND_ORDER if robots_by_kind(NAMES)[k]]
    listed = [name for names in groups.values() for name in names]
    assert sorted(listed) == NAMES and len(set(listed)) == len(listed)
    assert {"kinova", "ur5", "panda", "xarm7", "z1", "so101"} <= set(groups["arms"])
    assert "allegro_left_hand" in groups["hands"] and "solo12" in groups["legged robots"]
    assert "talos" in groups["humanoids"] and "tiago" in groups["mobile manipulators"]


def test_the_lines_give_the_joints_as_tarek_loads_the_robot(capsys):
    assert main(["list", "--robots"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.startswith("  ")}
    assert lines["kinova"].split()[1:] == ["6", "joints"]  # its continuous joints count as one each
    assert lines["panda"].split()[1:] == [str(RobotModel.load("panda").n), "joints"]
    assert "no URDF" in lines["cassie"] and "no moving joint" in lines["hector"]


def test_a_name_the_table_does_not_know_is_one_of_the_others():
    assert robots_by_kind(["ur5", "newbot"])["others"] == ["newbot"]
    assert set(KINDS) <= set(NAMES), "a name in the table that example-robot-data does not have"


def _model(name: str) -> pin.Model:
    return pin.buildModelFromUrdf(str(example_robot_urdf(name)))


def _chains(model: pin.Model) -> int:
    """Joints whose parent is the base: the chains of the kinematic tree."""
    return sum(1 for j in range(1, model.njoints) if model.parents[j] == 0)


@pytest.mark.parametrize("name", [n for n in NAMES if KINDS.get(n) == "arms"])
def test_an_arm_is_a_fixed_manipulator_tarek_loads(name):
    robot = RobotModel.load(name)
    assert 2 <= robot.n <= 19 and _chains(robot.model) <= 3  # baxter: two arms and a head


@pytest.mark.parametrize("name", [n for n in NAMES if KINDS.get(n) in ("legged robots", "humanoids")])
def test_legged_robots_and_humanoids_have_floating_bases_or_an_upper_body(name):
    """A humanoid's upper body on a fixed stand (alex) has two arms and a head: three ends or more."""
    from example_robot_data.robots_loader import ROBOTS

    if not ROBOTS[name].free_flyer:
        model = _model(name)
        ends = [j for j in range(1, model.njoints) if j not in model.parents[1:]]
        assert KINDS[name] == "humanoids" and len(ends) >= 3


@pytest.mark.parametrize("name", [n for n in NAMES if KINDS.get(n) == "hands"])
def test_a_hand_has_four_fingers_or_more(name):
    assert _chains(_model(name)) >= 4


@pytest.mark.parametrize("name", [n for n in NAMES if KINDS.get(n) == "mobile manipulators"])
def test_a_mobile_manipulator_has_a_floating_base_or_wheels(name):
    from example_robot_data.robots_loader import ROBOTS

    wheels = continuous_joints(ET.parse(example_robot_urdf(name)).getroot())
    assert ROBOTS[name].free_flyer or wheels
