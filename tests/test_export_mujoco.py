"""The exported real-time block (tarek export-controller) driving MuJoCo reproduces ``tarek run``
with ``engine: mujoco`` bit for bit.

``mujoco_block_harness.c`` is a C program with no Python in it: it loads the model tarek's MuJoCo
plant simulates from its MJB (``mj_saveModel`` of the plant's ``MjModel``, made before the run:
the URDF loader's exact inertials, the config's armature, damping, integrator and timestep are in
it), steps the exported block at the control period through its public API (startup, reinit,
do_step) and holds its torque over ``substeps`` MuJoCo steps through ``tarek_mujoco_advance``, the
plant code of tarek's own compiled loop (``tarek/codegen/c/mujoco.c``, one piece of code for both).
It is fed what ``tarek run`` gives its loop (the initial state, the noise rows, the event
segments, the joint map), compiled with the block's shipped flags (its Makefile's) and linked
against the ``mujoco`` wheel's libmujoco; every recorded series must equal the run's exactly."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tarek.blocks.layout import loop_row_layout
from tarek.codegen.compiler import FLAGS, c_compiler
from tarek.codegen.sources import loop_sources
from tarek.config.build import load_experiment
from tarek.deploy import export_controller
from tarek.deploy.export import BUILD_FLAGS
from tarek.simulation.mujoco_plant import MujocoLoop

mujoco = pytest.importorskip("mujoco")
pytestmark = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")

CC = c_compiler() or "cc"
HARNESS = Path(__file__).parent / "mujoco_block_harness.c"
#: the block's shipped build (export.py's Makefile: CFLAGS and -fPIC)
BLOCK_FLAGS = [*BUILD_FLAGS, "-fPIC"]


def _run(cmd, **kwargs) -> str:
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, done.stderr + done.stdout
    return done.stdout


def _harness(experiment, folder: Path, tmp: Path) -> Path:
    """The harness program for ``experiment``'s block exported into ``folder``."""
    name = json.loads((folder / "manifest.json").read_text())["name"]
    engine = experiment.plant.loop_engine()
    mujoco_include, link = engine.flags()[0], engine.flags()[1:]
    loop, src, include = tmp / "loop", folder / "src", f"-I{folder / 'include'}"
    loop.mkdir()
    sources = loop_sources(experiment.pipeline, experiment.plant, engine)
    for file in ("workspace.h", "loop.h", "layout.h", "generated.h", "mujoco.c"):  # the plant's code, its header
        (loop / file).write_text(sources[file])
    loop_flags = [f for f in FLAGS if f != "-shared"]  # as tarek run compiles mujoco.c
    objects = [tmp / "mujoco.o", tmp / "block.o", tmp / "generated.o"]
    plant_only = [*loop_flags, "-DTAREK_MUJOCO_PLANT_ONLY", f"-I{loop}", mujoco_include]
    _run([CC, *plant_only, "-c", loop / "mujoco.c", "-o", objects[0]])
    for source, obj in zip((src / "block.c", src / "generated.c"), objects[1:], strict=True):
        _run([CC, *BLOCK_FLAGS, include, f"-I{src}", "-c", source, "-o", obj])
    defines = [f"-DBLOCK={name}", f"-DBLOCK_UPPER={name.upper()}", f'-DBLOCK_HEADER="{name}.h"']
    exe = tmp / "harness"
    _run([CC, *BLOCK_FLAGS, *defines, f"-I{loop}", include, mujoco_include, HARNESS, *objects, "-o", exe, *link, "-lm"])
    return exe


def _inputs(experiment, loop_call: dict) -> bytes:
    """What ``tarek run`` gave its compiled loop, in the harness's INPUT format."""
    plant = experiment.plant
    starts, bodies, disturbances = plant.segments()
    substeps = int(round(experiment.pipeline.dt / plant.dt))
    steps, noise = loop_call["steps"], np.ascontiguousarray(loop_call["noise"], dtype=float)
    assert noise.shape[0] == steps
    ints = [
        np.array([steps, substeps, len(starts), len(plant._bodies)]),
        plant.qpos,
        plant.dof,
        plant.actuator,
        np.array(plant._bodies),
        starts,
    ]
    doubles = [loop_call["q0"], loop_call["v0"], plant.ctrl_scale, plant.step_parameters(), bodies, disturbances, noise]
    return b"".join(np.ascontiguousarray(a, dtype=np.int64).tobytes() for a in ints) + b"".join(
        np.ascontiguousarray(a, dtype=float).tobytes() for a in doubles
    )


