"""An arm as a MuJoCo model: an MJCF read as is, or a URDF with its inertials kept exactly.

:func:`mujoco_model` gives the ``mujoco.MjModel`` of an MJCF ``.xml``, a URDF file or an
example-robot-data name (the same names and search as :func:`tarek.dynamics.urdf.load_urdf`).

A URDF goes through MuJoCo's own URDF parser (``MjSpec``), with what tarek's plant does with the
same file and nothing else:

- visual and collision geometry is removed before parsing (example-robot-data's meshes are
  ``package://`` paths MuJoCo cannot open, and tarek simulates no contacts): the bodies keep only
  their ``<inertial>``;
- the compiler settings that would change an inertial are fixed whatever a ``<mujoco>`` element
  of the URDF says: ``balanceinertia`` off, ``boundmass``/``boundinertia`` 0, no ``settotalmass``,
  no inertia from geometry; ``fusestatic`` on (bodies welded by fixed joints are merged into their
  parent, as Pinocchio merges them);
- bodies MuJoCo refuses (a point mass, a zero-mass moving body, a rotational inertia that is
  singular or breaks the triangle inequality: "mass and inertia of moving bodies must be larger
  than mjMINVAL") are compiled with a placeholder and then given their exact mass, centre of mass
  and inertia in the compiled model (the sum of the URDF links merged into that body, about its
  centre of mass, diagonalized into MuJoCo's principal axes); ``mj_setConst`` then recomputes
  what MuJoCo derives from them;
- the joints are as tarek's plant has them: no position limits (the plant lets a joint pass its
  range unless hard stops are configured), no damping or dry friction from ``<dynamics>`` (tarek's
  friction is the config's), and the rotor inertia of ``<dynamics armature="...">``, which tarek
  reads and MuJoCo's URDF parser does not; a ``<mimic>`` couples nothing (MuJoCo would make it an
  equality constraint, Pinocchio's parser and so tarek's plant ignore it).

An MJCF is MuJoCo's own description: it is compiled as written (its armature, damping, limits,
actuators, integrator and timestep stay); one that does not compile is a ModelError with
MuJoCo's message and the file. ``locked_joints`` are welded in both cases: the joint is removed
and its body fixed at the locked position (default: the joint's reference, 0 for a URDF), as
Pinocchio's ``buildReducedModel`` does.

The returned model is the one to simulate: values set after compiling (exact inertials, the URDF's
joints, :func:`apply_overrides`) are not in any XML, so compiled code gets this model as MuJoCo's
binary MJB (``mujoco.mj_saveModel(model, path, None)``, ``mj_loadModel`` in C), never by
re-reading the file.

:func:`match_joints` pairs the pipeline's joints with the model's by name (:class:`JointMap`);
:func:`apply_overrides` sets armature and damping of the matched joints after loading (the
config's ``plant.armature`` / ``plant.damping``, so that a sweep can vary them).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tarek.errors import ModelError

__all__ = ["JointMap", "mujoco_model", "match_joints", "apply_overrides", "resolve_model_path"]

#: The rotational inertia (kg m^2, isotropic) and mass (kg) a body MuJoCo would refuse is compiled
#: with before its exact values replace them; any value MuJoCo accepts would do.
_PLACEHOLDER_INERTIA = 1e-6
_PLACEHOLDER_MASS = 1e-3


def resolve_model_path(model: str | Path, base_dir: str | Path | None = None) -> Path:
    """The file of a MuJoCo plant's ``model``: an MJCF or URDF file (as given, relative to
    ``base_dir``, or among tarek's shipped ``urdf/``), or an example-robot-data name's URDF."""
    from tarek.dynamics.urdf import example_robot_names, example_robot_urdf, resolve_urdf

    text = str(model)
    path = resolve_urdf(text, base_dir)
    if path is not None:
        return path
    if "/" not in text and not text.lower().endswith((".xml", ".urdf", ".mjcf")) and text in example_robot_names():
        return example_robot_urdf(text)
    raise ModelError(
        f"MuJoCo model not found: {text!r} (an MJCF .xml or a URDF file, looked for in the working directory, "
        "the config's folder and tarek's urdf/, or an example-robot-data name)"
    )


def mujoco_model(
    model: str | Path,
    *,
    locked_joints: Sequence[str] = (),
    locked_positions: Mapping[str, float] | None = None,
    base_dir: str | Path | None = None,
):
    """The ``mujoco.MjModel`` of an MJCF, a URDF or an example-robot-data name (module docstring).

    ``locked_joints`` are welded at ``locked_positions`` (rad or m by joint name; default the
    joint's reference position)."""
    import mujoco

    path = resolve_model_path(model, base_dir)
    urdf = _is_urdf(path)
    try:
        if urdf:
            spec = mujoco.MjSpec.from_string(_urdf_without_geometry(path))
        else:
            spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo's parser raises ValueError with its message
        raise ModelError(f"MuJoCo cannot read {path}: {_message(exc)}") from None
    if urdf:
        _exact_inertial_settings(spec)
        for equality in list(spec.equalities):  # a URDF's <mimic>: Pinocchio's URDF parser ignores it
            spec.delete(equality)
    _lock(spec, locked_joints, dict(locked_positions or {}), path)
    exact = _placeholders(spec) if urdf else {}
    try:
        compiled = spec.compile()
    except Exception as exc:
        raise ModelError(f"MuJoCo cannot compile {path}: {_message(exc)}") from None
    if urdf:
        _urdf_joints(compiled, path)
    for body, (mass, com, inertia) in exact.items():
        _set_inertial(compiled, mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_BODY, body), mass, com, inertia)
    mujoco.mj_setConst(compiled, mujoco.MjData(compiled))
    return compiled


