"""Reading an arm: a URDF file or an example-robot-data name into a Pinocchio model.

A file is looked for as given, relative to a base folder (a config's) and among tarek's shipped
URDFs; a name that is no file is an example-robot-data robot. urdfdom's parser messages are
captured from file descriptor 2 and given in the one error line. Joints can be locked (frozen at
neutral or at given positions; ``buildReducedModel``), and the ``<dynamics armature="...">`` that
urdfdom ignores is read here as the joints' rotor inertia.

A ``continuous`` joint (a revolute joint without position limits: kinova's, bravo7's) is read as a
``revolute`` joint whose position limits are -inf and +inf (:func:`read_urdf` rewrites its type
in the XML that Pinocchio parses, keeping its axis, origin, effort and velocity limits). Pinocchio
would give it two position coordinates (cos, sin) and one velocity (nq = 2, nv = 1); tarek's
generated dynamics, layouts, controllers, EKF and FMU variables have one position per joint, and
the angle as one number is what a tracking controller needs (it does not wrap at +-pi). The
dynamics are the same: RNEA, ABA and the mass matrix at q equal Pinocchio's continuous-joint
model's at (cos q, sin q) (tests/test_continuous_joints.py).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin

from tarek.errors import ModelError
from tarek.shipped import SHIPPED_ROOT

__all__ = [
    "load_urdf",
    "read_urdf",
    "copy_urdf",
    "mesh_file",
    "continuous_joints",
    "example_robot_names",
    "example_robot_urdf",
    "resolve_urdf",
]


def example_robot_names() -> list[str]:
    """Names accepted as example-robot-data robots (``ur5``, ``panda``, ...)."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def resolve_urdf(path: str | Path, base_dir: str | Path | None = None) -> Path | None:
    """Find a URDF file: as given (absolute or relative to the working directory),
    relative to ``base_dir`` (e.g. the folder of a config), or among tarek's shipped files
    (:data:`~tarek.shipped.SHIPPED_ROOT`, and its ``urdf/``).
    Returns ``None`` when no such file exists."""
    path = Path(path)
    candidates = [path]
    if not path.is_absolute():
        if base_dir is not None:
            candidates.append(Path(base_dir) / path)
        candidates += [SHIPPED_ROOT / path, SHIPPED_ROOT / "urdf" / path]
    for candidate in candidates:
        try:
            if candidate.is_file():
                return candidate.resolve()
        except (OSError, ValueError):  # a name too long for the file system, or with a NUL byte
            continue
    return None


def example_robot_urdf(name: str) -> Path:
    """The URDF file of the example-robot-data robot ``name``."""
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS[name]
    if not loader.urdf_filename:
        raise ModelError(f"example-robot-data robot {name!r} has no URDF (only SDF); choose another robot")
    relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    return Path(getModelPath(str(relative))) / relative


@contextmanager
def _stderr_captured():
    """Collect what C++ code writes to file descriptor 2 (urdfdom prints its parser errors there)
    instead of letting it reach the terminal; yields a function returning the text."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        text = ""
        try:
            yield lambda: text
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode(errors="replace")


def _first_parser_message(text: str) -> str:
    """urdfdom's first error line without its source-file decoration."""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return line.removeprefix("Error:").strip()
    return ""


