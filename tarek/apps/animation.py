"""``tarek animate``: a self-contained 3D replay of a run in the browser, drawn by MeshCat.

The page holds MeshCat's viewer (its JavaScript bundle, from the ``meshcat`` package), the arm's
geometry and one transform per object and frame, all inline: it opens offline, with no network
request. The arm is drawn from its URDF's visual meshes where it has them (example-robot-data's
arms) and as cylinders between the joints with spheres at the centres of mass where it has none
(``urdf/two_link_arm.urdf``). A translucent ghost of simple link geometry follows the reference
q_ref(t), and a payload, while it is carried, is a sphere at its link.

Frames are the run's rows decimated to the display rate (30 per second by default), so a 10 kHz
run gives a small file. The page shows play/pause, a time slider, a speed selector, and the
current time and tracking error; ``window.tarek`` exposes the frames, ``seek(t)`` and the joint
positions shown (the hook the browser tests read).
"""

from __future__ import annotations

import base64
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import umsgpack

from tarek.config import ExperimentConfig, read_yaml, validate
from tarek.config.build import link_key
from tarek.dynamics.model import RobotModel
from tarek.dynamics.urdf import read_urdf, resolve_urdf
from tarek.errors import ConfigError, ModelError
from tarek.outputs.timeseries import TIMESERIES, read_timeseries

#: the page: MeshCat's viewer, the objects, the frames and the controls ({title}, {commands}, {data}, {viewer_js})
_TEMPLATE = Path(__file__).with_name("animation.html")

__all__ = ["write_animation", "DISPLAY_FPS"]

DISPLAY_FPS = 30.0
_ROBOT_COLOR, _GHOST_COLOR, _PAYLOAD_COLOR = 0x8899AA, 0x33CC66, 0xDD5522


def write_animation(run_dir: str | Path, out: str | Path | None = None, fps: float = DISPLAY_FPS) -> Path:
    """Write the animation of the run in ``run_dir`` (its ``config.yaml`` and time series) to
    ``out`` (default ``run_dir/animation.html``); returns the file."""
    run_dir = Path(run_dir)
    config = _config(run_dir)
    copied = run_dir / config.robot
    if copied.is_file():  # the run folder's own copy (robot/...), whatever the working folder holds
        config = config.model_copy(update={"robot": str(copied.resolve())})
    series = _timeseries(run_dir)
    try:
        robot = RobotModel.load(
            config.robot, locked_joints=config.locked_joints, gravity=config.gravity, base_dir=run_dir
        )
    except ModelError as exc:
        if not str(exc).startswith("URDF file not found"):
            raise
        raise ModelError(
            f"{run_dir}: {exc}; a run folder written before tarek copied the URDF into it (robot/) keeps the "
            "config's relative path: run tarek animate from the folder that run was started in"
        ) from None
    n = robot.n
    missing = [
        name for name in ("time", *(f"{s}[{i + 1}]" for s in ("q", "q_ref") for i in range(n))) if name not in series
    ]
    if missing:
        raise ConfigError(f"{run_dir}: the time series lacks {', '.join(missing)}")
    t = series["time"]
    rows = _frames(t, fps)
    q = np.column_stack([series[f"q[{i + 1}]"] for i in range(n)])[rows]
    q_ref = np.column_stack([series[f"q_ref[{i + 1}]"] for i in range(n)])[rows]
    scene = _Scene(robot, config, run_dir)
    page = _page(scene, t[rows], q, q_ref, config)
    target = run_dir / "animation.html" if out is None else Path(out)
    target.write_text(page)
    return target


def _config(run_dir: Path) -> ExperimentConfig:
    file = run_dir / "config.yaml"
    if not file.is_file():
        raise ConfigError(f"{run_dir}: no config.yaml (is it a folder written by tarek run?)")
    return validate(read_yaml(file), file)


def _timeseries(run_dir: Path) -> dict[str, np.ndarray]:
    for name in TIMESERIES.values():
        if (run_dir / name).is_file():
            return read_timeseries(run_dir / name)
    raise ConfigError(f"{run_dir}: no {' or '.join(TIMESERIES.values())} (is it a folder written by tarek run?)")