def _saved_model(experiment, path: Path) -> Path:
    """The MJB of the model ``experiment``'s MuJoCo plant simulates (before any run of it)."""
    mujoco.mj_saveModel(experiment.plant.model, str(path), None)
    return path


def _harness_run(exe: Path, model: Path, inputs: bytes, experiment, tmp: Path) -> dict[str, np.ndarray]:
    (tmp / "input.bin").write_bytes(inputs)
    rows, warning = (int(w) for w in _run([exe, model, tmp / "input.bin", tmp / "output.bin"], cwd=tmp).split())
    assert warning == -1  # MuJoCo found no step unstable
    row, record = loop_row_layout(experiment.plant.n), experiment.pipeline.record_layout
    table = np.fromfile(tmp / "output.bin").reshape(rows, row.size + record.size)
    return {**row.split(table[:, : row.size]), **record.split(table[:, row.size :])}


def _reference(experiment, monkeypatch) -> tuple:
    """``tarek run`` of ``experiment`` (its compiled MuJoCo loop) and what it gave the loop."""
    call: dict = {}
    original = MujocoLoop.run

    def spy(self, steps, q0, v0, noise, *args, **kwargs):
        call.update(steps=steps, q0=np.array(q0, float), v0=np.array(v0, float), noise=np.array(noise, float))
        return original(self, steps, q0, v0, noise, *args, **kwargs)

    monkeypatch.setattr(MujocoLoop, "run", spy)
    result = experiment.run()
    monkeypatch.undo()
    assert result.backend == "compiled" and result.status == "ok"
    return result, call


def _assert_equal(harness: dict[str, np.ndarray], reference) -> None:
    assert len(harness["q"]) == len(reference.t) > 1000  # the whole run
    for what in ("q", "v", "tau", "q_meas", "v_meas", "q_ref", "v_ref"):
        a, b = harness[what], getattr(reference, what)
        assert np.array_equal(a, b), (what, float(np.max(np.abs(a - b))))
    for key in reference.signals:
        assert np.array_equal(harness[key], reference.signals[key]), key


def _equivalent(config: str, overrides: list[str], tmp: Path, monkeypatch):
    experiment = load_experiment(config, overrides)
    model = _saved_model(experiment, tmp / "model.mjb")
    folder = export_controller(config, tmp / "block", overrides=overrides)
    exe = _harness(experiment, folder, tmp)
    reference, call = _reference(experiment, monkeypatch)
    inputs = _inputs(experiment, call)
    _assert_equal(_harness_run(exe, model, inputs, experiment, tmp), reference)
    return experiment, exe, inputs, reference


@pytest.mark.parametrize("config", ["ch7_smfc_mujoco", "ch9_tarek_mujoco", "ch7_smc_mujoco", "ch7_pid_mujoco"])
def test_block_driving_mujoco_reproduces_tarek_run_bit_for_bit(config, tmp_path, monkeypatch):
    # the whole 6.28 s run at 10 kHz (62 800 control and MuJoCo RK4 steps)
    _equivalent(f"configs/{config}.yaml", [], tmp_path, monkeypatch)


#: 1 kHz control over 10 MuJoCo steps, noise, a payload and a disturbance, a torque limit that
#: acts on both joints, and the plant overrides of the model (armature, damping, integrator)
EVERYTHING = [
    "measurement.position_noise_deg=0.01",
    "measurement.velocity_noise_deg_s=0.1",
    "events=[{type: payload, link: link2, mass_kg: 0.8, start_s: 1.0, end_s: 2.5},"
    " {type: disturbance, torque_nm: [3.0, -1.5], start_s: 1.5, end_s: 3.0}]",
    "plant.torque_limit_nm=[29, 7.8]",
    "plant.armature=[0.2, 0.08]",
    "plant.damping=0.3",
    "plant.integrator=implicitfast",
]


def test_events_noise_substeps_and_overrides_are_reproduced(tmp_path, monkeypatch):
    config = "configs/ch7_pid_mujoco.yaml"
    experiment, exe, inputs, reference = _equivalent(config, EVERYTHING, tmp_path, monkeypatch)
    assert np.any(reference.q_meas != reference.q)  # noisy
    assert np.all(np.any(np.abs(reference.tau) > [29, 7.8], axis=0))  # the limit clipped both joints' torque
    assert len(experiment.plant.segments()[0]) == 5  # four event changes: the segments are stepped through
    # the check can fail: the same block and inputs on the model without the plant overrides differ
    plain = load_experiment(config, [o for o in EVERYTHING if not o.startswith("plant.")])
    other = _harness_run(exe, _saved_model(plain, tmp_path / "plain.mjb"), inputs, experiment, tmp_path)
    assert np.max(np.abs(other["q"] - reference.q)) > 1e-4
