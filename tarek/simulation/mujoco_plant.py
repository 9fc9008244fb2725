"""MuJoCo as the plant: tarek's pipeline against a simulator tarek did not write.

:class:`MujocoPlant` stands wherever a :class:`~tarek.simulation.plant.Plant` does
(``Experiment(plant, pipeline, duration)``, :func:`~tarek.simulation.simulate.simulate`). The
pipeline is designed and runs on the config's ``robot:`` (a Pinocchio model) as always; only the
plant changes. Its joints are matched by name to the MuJoCo model's
(:func:`tarek.dynamics.mujoco_model.match_joints`).

One plant step is one ``mj_step`` of the model's ``timestep`` (= ``dt``; the model's own when
``keep_timestep``) with the model's integrator (or ``integrator``); the torque is held over the
control period (zero-order hold), as with the Pinocchio plant:

* the torque: clipped to ``torque_limit`` (when given) and then given to the joint's ``motor``
  actuator as ``ctrl = tau / (gear gain)`` (MuJoCo then applies its own ``ctrlrange`` and
  ``forcerange``: how often and by how much is reported, :meth:`MujocoPlant.clipping_warnings`),
  or, in a model without actuators, added to ``qfrc_applied``. Position or velocity servos (an
  actuator with a bias or with dynamics) are refused: tarek's controllers command torques;
* a disturbance event: its torque added to ``qfrc_applied`` (after the actuators' limits);
* a payload event: the link's body gets the point mass (mass, centre of mass and inertia
  recombined, :func:`payload_body`) at the event's plant step, and ``mj_setConst`` recomputes
  what MuJoCo derives from them;
* a locked joint (``locked_joints``): welded by :func:`~tarek.dynamics.mujoco_model.mujoco_model`
  (the joint removed, its body fixed at the locked position), exactly as Pinocchio's reduced model;
* a step MuJoCo finds unstable (``mjWARN_BADQACC``, ``BADQVEL``, ``BADQPOS``, after which it
  would reset the data and go on): the run ends there as diverged, the steps so far kept.

The closed loop runs as one compiled call (``codegen/c/mujoco.c`` under the driver of the
Pinocchio plant, linked against the ``mujoco`` wheel's ``libmujoco``): ``backend="compiled"``.
``backend="python"`` steps the same pipeline from Python and the plant through MuJoCo's Python
bindings (the same operations in the same order: the tests check the two runs equal), for
debugging.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tarek.blocks.layout import Layout, Slot
from tarek.dynamics.model import RobotModel
from tarek.errors import BuildError, ModelError
from tarek.simulation.plant import DisturbanceEvent, PayloadEvent, change_steps, event_active

__all__ = [
    "MujocoPlant",
    "MujocoLoop",
    "INTEGRATORS",
    "mujoco_library",
    "payload_body",
]

#: MuJoCo's integrators by the names a config gives
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: the values of one body a payload changes: mass, ipos (3), iquat (4), inertia (3)
BODY_VALUES = 11
BACKENDS = ("compiled", "python")


def mujoco_library() -> tuple[Path, Path, str]:
    """The ``mujoco`` wheel's folder, its C headers' folder and its library's file name."""
    import mujoco

    folder = Path(mujoco.__file__).parent
    names = sorted(p.name for p in folder.glob("libmujoco.so*"))
    if not names:
        raise BuildError(f"the mujoco package in {folder} ships no libmujoco.so: install mujoco>=3.2,<4")
    return folder, folder / "include", names[-1]


def parameter_layout(n: int) -> Layout:
    """The MuJoCo plant's parameters (``plant_p`` of the driver's segments)."""
    return Layout(
        "mujoco_parameters",
        [Slot("torque_limit", n, "N.m", "symmetric limit of the torque given to MuJoCo (inf: none)")],
    )


def payload_body(mass: float, ipos, iquat, inertia, added: float, position) -> np.ndarray:
    """A MuJoCo body's (mass, ipos, iquat, inertia) with a point mass ``added`` (kg) at
    ``position`` (m, body frame; ``None``: its centre of mass): the body values of
    :data:`BODY_VALUES`, the inertia about the new centre of mass as principal moments and axes."""
    import mujoco

    ipos = np.asarray(ipos, float)
    p = ipos if position is None else np.asarray(position, float)
    total = mass + added
    if not total > 0:
        raise ModelError(f"a payload of {added} kg leaves a body of mass {total} kg")
    com = (mass * ipos + added * p) / total
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(iquat, float))
    R = rotation.reshape(3, 3)

    def shifted(m, r):  # a point mass's inertia about com
        d = r - com
        return m * (d @ d * np.eye(3) - np.outer(d, d))

    full = R @ np.diag(inertia) @ R.T + shifted(mass, ipos) + shifted(added, p)
    moments, axes = np.linalg.eigh(full)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    return np.concatenate([[total], com, quat, np.maximum(moments, 0.0)])