def load_urdf(
    robot: str | Path,
    *,
    locked_joints: Sequence[str] = (),
    base_dir: str | Path | None = None,
    joints: Sequence[str] | None = None,
    locked_positions: Mapping[str, float] | None = None,
) -> tuple[pin.Model, str]:
    """The Pinocchio model of a URDF path or an example-robot-data name, with its locked joints
    and rotor inertias (see :meth:`tarek.dynamics.model.RobotModel.load`), and its label (the
    robot's name or the file's)."""
    text = str(robot)
    path = resolve_urdf(text, base_dir)
    if path is None and not text.lower().endswith(".urdf") and "/" not in text:
        names = example_robot_names()
        if text not in names:
            import difflib

            close = difflib.get_close_matches(text, names, n=3)
            hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
            raise ModelError(
                f"unknown robot {text[:80]!r}: not a URDF file and not an example-robot-data name; {hint}"
                f"the {len(names)} names: {', '.join(names)}"
            )
        path = example_robot_urdf(text)
        label = text
    elif path is None:
        beside = "" if base_dir is None else f", in {base_dir}"
        raise ModelError(
            f"URDF file not found: {text!r} (looked in the working directory{beside} and in tarek's urdf/)"
        )
    else:
        label = path.name
    model, _ = read_urdf(path)
    if joints is not None:
        unknown = [j for j in joints if not model.existJointName(j)]
        if unknown:
            names = [model.names[j] for j in range(1, model.njoints)]
            raise ModelError(f"no joint {', '.join(map(repr, unknown))} in {label}; joints: {', '.join(names)}")
        moving = set(joints)
        locked_joints = [
            *locked_joints,
            *(model.names[j] for j in range(1, model.njoints) if model.names[j] not in moving),
        ]
    if locked_joints:
        model = _lock(model, locked_joints, label, locked_positions or {})
    elif locked_positions:
        raise ModelError(f"locked positions given for {', '.join(locked_positions)}, but no joint is locked")
    for joint, inertia in _urdf_armature(path).items():
        if model.existJointName(joint):  # a locked joint's rotor does not move
            j = model.getJointId(joint)
            model.armature[model.joints[j].idx_v] = inertia
    return model, label


def continuous_joints(root) -> list[str]:
    """The names of the ``continuous`` joints of a parsed URDF (an ElementTree root)."""
    return [joint.get("name", "") for joint in root.iter("joint") if joint.get("type") == "continuous"]


