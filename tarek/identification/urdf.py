"""Write the identified arm as a URDF that ``robot:`` in an experiment config can point to.

The source URDF (the file the robot was loaded from) is copied with new ``<inertial>``
elements. Pinocchio gives one body per moving joint, expressed in the joint's frame (the
child link's URDF frame), into which the links attached by fixed joints — and by joints
locked with ``locked_joints`` — are merged. So the child link of each moving joint gets
that whole body's identified inertial (centre of mass, mass, rotational inertia about the
centre of mass in link axes) and the links merged into it lose theirs: loading the new file
with the same ``locked_joints`` gives exactly the identified standard parameters. Identified
friction goes into each joint's ``<dynamics damping=... friction=...>`` (Pinocchio reads it;
tarek's controllers take friction from the config, ``plant.friction``/``controller_model.friction``).
Mesh references are kept as they are (tarek does not load geometry).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from tarek.dynamics.model import RobotModel
from tarek.dynamics.urdf import example_robot_names, example_robot_urdf, resolve_urdf
from tarek.errors import ModelError

__all__ = ["source_urdf", "write_identified_urdf"]


def source_urdf(robot: str, base_dir: str | Path | None = None) -> Path:
    """The URDF file ``RobotModel.load(robot, base_dir=...)`` reads."""
    path = resolve_urdf(robot, base_dir)
    if path is not None:
        return path
    if robot in example_robot_names():
        return example_robot_urdf(robot)
    raise ModelError(f"cannot find the URDF of {robot!r}")


def _attribute(joint: ET.Element, tag: str, name: str, source) -> str:
    """``joint``'s ``<tag name=...>`` value; a URDF without it is an error naming the joint."""
    element = joint.find(tag)
    value = None if element is None else element.get(name)
    if value is None:
        raise ModelError(f"{source}: joint {joint.get('name')!r} has no <{tag} {name}=...>")
    return value


def _number(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def write_identified_urdf(
    source: Path,
    robot: RobotModel,
    standard: np.ndarray,
    path: Path,
    friction: np.ndarray | None = None,
    comment: str = "",
    armature: np.ndarray | None = None,
) -> Path:
    """Copy ``source`` to ``path`` with the bodies' standard parameters ``standard`` (10 per
    body, Pinocchio order), optional ``friction`` (viscous then Coulomb per joint) and rotor
    inertias ``armature`` (per joint, ``<dynamics armature=...>``, which
    :meth:`tarek.dynamics.model.RobotModel.load` reads). A joint
    of ``source`` that ``robot`` does not move (fixed, or locked) merges its child into the
    body of the joint before it."""
    tree = ET.parse(source)
    root = tree.getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    children: dict[str, list] = {}
    for joint in joints.values():
        children.setdefault(_attribute(joint, "parent", "link", source), []).append(joint)
    moving = set(robot.joint_names)
    standard = np.asarray(standard, dtype=float).reshape(-1, 10)
    for j, name in enumerate(robot.joint_names):
        found = joints.get(name)
        if found is None:
            raise ModelError(f"{source}: no joint {name!r} to write the identified body into")
        joint = found
        child = _attribute(joint, "child", "link", source)
        # links merged into this body: reached through fixed or locked joints
        merged, stack = [], [child]
        while stack:
            link = stack.pop()
            for sub in children.get(link, []):
                if sub.get("name") in moving:
                    continue
                if sub.get("name") not in moving:  # fixed, or locked in robot
                    merged.append(sub.find("child").get("link"))
                    stack.append(merged[-1])
        for link in merged:
            for inertial in links[link].findall("inertial"):
                links[link].remove(inertial)
        _set_inertial(links[child], pin.Inertia.FromDynamicParameters(standard[j]))
        if friction is not None or armature is not None:
            dynamics = joint.find("dynamics")
            if dynamics is None:
                dynamics = ET.SubElement(joint, "dynamics")
            if friction is not None:
                dynamics.set("damping", _number(friction[j]))
                dynamics.set("friction", _number(friction[robot.n + j]))
            if armature is not None:
                dynamics.set("armature", _number(armature[j]))
                if dynamics.get("damping") is None and dynamics.get("friction") is None:
                    dynamics.set("damping", "0")  # urdfdom refuses a <dynamics> without either
    if comment:
        root.insert(0, ET.Comment(f" {comment} "))
    ET.indent(tree, space="  ")
    path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="unicode", xml_declaration=True)
    return path


def _set_inertial(link: ET.Element, inertia: pin.Inertia) -> None:
    for old in link.findall("inertial"):
        link.remove(old)
    inertial = ET.Element("inertial")
    c = inertia.lever
    ET.SubElement(inertial, "origin", xyz=" ".join(_number(x) for x in c), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_number(inertia.mass))
    rotational = inertia.inertia
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_number(rotational[0, 0]),
        ixy=_number(rotational[0, 1]),
        ixz=_number(rotational[0, 2]),
        iyy=_number(rotational[1, 1]),
        iyz=_number(rotational[1, 2]),
        izz=_number(rotational[2, 2]),
    )
    link.insert(0, inertial)