class MujocoPlant:
    """The MuJoCo model at ``model_path`` (MJCF or URDF) as the plant of ``robot``'s pipeline.

    ``robot``: the pipeline's arm (its joint names are matched in the MuJoCo model). ``dt``: the
    plant step (s), written into the model's ``timestep`` (``keep_timestep=True``: the model's own,
    and ``dt`` may be ``None``). ``integrator``: one of :data:`INTEGRATORS` (``None``: the model's).
    ``torque_limit``: N m per joint, clipped before MuJoCo applies the torque (its own ctrlrange
    and forcerange act after). ``locked_joints``: joints of the MuJoCo model the pipeline does not
    drive, welded at ``locked_positions`` (rad or m by name; default the joint's reference, 0 for a
    URDF, as the pipeline's locked joints). ``armature`` (kg m^2) and ``damping`` (N m s/rad): the
    driven joints' rotor inertia and viscous damping set after loading, one number or one per joint
    (:func:`~tarek.dynamics.mujoco_model.apply_overrides`; ``None``: the model's). ``backend``: see
    the module docstring.
    """

    def __init__(
        self,
        model_path: str | Path,
        robot: RobotModel,
        dt: float | None = None,
        payloads: Sequence[PayloadEvent] = (),
        disturbances: Sequence[DisturbanceEvent] = (),
        backend: str = "compiled",
        *,
        integrator: str | None = None,
        keep_timestep: bool = False,
        torque_limit=None,
        locked_joints: Sequence[str] = (),
        locked_positions: Mapping[str, float] | None = None,
        armature=None,
        damping=None,
    ):
        import mujoco

        from tarek.dynamics.mujoco_model import apply_overrides, match_joints, mujoco_model

        if backend not in BACKENDS:
            raise ModelError(f"a MuJoCo plant's backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        self.model_path = Path(model_path)
        #: what steps it (a summary's ``plant_engine``)
        self.engine = f"mujoco: {self.model_path.name}"
        self.robot = robot
        self.n = robot.n
        self.backend = backend
        self.model = model = mujoco_model(
            self.model_path, locked_joints=locked_joints, locked_positions=locked_positions
        )
        self.joints = joints = match_joints(model, list(robot.joint_names), list(locked_joints))
        if armature is not None or damping is not None:
            apply_overrides(model, joints, armature=armature, damping=damping)
        if keep_timestep:
            self.dt = float(model.opt.timestep)
        elif dt is None:
            raise TypeError("MujocoPlant() needs dt, its step (s), or keep_timestep=True")
        else:
            self.dt = float(dt)
            model.opt.timestep = self.dt
        if integrator is not None:
            if integrator not in INTEGRATORS:
                raise ModelError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
            model.opt.integrator = {
                "Euler": mujoco.mjtIntegrator.mjINT_EULER,
                "RK4": mujoco.mjtIntegrator.mjINT_RK4,
                "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
            }[integrator]
        self.integrator = mujoco.mjtIntegrator(model.opt.integrator).name.removeprefix("mjINT_")
        if joints.actuator is None:  # no actuators: the torque goes to qfrc_applied
            self.actuator = np.full(self.n, -1, dtype=np.int64)
            self.ctrl_scale = np.zeros(self.n)
        else:
            self.actuator = np.asarray(joints.actuator, dtype=np.int64)
            self.ctrl_scale = 1.0 / (np.asarray(joints.gear, float) * np.asarray(joints.gain, float))
        self.qpos = np.asarray(joints.qpos, dtype=np.int64)
        self.dof = np.asarray(joints.dof, dtype=np.int64)
        self.torque_limit = (
            None if torque_limit is None else np.broadcast_to(np.asarray(torque_limit, float), (self.n,)).copy()
        )
        self.parameter_layout = parameter_layout(self.n)
        #: MuJoCo's own joint limits act (the model's range and limited): tarek's hard stops do not
        self.hard_stops = False
        self.stopped = np.zeros(self.n, dtype=bool)
        self._payloads, self._disturbances = list(payloads), list(disturbances)
        self._bodies = self._payload_bodies()
        #: the payload bodies as the model has them (a run's payloads change the model and restore them)
        self._unloaded = {
            b: (
                float(model.body_mass[b]),
                model.body_ipos[b].copy(),
                model.body_iquat[b].copy(),
                model.body_inertia[b].copy(),
            )
            for b in self._bodies
        }
        self.change_steps = change_steps([*self._payloads, *self._disturbances], self.dt)

    # ------------------------------------------------------------------ the model's side
    def _payload_bodies(self) -> list[int]:
        """The MuJoCo bodies payload events change, each once."""
        bodies: list[int] = []
        for e in self._payloads:
            body = int(self.model.jnt_bodyid[self._joint_of(e)])
            if body not in bodies:
                bodies.append(body)
        return bodies

    def _joint_of(self, event: PayloadEvent) -> int:
        """The MuJoCo joint moving a payload's link (a joint or link name, or a 1-based index)."""
        import mujoco

        name = self.robot.joint_names[self.robot.joint_id(event.link) - 1]
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The event segments: first plant step, the payload bodies' values (rows of
        :data:`BODY_VALUES` per body) and the disturbance torque of each, in time order."""
        rows, disturbances = [], []
        for step in self.change_steps:
            values = dict(self._unloaded)
            for e in self._payloads:
                if event_active(e, step, self.dt):
                    b = int(self.model.jnt_bodyid[self._joint_of(e)])
                    body = payload_body(*values[b], e.mass, self._payload_position(e))
                    values[b] = (float(body[0]), body[1:4], body[4:8], body[8:11])
            row = [np.concatenate([[mass], ipos, iquat, inertia]) for mass, ipos, iquat, inertia in values.values()]
            rows.append(np.concatenate(row) if row else np.zeros(1))
            disturbance = np.zeros(self.n)
            for d in self._disturbances:
                if event_active(d, step, self.dt):
                    disturbance = np.asarray(d.torque, float) + disturbance
            disturbances.append(disturbance)
        return np.array(self.change_steps, dtype=np.int64), np.array(rows), np.array(disturbances)

    def _payload_position(self, event: PayloadEvent) -> np.ndarray | None:
        """A payload's position in its MuJoCo body's frame: given in the joint's frame (as for
        tarek's plant), so shifted by where the joint sits in the body (``jnt_pos``; 0 for a URDF)."""
        if event.position is None:
            return None
        return self.model.jnt_pos[self._joint_of(event)] + np.asarray(event.position, float)

    def restore(self) -> None:
        """Give the payload bodies back their values without payload (after a run)."""
        import mujoco

        m = self.model
        for b, (mass, ipos, iquat, inertia) in self._unloaded.items():
            m.body_mass[b], m.body_ipos[b], m.body_iquat[b], m.body_inertia[b] = mass, ipos, iquat, inertia
        if self._unloaded:
            mujoco.mj_setConst(m, mujoco.MjData(m))

    def step_parameters(self) -> np.ndarray:
        """The plant's parameters (:func:`parameter_layout`)."""
        limit = np.full(self.n, np.inf) if self.torque_limit is None else self.torque_limit
        return self.parameter_layout.pack({"torque_limit": limit})

    @property
    def structure(self) -> tuple:
        """What the compiled loop's code depends on besides the pipeline: the MuJoCo version and
        how many bodies payloads change (the model itself is an input of the run)."""
        import mujoco

        return ("mujoco", mujoco.mj_versionString(), len(self._bodies))

    # ------------------------------------------------------------------ stepping
    def new_run(self) -> MujocoRun:
        """A run's MuJoCo state: its data, a scratch data for mj_setConst and the clipping counts."""
        return MujocoRun(self)

    def loop_engine(self) -> _Engine:
        """What the compiled loop needs of this plant (:func:`tarek.codegen.sources.loop_sources`)."""
        return _Engine(self)

    def stepper(self, backend: str | None = None) -> MujocoStep:
        """The Python path's plant steps (MuJoCo's bindings), one run's state each."""
        return MujocoStep(self)