def _is_urdf(path: Path) -> bool:
    if path.suffix.lower() == ".urdf":
        return True
    try:
        for _, element in ET.iterparse(path, events=("start",)):
            return element.tag == "robot"
    except (ET.ParseError, OSError):
        return False  # MuJoCo's parser gives the message
    return False


def _message(exc: Exception) -> str:
    """MuJoCo's error text in one line ("Error: ...", "Element name ..., line ..." joined)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return "; ".join(line.removeprefix("Error: ") for line in lines) or type(exc).__name__


def _urdf_without_geometry(path: Path) -> str:
    """The URDF's text without ``<visual>`` and ``<collision>``: MuJoCo would try to open their
    meshes (``package://`` paths it cannot resolve) and tarek's plant has no contacts."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"MuJoCo cannot read {path}: {exc}") from None
    for link in root.iter("link"):
        for child in [c for c in link if c.tag in ("visual", "collision")]:
            link.remove(child)
    return ET.tostring(root, encoding="unicode")


def _exact_inertial_settings(spec) -> None:
    """Compiler settings that keep every inertial as written (a ``<mujoco>`` element of the URDF
    may have asked otherwise)."""
    compiler = spec.compiler
    compiler.balanceinertia = False
    compiler.boundmass = 0.0
    compiler.boundinertia = 0.0
    compiler.settotalmass = -1.0
    compiler.fusestatic = True
    compiler.discardvisual = True


def _urdf_joints(model, path: Path) -> None:
    """The joints as tarek's plant has them (module docstring): unlimited, no damping or dry
    friction, the URDF's armature."""
    import mujoco

    from tarek.dynamics.urdf import _urdf_armature

    model.jnt_limited[:] = 0
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    for joint, inertia in _urdf_armature(path).items():
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if j >= 0:  # a locked joint's rotor does not move
            model.dof_armature[model.jnt_dofadr[j]] = inertia


# --------------------------------------------------------------------------- locked joints
def _lock(spec, joints: Sequence[str], positions: dict[str, float], path: Path) -> None:
    import mujoco

    by_name = {j.name: j for j in spec.joints}
    unknown = [j for j in [*joints, *positions] if j not in by_name]
    if unknown:
        raise ModelError(
            f"cannot lock {', '.join(map(repr, dict.fromkeys(unknown)))}: {path.name} has joints "
            f"{', '.join(by_name) or '(none)'}"
        )
    stray = [j for j in positions if j not in joints]
    if stray:
        raise ModelError(f"a locked position is given for {', '.join(map(repr, stray))}, which is not locked")
    for name in joints:
        joint = by_name[name]
        kind = joint.type
        if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ModelError(f"cannot lock joint {name!r} of {path.name}: only hinge and slide joints can be locked")
        body = joint.parent
        reference = float(joint.ref)  # in the MJCF's angle unit: degrees unless <compiler angle="radian">
        if kind == mujoco.mjtJoint.mjJNT_HINGE and spec.compiler.degree:
            reference = np.deg2rad(reference)
        offset = float(positions.get(name, reference)) - reference
        if offset != 0.0:
            _move_body(spec, body, joint, offset)
        for actuator in [a for a in spec.actuators if a.target == name]:
            spec.delete(actuator)
        spec.delete(joint)


def _move_body(spec, body, joint, offset: float) -> None:
    """Fix ``body`` where ``joint`` at ``offset`` from its reference puts it: pose X T(p) R(a, offset) T(-p)
    for a hinge at p about a, X T(offset a) for a slide (a and p in the body's frame)."""
    import mujoco

    quat = np.array(body.quat, dtype=float)
    if body.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
        quat = np.array(spec.resolve_orientation(spec.compiler.degree, spec.compiler.eulerseq, body.alt), dtype=float)
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    rotation = _quat_matrix(quat)
    axis = np.array(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    where = np.array(joint.pos, dtype=float)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.array(body.pos, dtype=float) + rotation @ (offset * axis)
        body.quat = quat
        return
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, axis, offset)
    turned = _quat_matrix(turn)
    body.pos = np.array(body.pos, dtype=float) + rotation @ (where - turned @ where)
    result = np.zeros(4)
    mujoco.mju_mulQuat(result, quat, turn)
    body.quat = result


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    import mujoco

    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float) / np.linalg.norm(quat))
    return out.reshape(3, 3)