def _frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Rows nearest to the display instants 0, 1/fps, ... up to the last row."""
    if t.size == 0:
        raise ConfigError("the run has no rows to animate")
    instants = np.arange(0.0, t[-1] + 0.5 / fps, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(t, instants), 0, t.size - 1))


class _Scene:
    """The objects of the page (MeshCat paths) and how to place them at a configuration."""

    def __init__(self, robot: RobotModel, config: ExperimentConfig, run_dir: Path):
        self.robot = robot
        self.commands: list[dict] = []
        self.meshes = _visual_meshes(robot, config, run_dir)
        self.reach = max(0.3, float(np.max(np.abs(self._joint_origins(np.zeros(robot.n))))) * 2.0)
        radius = 0.02 * self.reach
        if self.meshes is None:
            self._simple("tarek/robot", radius, _ROBOT_COLOR, 1.0)
        else:
            for k, (geometry, color) in enumerate(self.meshes["objects"]):
                self._add(f"tarek/robot/{k}", geometry, color, 1.0)
        if self.meshes is None:
            self._simple("tarek/ghost", 1.4 * radius, _GHOST_COLOR, 0.35)
        else:  # a thin skeleton beside the meshes
            self._simple("tarek/ghost", 0.6 * radius, _GHOST_COLOR, 0.45, spheres=0.45)
        self.payloads = [e for e in config.events if e.type == "payload"]
        for k, e in enumerate(self.payloads):
            size = radius * (2.0 + 1.8 * min(abs(e.mass_kg) + 2.0, 10.0) ** (1 / 3))  # around the link's own sphere
            self._add(
                f"tarek/payload/{k}",
                {"type": "SphereGeometry", "radius": size, "widthSegments": 24, "heightSegments": 16},
                _PAYLOAD_COLOR,
                1.0,
            )

    # -------------------------------------------------------------- objects
    def _add(self, path: str, geometry: dict, color: int, opacity: float) -> None:
        geometry = {"uuid": f"g-{path}", **geometry}
        material = {
            "uuid": f"m-{path}",
            "type": "MeshLambertMaterial",
            "color": color,
            "opacity": opacity,
            "transparent": opacity < 1,
            "side": 2,
            "depthWrite": opacity >= 1,
        }
        obj = {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [geometry],
            "materials": [material],
            "object": {
                "uuid": f"o-{path}",
                "type": "Mesh",
                "geometry": geometry["uuid"],
                "material": material["uuid"],
                "matrix": list(np.eye(4).flatten()),
            },
        }
        self.commands.append({"type": "set_object", "path": f"/meshcat/{path}", "object": obj})

    def _simple(self, prefix: str, radius: float, color: int, opacity: float, spheres: float = 1.0) -> None:
        """Cylinders from each joint to the next (or to its body's centre of mass), spheres at the centres
        (their size grows with the body's mass, times ``spheres``)."""
        for j in range(1, self.robot.model.njoints):
            self._add(
                f"{prefix}/link{j}",
                {
                    "type": "CylinderGeometry",
                    "radiusTop": radius,
                    "radiusBottom": radius,
                    "height": 1.0,
                    "radialSegments": 24,
                },
                color,
                opacity,
            )
            mass = self.robot.model.inertias[j].mass
            size = spheres * radius * (1.2 + 1.3 * min(mass, 5.0) ** (1 / 3))
            self._add(
                f"{prefix}/mass{j}",
                {"type": "SphereGeometry", "radius": size, "widthSegments": 24, "heightSegments": 16},
                color,
                opacity,
            )

    # -------------------------------------------------------------- placement
    def _joint_origins(self, q: np.ndarray) -> np.ndarray:
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q)
        return np.array([data.oMi[j].translation for j in range(1, model.njoints)])

    def simple_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """Column-major 4x4 matrices of the simple geometry at ``q`` (links then masses, per joint)."""
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q)
        out = []
        for j in range(1, model.njoints):
            start = data.oMi[j].translation
            children = [k for k in range(j + 1, model.njoints) if model.parents[k] == j]
            com = data.oMi[j].act(model.inertias[j].lever)
            end = data.oMi[children[0]].translation if children else com
            out += [_segment(start, end), _translation(com)]
        return out

    def mesh_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        meshes = self.meshes
        assert meshes is not None
        full = meshes["full_q"](q)
        model, data, geoms, gdata = meshes["model"], meshes["data"], meshes["geometry"], meshes["geometry_data"]
        pin.forwardKinematics(model, data, full)
        pin.updateGeometryPlacements(model, data, geoms, gdata)
        out = []
        for k, _ in enumerate(meshes["objects"]):
            g = geoms.geometryObjects[meshes["indices"][k]]
            matrix = gdata.oMg[meshes["indices"][k]].homogeneous @ np.diag([*g.meshScale, 1.0])
            out.append(matrix)
        return out

    def payload_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q)
        out = []
        for e in self.payloads:
            j = self.robot.joint_id(link_key(e.link))
            where = model.inertias[j].lever if e.position_m is None else np.asarray(e.position_m, float)
            out.append(_translation(data.oMi[j].act(where)))
        return out