class MujocoRun:
    """One run's MuJoCo state: ``data``, a ``scratch`` data for ``mj_setConst``, the payload
    segment applied last and how often and by how much MuJoCo clipped each joint's torque."""

    def __init__(self, plant: MujocoPlant):
        import mujoco

        self.plant = plant
        self.data = mujoco.MjData(plant.model)
        self.scratch = mujoco.MjData(plant.model)
        self.clipped_steps = np.zeros(plant.n)
        self.clipped_max = np.zeros(plant.n)
        self.warning = -1
        self.warning_step = -1

    def warnings(self) -> list[str]:
        """What MuJoCo clipped (its ctrlrange and forcerange) and why it stopped, as summary warnings."""
        import mujoco

        lines = []
        names = self.plant.robot.joint_names
        for i in np.flatnonzero(self.clipped_steps):
            lines.append(
                f"MuJoCo clipped joint {names[i]}'s torque (the model's ctrlrange or forcerange) in "
                f"{int(self.clipped_steps[i])} plant steps, by up to {self.clipped_max[i]:.4g} N m"
            )
        if self.warning >= 0:
            lines.append(
                f"MuJoCo found its step unstable at t = {self.warning_step * self.plant.dt:.6g} s "
                f"({mujoco.mjtWarning(self.warning).name}: {mujoco.mju_warningText(self.warning, 0)})"
            )
        return lines


