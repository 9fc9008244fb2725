"""Runs that stand alone (issue 28 item 6): a run folder holds its robot's URDF and visual meshes
(``robot/``), so ``tarek animate RUN`` and ``tarek run RUN/config.yaml`` work from another working
folder after the config and the URDF moved; a failing step after the simulation (``--animate``,
the plots) is one error line and the run is still written; Ctrl-C while the outputs are written
stops within a second and leaves the old run or the new one (without its plots), never a mix.
(Kills at random moments of a rewrite are tests/test_run_folder.py's and test_staged_outputs.py's.)"""

import json
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tarek import RobotModel
from tarek.apps.cli import main
from tarek.config import CONFIG_DIR
from tarek.shipped import SHIPPED_ROOT

TAREK = [sys.executable, "-m", "tarek.apps.cli"]


def _stl(path: Path) -> None:
    """A binary STL of one tetrahedron (4 triangles)."""
    corners = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    faces = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *corners[k]) for k in face) + b"\0\0"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def _my_arm(folder: Path) -> Path:
    """my/my_arm_pid.yaml with `robot: my_arm.urdf` beside it: the two-link arm with a visual mesh
    per link, one by a relative path and one by package:// (two files of the same name)."""
    my = folder / "my"
    text = (SHIPPED_ROOT / "urdf" / "two_link_arm.urdf").read_text()
    for link, mesh in (("link1", "meshes/link.stl"), ("link2", "package://my/parts/link.stl")):
        visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
        text = text.replace(f'<link name="{link}">', f'<link name="{link}">{visual}', 1)
    my.mkdir(parents=True)
    (my / "my_arm.urdf").write_text(text)
    _stl(my / "meshes" / "link.stl")
    _stl(my / "parts" / "link.stl")
    config = (CONFIG_DIR / "ch7_pid_test1.yaml").read_text().replace("urdf/two_link_arm.urdf", "my_arm.urdf")
    (my / "my_arm_pid.yaml").write_text(config.replace("duration: 6.28", "duration: 0.5"))
    return my / "my_arm_pid.yaml"


def test_a_run_carries_its_urdf_and_meshes_and_animates_and_replays_from_anywhere(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    config = _my_arm(tmp_path)
    assert main(["run", "my/my_arm_pid.yaml", "--out", "runs/a", "--quiet", "--no-plots", "--animate"]) == 0
    run = tmp_path / "runs" / "a"
    saved = (run / "config.yaml").read_text()
    assert "robot: robot/my_arm.urdf\n" in saved
    assert (run / "animation.html").is_file()  # the case: the animation failed and no run was written
    assert sorted(p.relative_to(run).as_posix() for p in (run / "robot").rglob("*") if p.is_file()) == [
        "robot/meshes/link-2.stl",
        "robot/meshes/link.stl",
        "robot/my_arm.urdf",
    ]
    copy = RobotModel.load(run / "robot" / "my_arm.urdf")  # the same arm
    original = RobotModel.load(config.parent / "my_arm.urdf")
    np.testing.assert_array_equal(copy.standard_parameters(), original.standard_parameters())
    assert copy.joint_names == original.joint_names
    summary = json.loads((run / "summary.json").read_text())

    shutil.move(tmp_path / "my", tmp_path / "moved")  # the config and the URDF are gone
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    capsys.readouterr()
    (run / "animation.html").unlink()
    assert main(["animate", str(run)]) == 0
    assert "warning" not in capsys.readouterr().err  # both meshes were found in the copy
    assert (run / "animation.html").is_file()
    from tarek.apps.animation import _Scene
    from tarek.config import read_yaml, validate

    scene = _Scene(copy, validate(read_yaml(run / "config.yaml"), run / "config.yaml"), run)
    assert scene.meshes is not None and len(scene.meshes["objects"]) == 2

    assert main(["run", str(run / "config.yaml"), "--out", "replay", "--quiet", "--no-plots"]) == 0  # replayed
    again = json.loads((elsewhere / "replay" / "summary.json").read_text())
    assert again["max_abs_position_error_deg"] == summary["max_abs_position_error_deg"]
    assert (elsewhere / "replay" / "robot" / "meshes" / "link-2.stl").is_file()  # copied again from the copy


def test_an_example_robot_data_name_stays_a_name_and_a_shipped_urdf_is_copied(tmp_path):
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.1", "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert "robot: robot/two_link_arm.urdf\n" in (tmp_path / "a" / "config.yaml").read_text()
    size = sum(p.stat().st_size for p in (tmp_path / "a" / "robot").rglob("*") if p.is_file())
    assert size == (SHIPPED_ROOT / "urdf" / "two_link_arm.urdf").stat().st_size  # 1.7 kB, no meshes
    assert main(["run", "generic_pid", "--set", "robot=ur5", "--set", "duration=0.1", "--out", str(tmp_path / "b"),
                 "--quiet", "--no-plots"]) == 0  # fmt: skip
    assert "robot: ur5\n" in (tmp_path / "b" / "config.yaml").read_text()
    assert not (tmp_path / "b" / "robot").exists()
    # a rerun into the folder is allowed: robot/ is a run's own
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.1", "--out", str(tmp_path / "a"), "--quiet"]) == 0


def test_a_mujoco_plant_model_is_carried_too(tmp_path, monkeypatch):
    """A MuJoCo plant's MJCF beside the config is copied into robot/ (config.yaml's plant.model points
    there) and the run replays from elsewhere after the config's folder moved; an MJCF that names
    other files keeps its absolute path."""
    monkeypatch.chdir(tmp_path)
    my = tmp_path / "my"
    my.mkdir()
    shutil.copyfile(SHIPPED_ROOT / "urdf" / "two_link_arm_geared.xml", my / "geared.xml")
    config = (CONFIG_DIR / "ch7_pid_mujoco.yaml").read_text()
    config = config.replace("extends: ch7_pid_test1.yaml", f"extends: {CONFIG_DIR / 'ch7_pid_test1.yaml'}")
    (my / "exp.yaml").write_text(config.replace("urdf/two_link_arm_geared.xml", "geared.xml") + "duration: 0.2\n")
    assert main(["run", "my/exp.yaml", "--out", "runs/a", "--quiet", "--no-plots"]) == 0
    run = tmp_path / "runs" / "a"
    saved = (run / "config.yaml").read_text()
    assert "model: robot/geared.xml\n" in saved and (run / "robot" / "geared.xml").is_file()
    summary = json.loads((run / "summary.json").read_text())
    shutil.move(my, tmp_path / "moved")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(run / "config.yaml"), "--out", "replay", "--quiet", "--no-plots"]) == 0
    again = json.loads((elsewhere / "replay" / "summary.json").read_text())
    assert again["max_abs_position_error_deg"] == summary["max_abs_position_error_deg"]

    from tarek.outputs.results import _standalone_plant_model

    with_mesh = tmp_path / "mesh.xml"
    with_mesh.write_text('<mujoco><asset><mesh name="m" file="part.stl"/></asset></mujoco>')
    assert _standalone_plant_model(str(with_mesh), None, tmp_path / "b") == str(with_mesh.resolve())
    assert _standalone_plant_model("ur5", None, tmp_path / "b") == "ur5"