def read_urdf(path: str | Path) -> tuple[pin.Model, str | None]:
    """Pinocchio's model of the URDF file ``path``, its ``continuous`` joints as revolute joints
    without position limits (-inf, +inf), and the XML text it was built from when that is not the
    file's own (``None``: the file as it is; else the text with those joints rewritten, which
    :func:`pinocchio.buildGeomFromUrdfString` takes for the same model). One ModelError if
    Pinocchio cannot read it (urdfdom's own message in it)."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    text: str | None = None
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        root = None  # Pinocchio's parser says what is wrong with it
    continuous = [] if root is None else continuous_joints(root)
    unlimited = []  # continuous joints without <limit>: no effort or speed limit either (inf, as Pinocchio's)
    if root is not None and continuous:
        for joint in root.iter("joint"):
            if joint.get("type") == "continuous":
                joint.set("type", "revolute")
                limit = joint.find("limit")
                if limit is None:  # urdfdom requires one on a revolute joint
                    limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
                    unlimited.append(joint.get("name", ""))
                limit.attrib.pop("lower", None)  # a continuous joint's lower/upper mean nothing (URDF spec)
                limit.attrib.pop("upper", None)
        text = ET.tostring(root, encoding="unicode")
    failure: Exception | None = None
    with _stderr_captured() as parser_messages:
        try:
            model = pin.buildModelFromUrdf(str(path)) if text is None else pin.buildModelFromXML(text)
        except Exception as exc:  # Pinocchio raises bare ValueError/RuntimeError on bad XML
            failure = exc
    if failure is not None:
        detail = _first_parser_message(parser_messages())
        raise ModelError(f"cannot read URDF {path}: {failure}" + (f" ({detail})" if detail else "")) from None
    for name in continuous:
        joint = model.joints[model.getJointId(name)]
        model.lowerPositionLimit[joint.idx_q] = -np.inf
        model.upperPositionLimit[joint.idx_q] = np.inf
        if name in unlimited:
            model.effortLimit[joint.idx_v] = model.velocityLimit[joint.idx_v] = np.inf
    return model, text


def mesh_file(filename: str, urdf: Path) -> Path | None:
    """The file a URDF's ``<mesh filename="...">`` names, found as Pinocchio finds it with the
    URDF's folder and its parents as package folders (what ``tarek animate`` gives it):
    ``package://NAME/PATH`` as ``FOLDER/NAME/PATH``, ``file://PATH`` and absolute paths as they are,
    a relative path below one of those folders; None if there is no such file."""
    folders = list(Path(urdf).resolve().parents)
    if filename.startswith("file://"):
        candidates = [Path(filename.removeprefix("file://"))]
    else:
        rest = filename.removeprefix("package://")
        candidates = [Path(rest)] if Path(rest).is_absolute() else [folder / rest for folder in folders]
    return next((c.resolve() for c in candidates if c.is_file()), None)


def copy_urdf(urdf: Path, folder: Path) -> Path:
    """Copy the URDF file ``urdf`` into ``folder`` (created) with the visual meshes it names that
    exist (into ``folder/meshes/``, their ``filename`` rewritten to ``meshes/NAME``, which Pinocchio
    finds with ``folder`` as a package folder); returns the copy. Collision meshes are not copied
    (neither the dynamics nor the animation read them) and keep their filename, as does a visual
    mesh that cannot be found (the animation says it is missing, as it would for the original)."""
    import xml.etree.ElementTree as ET

    folder.mkdir(parents=True, exist_ok=True)
    target = folder / urdf.name
    text = urdf.read_text(encoding="utf-8", errors="replace")
    try:
        tree = ET.ElementTree(ET.fromstring(text))
    except ET.ParseError:
        target.write_text(text)  # Pinocchio read it; ElementTree cannot: copied as it is, without meshes
        return target
    copied: dict[Path, str] = {}
    for mesh in (m for visual in tree.iter("visual") for m in visual.iter("mesh")):
        source = mesh_file(mesh.get("filename", ""), urdf)
        if source is None:
            continue
        if source not in copied:
            name, k = source.name, 1
            while name in copied.values():
                k += 1
                name = f"{source.stem}-{k}{source.suffix}"
            (folder / "meshes").mkdir(exist_ok=True)
            shutil.copyfile(source, folder / "meshes" / name)
            copied[source] = name
        mesh.set("filename", f"meshes/{copied[source]}")
    if copied:
        tree.write(target, encoding="unicode", xml_declaration=True)
    else:
        target.write_text(text)
    return target


def _urdf_armature(path: Path) -> dict[str, float]:
    """Rotor inertias (kg m^2) a URDF gives as ``<dynamics armature="...">`` (tarek writes them
    into identified.urdf; urdfdom reads only damping and friction). Pinocchio adds them to the
    mass matrix's diagonal in RNEA, CRBA and ABA, so plants and controllers include them."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return {}  # Pinocchio read it; a file ElementTree cannot parse has no armature for us
    out = {}
    for joint in root.iter("joint"):
        dynamics = joint.find("dynamics")
        value = None if dynamics is None else dynamics.get("armature")
        if value is not None:
            try:
                out[joint.get("name", "")] = float(value)
            except ValueError:
                raise ModelError(f"{path}: joint {joint.get('name')!r}: armature {value!r} is not a number") from None
            if out[joint.get("name", "")] < 0:
                raise ModelError(f"{path}: joint {joint.get('name')!r}: armature must be >= 0, got {value}")
    return out


def _lock(model: pin.Model, joints: Iterable[str], label: str, positions: Mapping[str, float]) -> pin.Model:
    ids = []
    for joint in joints:
        if not model.existJointName(joint):
            names = [model.names[j] for j in range(1, model.njoints)]
            raise ModelError(f"cannot lock joint {joint!r}: {label} has joints {', '.join(names)}")
        ids.append(model.getJointId(joint))
    reference = pin.neutral(model)
    for joint, value in positions.items():
        j = model.getJointId(joint) if model.existJointName(joint) else None
        if j is None or j not in ids:
            raise ModelError(f"a locked position is given for {joint!r}, which is not a locked joint of {label}")
        if model.joints[j].nq != 1:
            raise ModelError(f"joint {joint!r} has {model.joints[j].nq} position coordinates: lock it at neutral")
        reference[model.joints[j].idx_q] = float(value)
    return pin.buildReducedModel(model, ids, reference)