_UNSTABLE = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


class MujocoStep:
    """The Python path: ``advance(q, v, tau, first_step, steps) -> (q, v)`` through MuJoCo's
    bindings, the operations of ``c/mujoco.c`` in its order. A fresh run at ``first_step == 0``;
    :meth:`finish` ends it."""

    def __init__(self, plant: MujocoPlant):
        self.plant = plant
        self.starts, self.bodies, self.disturbances = plant.segments()
        self.limit = plant.step_parameters()[plant.parameter_layout.slice("torque_limit")]
        self.run = plant.new_run()
        self._segment = 0
        self._applied = -1

    def _apply_segment(self, segment: int) -> None:
        import mujoco

        p, m = self.plant, self.plant.model
        row = self.bodies[segment]
        for k, b in enumerate(p._bodies):
            values = row[k * BODY_VALUES : (k + 1) * BODY_VALUES]
            m.body_mass[b] = values[0]
            m.body_ipos[b] = values[1:4]
            m.body_iquat[b] = values[4:8]
            m.body_inertia[b] = values[8:11]
        if p._bodies:
            mujoco.mj_setConst(m, self.run.scratch)
        self._applied = segment

    def finish(self) -> MujocoRun:
        """The run's MuJoCo state; the model's payload bodies restored."""
        self.plant.restore()
        return self.run

    def __call__(self, q, v, tau, first_step: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        import mujoco

        p, m = self.plant, self.plant.model
        d = self.run.data
        if first_step == 0:
            mujoco.mj_resetData(m, d)
            self.run = p.new_run()
            d = self.run.data
            self._segment, self._applied = 0, -1
        tau = np.asarray(tau, float)
        d.qpos[p.qpos] = q
        d.qvel[p.dof] = v
        applied = np.where(tau > self.limit, self.limit, np.where(tau < -self.limit, -self.limit, tau))
        motors = p.actuator >= 0
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda message: None)  # tarek reports instability as a status
        try:
            for step in range(first_step, first_step + steps):
                segment = self._segment
                while segment + 1 < len(self.starts) and self.starts[segment + 1] <= step:
                    segment += 1
                while segment > 0 and self.starts[segment] > step:
                    segment -= 1
                self._segment = segment
                if segment != self._applied:
                    self._apply_segment(segment)
                disturbance = self.disturbances[segment]
                d.ctrl[p.actuator[motors]] = applied[motors] * p.ctrl_scale[motors]
                d.qfrc_applied[p.dof] = np.where(motors, disturbance, applied + disturbance)
                mujoco.mj_step(m, d)
                for name in _UNSTABLE:
                    w = int(getattr(mujoco.mjtWarning, name))
                    if d.warning[w].number > 0:
                        self.run.warning, self.run.warning_step = w, step
                        return np.full(p.n, np.nan), np.full(p.n, np.nan)
                excess = np.abs(d.qfrc_actuator[p.dof] - applied)
                clipped = motors & (excess > 1e-9 * (1.0 + np.abs(applied)))
                self.run.clipped_steps += clipped
                self.run.clipped_max = np.where(clipped, np.maximum(self.run.clipped_max, excess), self.run.clipped_max)
        finally:
            mujoco.set_mju_user_warning(previous)
        return d.qpos[p.qpos].copy(), d.qvel[p.dof].copy()