def _segment(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A unit cylinder (axis y, height 1, centred) stretched from ``a`` to ``b``."""
    d = b - a
    length = float(np.linalg.norm(d))
    y = d / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = x, y * max(length, 1e-6), z
    matrix[:3, 3] = 0.5 * (a + b)
    return matrix


def _translation(p: np.ndarray) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = p
    return matrix


def _warn(text: str) -> None:
    print(f"tarek: warning: {text}", file=sys.stderr)


def _visual_meshes(robot: RobotModel, config: ExperimentConfig, run_dir: Path) -> dict | None:
    """The URDF's visual meshes on its full model (locked joints at neutral), or None without any."""
    urdf = resolve_urdf(config.robot, run_dir)
    if urdf is None:
        from tarek.dynamics.urdf import example_robot_urdf

        urdf = Path(example_robot_urdf(config.robot)).resolve()
    packages = [str(p) for p in Path(urdf).resolve().parents]
    try:
        model, text = read_urdf(urdf)  # continuous joints as revolute: one position per joint, as the robot's
        visual = pin.GeometryType.VISUAL
        if text is None:
            geometry = pin.buildGeomFromUrdf(model, str(urdf), visual, package_dirs=packages)
        else:
            geometry = pin.buildGeomFromUrdfString(model, text, visual, package_dirs=packages)
    except (ValueError, RuntimeError, ModelError) as exc:
        reason = str(exc).strip().splitlines()[0][:200]
        _warn(f"the visual meshes of {urdf.name} cannot be read ({reason}): the arm is drawn as a skeleton")
        return None
    objects, indices, missing, unsupported = [], [], [], []
    for k, g in enumerate(geometry.geometryObjects):
        path = Path(g.meshPath) if g.meshPath else None
        if path is None or not path.is_file():
            missing.append(g.meshPath or g.name)
            continue
        if path.suffix.lower() not in (".dae", ".stl", ".obj"):
            unsupported.append(path.name)
            continue
        if path.suffix.lower() == ".stl":
            data: object = umsgpack.Ext(0x12, path.read_bytes())  # Uint8Array, as meshcat sends STL
        else:
            data = path.read_text()
        color = g.meshColor
        rgb = int(color[0] * 255) << 16 | int(color[1] * 255) << 8 | int(color[2] * 255)
        objects.append(
            (
                {"type": "_meshfile_geometry", "format": path.suffix.lower()[1:], "data": data},
                rgb if color[3] > 0 and rgb else _ROBOT_COLOR,
            )
        )
        indices.append(k)
    if missing or unsupported:
        parts = ([f"missing: {', '.join(missing[:5])}"] if missing else []) + (
            [f"not .dae, .stl or .obj: {', '.join(unsupported[:5])}"] if unsupported else []
        )
        total = len(geometry.geometryObjects)
        drawn = "the arm is drawn as a skeleton" if not objects else "the others are drawn"
        undrawn = f"{total - len(objects)} of the {total} visual meshes of {urdf.name} are not drawn"
        _warn(f"{undrawn} ({'; '.join(parts)}); {drawn}")
    if not objects:
        return None
    names = robot.joint_names
    if any(not model.existJointName(name) for name in names):
        raise ModelError(f"{urdf}: the visual model's joints differ from the robot's")
    full_index = {name: model.joints[model.getJointId(name)].idx_q for name in names}
    neutral = pin.neutral(model)

    def full_q(q: np.ndarray) -> np.ndarray:
        out = neutral.copy()
        for i, name in enumerate(names):
            out[full_index[name]] = q[i]
        return out

    return {
        "objects": objects,
        "indices": indices,
        "model": model,
        "data": model.createData(),
        "geometry": geometry,
        "geometry_data": pin.GeometryData(geometry),
        "full_q": full_q,
    }


def _page(scene: _Scene, t: np.ndarray, q: np.ndarray, q_ref: np.ndarray, config: ExperimentConfig) -> str:
    """The HTML: MeshCat's viewer, the objects, the frames and the controls."""
    tracks: dict[str, list] = {}

    def record(paths, matrices):
        for path, m in zip(paths, matrices, strict=True):
            tracks.setdefault(path, []).append([round(float(x), 6) for x in np.asarray(m).T.flatten()])

    joints = range(1, scene.robot.model.njoints)
    simple_paths = [p for j in joints for p in (f"link{j}", f"mass{j}")]
    for k in range(len(t)):
        if scene.meshes is None:
            record([f"tarek/robot/{p}" for p in simple_paths], scene.simple_transforms(q[k]))
        else:
            record([f"tarek/robot/{i}" for i in range(len(scene.meshes["objects"]))], scene.mesh_transforms(q[k]))
        record([f"tarek/ghost/{p}" for p in simple_paths], scene.simple_transforms(q_ref[k]))
        record([f"tarek/payload/{i}" for i in range(len(scene.payloads))], scene.payload_transforms(q[k]))
    carried = [[e.start_s, 1e300 if e.end_s is None else e.end_s] for e in scene.payloads]
    # look at the motion: along the normal of its plane for a planar arm, obliquely otherwise
    points = np.vstack([scene._joint_origins(x) for x in q[:: max(1, len(q) // 60)]] + [np.zeros((1, 3))])
    center = points.mean(axis=0)
    _, spread, axes = np.linalg.svd(points - center)
    view = np.array([1.0, -1.3, 0.7])
    if spread[-1] < 0.05 * spread[1]:
        view = axes[-1] if axes[-1] @ np.array([0.3, -1.0, 0.4]) >= 0 else -axes[-1]
        view = view + np.array([0.0, 0.0, 0.3])
    size = max(0.4, float(np.linalg.norm(points - center, axis=1).max()))
    offset = 2.4 * size * view / np.linalg.norm(view)
    error = np.rad2deg(np.abs(q - q_ref)).max(axis=1)
    data = {
        "t": [round(float(x), 6) for x in t],
        "q": q.tolist(),
        "q_ref": q_ref.tolist(),
        "error_deg": error.tolist(),
        "tracks": tracks,
        "carried": carried,
        "center": center.tolist(),
        "camera": [float(offset[0]), float(offset[2]), float(-offset[1])],  # three.js axes: y up
        "title": f"{config.description or config.robot}",
    }
    commands = "\n".join(f'"{base64.b64encode(umsgpack.packb(c)).decode()}",' for c in scene.commands)
    viewer_js = _meshcat_viewer().read_text()
    # the template's own fields first, the viewer bundle last: no field is looked for inside inserted text
    return (
        _TEMPLATE.read_text()
        .replace("{title}", _escape(data["title"]))
        .replace("{commands}", commands)
        .replace("{data}", json.dumps(data, separators=(",", ":")))
        .replace("{viewer_js}", viewer_js)
    )


def _meshcat_viewer() -> Path:
    """MeshCat's viewer bundle, found without importing the package (which starts loading its server)."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("tarek animate needs the meshcat package: pip install meshcat")
    return Path(next(iter(spec.submodule_search_locations))) / "viewer" / "dist" / "main.min.js"


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