# --------------------------------------------------------------------------- exact inertials
def _body_inertial(body) -> tuple[float, np.ndarray, np.ndarray]:
    """A spec body's mass, centre of mass and rotational inertia about it, in the body's frame."""
    if not body.explicitinertial:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    full = np.array(body.fullinertia, dtype=float)
    if np.isnan(full[0]):
        tensor = np.diag(np.array(body.inertia, dtype=float))
    else:
        xx, yy, zz, xy, xz, yz = full
        tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    rotation = _quat_matrix(np.array(body.iquat, dtype=float))
    return float(body.mass), np.array(body.ipos, dtype=float), rotation @ tensor @ rotation.T


def _accepted(mass: float, tensor: np.ndarray) -> bool:
    """Whether MuJoCo compiles this inertial unchanged: principal moments clearly above mjMINVAL
    and the triangle inequality with a margin."""
    if mass <= 1e-9:
        return False
    moments = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
    if moments.min() <= 1e-10 * max(1.0, moments.max()):
        return False
    a, b, c = sorted(moments)
    return a + b >= c * (1.0 + 1e-9)


def _placeholders(spec) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Replace the inertials MuJoCo would refuse by placeholders; returns, for every compiled
    body that received one, its exact mass, centre of mass and inertia about it (body frame),
    summed over the spec bodies fusestatic merges into it."""
    groups: dict[str, list[tuple[Any, np.ndarray, np.ndarray]]] = {}
    for body in spec.bodies[1:]:
        rotation, position, root = np.eye(3), np.zeros(3), body
        while root.first_joint() is None and root.parent.name != spec.worldbody.name:
            local = _quat_matrix(np.array(root.quat, dtype=float))
            position = local @ position + np.array(root.pos, dtype=float)
            rotation = local @ rotation
            root = root.parent
        if root.first_joint() is None:  # welded to the world: static, its inertia is no dynamics
            mass, _, tensor = _body_inertial(body)
            if body.explicitinertial and not _accepted(max(mass, 1.0), tensor):
                body.fullinertia = np.array([_PLACEHOLDER_INERTIA] * 3 + [0.0] * 3)
            continue
        groups.setdefault(root.name, []).append((body, rotation, position))
    exact = {}
    for root, members in groups.items():
        inertials = [(_body_inertial(b), r, p) for b, r, p in members]
        refused = [
            b for (b, _, _), ((m, _, tensor), _, _) in zip(members, inertials, strict=True) if not _accepted(m, tensor)
        ]
        if not refused:
            continue
        mass = sum(m for (m, _, _), _, _ in inertials)
        com = sum((m * (r @ c + p) for (m, c, _), r, p in inertials), np.zeros(3)) / mass if mass > 0 else np.zeros(3)
        tensor = np.zeros((3, 3))
        for (m, c, inertia), r, p in inertials:
            d = r @ c + p - com
            tensor += r @ inertia @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        exact[root] = (mass, com, tensor)
        for body in refused:
            if not body.explicitinertial:
                body.explicitinertial = True
                body.ipos = np.zeros(3)
                body.iquat = np.array([1.0, 0.0, 0.0, 0.0])
            if body.mass <= 1e-9:
                body.mass = _PLACEHOLDER_MASS
            body.fullinertia = np.array([_PLACEHOLDER_INERTIA] * 3 + [0.0] * 3)
    return exact


def _set_inertial(model, body: int, mass: float, com: np.ndarray, tensor: np.ndarray) -> None:
    """Give a compiled body this mass, centre of mass and inertia (body frame) in MuJoCo's form:
    principal moments and the quaternion of their axes."""
    import mujoco

    moments, axes = np.linalg.eigh(0.5 * (tensor + tensor.T))
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.reshape(-1))
    model.body_mass[body] = mass
    model.body_ipos[body] = com
    model.body_iquat[body] = quat
    model.body_inertia[body] = np.maximum(moments, 0.0)  # a point mass: exactly 0, not -1e-20


# --------------------------------------------------------------------------- joints
@dataclass(frozen=True)
class JointMap:
    """Where each of the pipeline's joints is in a MuJoCo model, in the pipeline's order.

    ``qpos`` and ``dof`` are the joints' addresses in ``qpos`` and in ``qvel``/``qfrc_*``.
    ``actuator`` is the index of the joint's motor (``ctrl[actuator] = tau / (gear * gain)``) or
    ``None`` for every joint when the model has no actuators (the torque goes to
    ``qfrc_applied[dof]``)."""

    names: tuple[str, ...]
    qpos: tuple[int, ...]
    dof: tuple[int, ...]
    actuator: tuple[int, ...] | None = None
    gear: tuple[float, ...] | None = None
    gain: tuple[float, ...] | None = None

    @property
    def n(self) -> int:
        return len(self.names)


def _joint_kind(model, j: int) -> str:
    import mujoco

    return {
        mujoco.mjtJoint.mjJNT_FREE: "free",
        mujoco.mjtJoint.mjJNT_BALL: "ball",
        mujoco.mjtJoint.mjJNT_SLIDE: "slide",
        mujoco.mjtJoint.mjJNT_HINGE: "hinge",
    }[int(model.jnt_type[j])]


def match_joints(model, joint_names: Sequence[str], locked_joints: Sequence[str] = ()) -> JointMap:
    """Pair the pipeline's joints (``joint_names``, in the pipeline's order) with the MuJoCo
    model's by name. Every joint of the model must be a hinge or slide driven by the pipeline;
    ``locked_joints`` must have been welded by :func:`mujoco_model` (a model that still moves one
    is refused, saying so). With actuators, each pipeline joint needs exactly one torque motor."""
    import mujoco

    names = list(joint_names)
    locked = list(locked_joints)
    model_joints = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}" for j in range(model.njnt)]
    both = (
        f"pipeline joints: {', '.join(names) or '(none)'}; MuJoCo model joints: {', '.join(model_joints) or '(none)'}"
    )
    problems = []
    kinds = [_joint_kind(model, j) for j in range(model.njnt)]
    odd = [f"{n} ({kind})" for n, kind in zip(model_joints, kinds, strict=True) if kind in ("free", "ball")]
    if odd:
        problems.append(f"the model has {', '.join(odd)} joints, tarek drives only hinge and slide joints")
    still_free = [n for n in model_joints if n in locked]
    if still_free:
        problems.append(
            f"locked joint(s) {', '.join(still_free)} still move in the model (load it with mujoco_model(..., "
            "locked_joints=...) to weld them)"
        )
    missing = [n for n in names if n not in model_joints]
    if missing:
        problems.append(f"missing in the MuJoCo model: {', '.join(missing)}")
    extra = [
        n
        for n, kind in zip(model_joints, kinds, strict=True)
        if n not in names and n not in locked and kind not in ("free", "ball")
    ]
    if extra:
        problems.append(f"not driven by the pipeline: {', '.join(extra)} (lock them with locked_joints: or drive them)")
    if not problems and len(names) != len(model_joints):
        problems.append(f"{len(names)} pipeline joints for {len(model_joints)} model joints")
    if problems:
        raise ModelError(f"the MuJoCo model's joints do not match the pipeline's: {'; '.join(problems)} ({both})")
    ids = [model_joints.index(n) for n in names]
    qpos = tuple(int(model.jnt_qposadr[j]) for j in ids)
    dof = tuple(int(model.jnt_dofadr[j]) for j in ids)
    if model.nu == 0:
        return JointMap(tuple(names), qpos, dof)
    actuators, gears, gains = _motors(model, ids, names)
    return JointMap(tuple(names), qpos, dof, actuators, gears, gains)


def _motors(model, ids: list[int], names: list[str]) -> tuple[tuple[int, ...], tuple[float, ...], tuple[float, ...]]:
    import mujoco

    on_joint: dict[int, list[int]] = {}
    problems = []
    for a in range(model.nu):
        label = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            problems.append(f"actuator {label!r} does not act on a joint")
            continue
        if model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE:
            problems.append(f"actuator {label!r} is a position or velocity servo (it has a bias term)")
        elif model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED or model.actuator_dyntype[a] != 0:
            problems.append(f"actuator {label!r} is not a torque motor (gain not fixed, or activation dynamics)")
        elif model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0] == 0:
            problems.append(f"actuator {label!r} has gear or gain 0")
        on_joint.setdefault(int(model.actuator_trnid[a, 0]), []).append(a)
    for j, name in zip(ids, names, strict=True):
        count = len(on_joint.get(j, []))
        if count != 1:
            problems.append(f"joint {name!r} has {count} actuators, tarek needs one motor per joint")
    if problems:
        raise ModelError(
            "the MuJoCo model's actuators cannot take tarek's torques: "
            + "; ".join(problems)
            + " (give every driven joint one <motor joint=... gear=...>, or remove all actuators to apply the "
            "torques as generalized forces)"
        )
    actuators = tuple(on_joint[j][0] for j in ids)
    return (
        actuators,
        tuple(float(model.actuator_gear[a, 0]) for a in actuators),
        tuple(float(model.actuator_gainprm[a, 0]) for a in actuators),
    )


def apply_overrides(model, joints: JointMap, *, armature=None, damping=None):
    """Set the rotor inertia (kg m^2 or kg) and viscous damping (N m s/rad or N s/m) of the
    matched joints: ``None`` keeps the model's, a number (or a list of one) sets every joint, a
    sequence one per pipeline joint. Changes ``model`` in place, recomputes MuJoCo's derived constants and
    returns it."""
    import mujoco

    for label, values, field in (("armature", armature, model.dof_armature), ("damping", damping, model.dof_damping)):
        if values is None:
            continue
        array = np.asarray(values, dtype=float).reshape(-1)
        if array.size == 1:
            array = np.full(joints.n, array[0])
        if array.shape != (joints.n,):
            raise ModelError(f"{label} must be one number or {joints.n} (one per joint: {', '.join(joints.names)})")
        if not np.all(np.isfinite(array)) or np.any(array < 0):
            raise ModelError(f"{label} must be finite and >= 0, got {array.tolist()}")
        field[list(joints.dof)] = array
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model