class MujocoLoop:
    """The compiled closed loop of ``pipeline`` and a :class:`MujocoPlant`: the driver of the
    Pinocchio plant (``c/driver.c``) with ``c/mujoco.c`` as its plant, linked against the wheel's
    libmujoco; built once per pipeline code and MuJoCo version (the model is an input of the run)."""

    def __init__(self, pipeline, plant: MujocoPlant):
        from tarek.codegen.loop import ClosedLoop

        self._closed = ClosedLoop(pipeline, plant, engine=_Engine(plant))
        self.build_time_s = self._closed.build_time_s

    @property
    def engine_run(self) -> MujocoRun | None:
        """The MuJoCo state of the last run (its clipping counts and warning)."""
        return self._closed.engine_run

    def run(self, *args, **kwargs):
        return self._closed.run(*args, **kwargs)


def _c_pointer(array: np.ndarray) -> int | None:
    return array.ctypes.data if array.size else None


class _Engine:
    """What :class:`~tarek.codegen.loop.ClosedLoop` needs to build and run a MuJoCo loop."""

    c_file = "mujoco.c"

    def __init__(self, plant: MujocoPlant):
        self.plant = plant

    def flags(self) -> list[str]:
        """The compiler's extra flags: the wheel's headers and libmujoco."""
        folder, include, library = mujoco_library()
        return [f"-I{include}", f"-L{folder}", f"-l:{library}", f"-Wl,-rpath,{folder}"]

    @property
    def n_parameters(self) -> int:
        """The size of a segment's row of body values (TAREK_NPI; at least 1)."""
        return max(1, BODY_VALUES * len(self.plant._bodies))

    def header(self) -> str:
        import mujoco

        lines = [
            f"/* MuJoCo {mujoco.mj_versionString()} (the wheel's headers and libmujoco) */",
            f"#define TAREK_MUJOCO_BODY_VALUES {BODY_VALUES}",
            MUJOCO_STRUCT.c_typedef(),
            "int tarek_run(tarek_run_args *a);",
        ]
        return "\n".join(lines)

    def arguments(self) -> tuple[Any, list]:
        """The C ``tarek_mujoco`` of a fresh run and what it points into."""
        plant = self.plant
        run = plant.new_run()
        arrays = [
            np.ascontiguousarray(a, dtype=np.int64) for a in (plant.qpos, plant.dof, plant.actuator, plant._bodies)
        ]
        scale = np.ascontiguousarray(plant.ctrl_scale)
        struct = _MujocoStruct(
            model=plant.model._address,
            data=run.data._address,
            scratch=run.scratch._address,
            qpos=arrays[0].ctypes.data,
            dof=arrays[1].ctypes.data,
            actuator=arrays[2].ctypes.data,
            ctrl_scale=scale.ctypes.data,
            n_bodies=len(plant._bodies),
            bodies=_c_pointer(arrays[3]),
            clipped_steps=run.clipped_steps.ctypes.data,
            clipped_max=run.clipped_max.ctypes.data,
            applied_segment=-1,
            warning=-1,
            warning_step=-1,
        )
        return struct, [run, scale, *arrays]

    def finish(self, struct, keep: list) -> MujocoRun:
        run = keep[0]
        run.warning, run.warning_step = int(struct.warning), int(struct.warning_step)
        self.plant.restore()
        return run


def _struct():
    from tarek.codegen.emit import CStruct

    return CStruct(
        "tarek_mujoco",
        (
            ("model", "void *", "the mjModel (payload events change its body inertias)"),
            ("data", "void *", "the run's mjData"),
            ("scratch", "void *", "an mjData mj_setConst may use"),
            ("qpos", "const long long *", "qpos address of each joint (TAREK_N)"),
            ("dof", "const long long *", "dof address of each joint"),
            ("actuator", "const long long *", "motor of each joint; -1: the torque goes to qfrc_applied"),
            ("ctrl_scale", "const double *", "ctrl per N m of each joint's motor: 1 / (gear gain)"),
            ("n_bodies", "int", "bodies payload events change"),
            ("bodies", "const long long *", "their ids; a segment's row has TAREK_MUJOCO_BODY_VALUES each"),
            ("clipped_steps", "double *", "out: plant steps each joint's torque was clipped by MuJoCo"),
            ("clipped_max", "double *", "out: the largest |requested - applied| torque of each joint (N m)"),
            ("applied_segment", "long long", "in/out: the segment whose bodies the model has (-1: none yet)"),
            ("warning", "long long", "out: the mjWARN_* that stopped the run; -1: none"),
            ("warning_step", "long long", "out: the plant step it happened in"),
        ),
        "the MuJoCo plant of a run (mujoco.c)",
    )


MUJOCO_STRUCT = _struct()
_MujocoStruct = MUJOCO_STRUCT.ctypes_structure()