def _only_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("tarek: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_failing_animation_is_one_line_and_the_run_is_written(tmp_path, monkeypatch, capsys):
    """The issue's case: `--animate` failed after the simulation and no run was written at all."""
    import tarek.apps.animation as animation

    def broken(run_dir, out=None, fps=30.0):
        (Path(run_dir) / "animation.html").write_text("half a page")  # what it wrote is removed
        raise RuntimeError("no WebGL in this browser\nsecond line")

    monkeypatch.setattr(animation, "write_animation", broken)
    out = tmp_path / "run"
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.3", "--out", str(out), "--quiet", "--animate"]) == 2
    captured = capsys.readouterr()
    line = _only_error_line(captured.err)
    assert (
        line == f"tarek: error: --animate failed: RuntimeError: no WebGL in this browser; the run is written in {out}"
    )
    assert {"summary.json", "timeseries.csv", "config.yaml", "positions.png"} <= {p.name for p in out.iterdir()}
    assert not (out / "animation.html").exists() and "wrote" in captured.out
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging or lock left

    monkeypatch.undo()  # the real animation, failing on a tarek error: no exception type in the line
    monkeypatch.setattr(animation, "_meshcat_viewer", _raise_config_error)
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.3", "--out", str(out), "--quiet", "--animate"]) == 2
    assert _only_error_line(capsys.readouterr().err).startswith("tarek: error: --animate failed: tarek animate needs")
    assert (out / "summary.json").is_file()


def _raise_config_error():
    from tarek.errors import ConfigError

    raise ConfigError("tarek animate needs the meshcat package: pip install meshcat")


def test_failing_plots_are_one_line_and_the_run_is_written_without_them(tmp_path, monkeypatch, capsys):
    import tarek.outputs.results as results

    def broken(result, folder, *args):
        (Path(folder) / "positions.png").write_bytes(b"half")
        raise ValueError("Image size of 100000x4 pixels is too large")

    monkeypatch.setattr(results, "write_plots", broken)
    out = tmp_path / "run"
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.3", "--out", str(out), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert _only_error_line(captured.err) == (
        f"tarek: error: the plots failed: ValueError: Image size of 100000x4 pixels is too large; "
        f"the run is written in {out}"
    )
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "robot", "summary.json", "timeseries.csv"]
    assert "and plots" not in captured.out


def _staged(out: Path) -> list[Path]:
    return list(out.parent.glob(f".{out.name}.tmp-*/{out.name}"))


def _wait_for(predicate, proc, timeout=120.0):
    start = time.monotonic()
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < timeout
        time.sleep(0.002)


def _old_run(out: Path) -> dict[str, bytes]:
    assert main(["run", "ch7_pid_test1", "--set", "duration=0.2", "--out", str(out), "--quiet"]) == 0
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}


def test_ctrl_c_during_the_plots_keeps_the_run_without_them_within_a_second(tmp_path):
    out = tmp_path / "run"
    _old_run(out)
    proc = subprocess.Popen([*TAREK, "run", "ch7_pid_test1", "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    _wait_for(lambda: any(list(s.glob("*.png")) for s in _staged(out)), proc)  # the first plot is written
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 1.0 and proc.returncode == 130
    assert err.decode().splitlines()[-1] == f"tarek: interrupted in the plots: kept the run without the plots in {out}"
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "robot", "summary.json", "timeseries.csv"]
    assert json.loads((out / "summary.json").read_text())["steps"] == 6280  # the new run, whole
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_ctrl_c_while_the_time_series_is_written_keeps_the_old_run_within_a_second(tmp_path):
    """The time series is made slow (a Python loop of 50 s) so that the signal lands in it."""
    out = tmp_path / "run"
    old = _old_run(out)
    slow = (
        "import sys, time, tarek.outputs.results as r\n"
        "def slow(*a, **k):\n"
        "    print('writing', flush=True)\n"
        "    end = time.monotonic() + 50\n"
        "    while time.monotonic() < end: pass\n"
        "r.write_timeseries = slow\n"
        "from tarek.apps.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", slow, "run", "ch7_pid_test1", "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    assert proc.stdout is not None and proc.stdout.readline() == b"writing\n"
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 1.0 and proc.returncode == 130
    assert err.decode().splitlines()[-1] == "tarek: interrupted"
    assert {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()} == old
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_tarek_cosim_also_keeps_its_run_when_the_plots_fail(tmp_path, monkeypatch, capsys):
    import tarek.outputs.results as results

    def broken(*args):
        raise ValueError("no plots today")

    monkeypatch.setattr(results, "write_plots", broken)
    out = tmp_path / "cosim"
    assert main(["cosim", "ch7_pid_test1", "--set", "duration=0.2", "--out", str(out), "--quiet"]) == 2
    line = _only_error_line(capsys.readouterr().err)
    assert line == f"tarek: error: the plots failed: ValueError: no plots today; the run is written in {out}"
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "timeseries.csv", "config.yaml", "robot"} <= names and any(
        n.endswith(".fmu") for n in names
    )
    assert not any(n.endswith(".png") for n in names)


def test_ctrl_c_while_a_long_csv_is_written_acts_within_a_second(tmp_path):
    """600 000 rows (ch7_smfc for 60 s, a 200 MB CSV written in 2 s): the CSV is written in slices,
    so Ctrl-C acts between two (before, in one pyarrow call, it waited 1.1 to 1.4 s for its end)."""
    out = tmp_path / "run"
    old = _old_run(out)
    command = [*TAREK, "run", "ch7_smfc", "--set", "duration=60", "--out", str(out), "--quiet", "--no-plots"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for(lambda: any((s / "timeseries.csv").exists() for s in _staged(out)), proc)
    time.sleep(0.3)  # well into the file
    assert proc.poll() is None, "the CSV was written already"
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 1.0 and proc.returncode == 130
    assert err.decode().splitlines()[-1] == "tarek: interrupted"
    assert {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()} == old
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_an_older_run_folder_without_its_urdf_says_where_to_animate_it_from(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _my_arm(tmp_path)
    assert main(["run", "my/my_arm_pid.yaml", "--out", "old", "--quiet", "--no-plots"]) == 0
    shutil.rmtree(tmp_path / "old" / "robot")  # as tarek wrote it before: the config's relative path
    config = tmp_path / "old" / "config.yaml"
    config.write_text(config.read_text().replace("robot: robot/my_arm.urdf", "robot: my_arm.urdf"))
    capsys.readouterr()
    assert main(["animate", "old"]) == 2
    err = capsys.readouterr().err
    assert _only_error_line(err).startswith("tarek: error: old: URDF file not found: 'my_arm.urdf' (looked in")
    assert "run tarek animate from the folder that run was started in" in err
