"""The tarek command: every shipped config runs, outputs agree with each other, errors are clean."""

import json
import re

import numpy as np
import pytest

from tarek.apps.cli import main
from tarek.config import shipped_names
from tarek.outputs.timeseries import read_timeseries

SHIPPED = shipped_names()  # identification configs: tests/test_identification.py; sweeps: tests/test_sweep.py


@pytest.mark.parametrize("config", SHIPPED)
def test_every_shipped_config_runs(config, tmp_path):
    assert main(["run", config, "--out", str(tmp_path), "--set", "duration=0.2", "--quiet", "--no-plots"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps"] == int(round(0.2 * summary["control_rate_hz"]))


def test_outputs_agree(tmp_path, capsys):
    assert main(["run", "ch7_pid_test1", "--out", str(tmp_path), "--set", "duration=1.0", "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "robot",
        "controller",
        "duration_s",
        "control_rate_hz",
        "plant_step_s",
        "max_abs_position_error_deg",
        "rms_position_error_deg",
        "max_abs_velocity_error_deg_s",
        "max_abs_torque_nm",
        "wall_time_s",
        "status",
    ):
        assert key in summary
    columns = read_timeseries(tmp_path / "timeseries.csv")
    for j in (1, 2):
        e = np.rad2deg(columns[f"q[{j}]"] - columns[f"q_ref[{j}]"])
        assert np.abs(e).max() == pytest.approx(summary["max_abs_position_error_deg"][j - 1], rel=1e-12)
        assert np.sqrt(np.mean(e**2)) == pytest.approx(summary["rms_position_error_deg"][j - 1], rel=1e-12)
        de = np.rad2deg(columns[f"v[{j}]"] - columns[f"v_ref[{j}]"])
        assert np.abs(de).max() == pytest.approx(summary["max_abs_velocity_error_deg_s"][j - 1], rel=1e-12)
        assert np.abs(columns[f"tau[{j}]"]).max() == pytest.approx(summary["max_abs_torque_nm"][j - 1], rel=1e-12)
    assert summary["duration_s"] == pytest.approx(1.0) and len(columns["time"]) == 1000
    for png in ("positions", "velocities", "position_errors", "velocity_errors", "torques"):
        assert (tmp_path / f"{png}.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "max |q - q_ref| (deg)" in printed and "status: ok" in printed


def test_robot_swap_by_one_override(tmp_path):
    assert (
        main(
            [
                "run",
                "generic_pid",
                "--out",
                str(tmp_path),
                "--set",
                "robot=ur5",
                "--set",
                "duration=0.5",
                "--quiet",
                "--no-plots",
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robot"] == "ur5" and len(summary["max_abs_position_error_deg"]) == 6
    assert max(summary["max_abs_position_error_deg"]) < 2.0


def test_diverged_run_writes_outputs_and_fails(tmp_path, capsys):
    code = main(
        [
            "run",
            "ch7_pid_test1",
            "--out",
            str(tmp_path),
            "--set",
            "divergence.max_position_error_deg=0.5",
            "--quiet",
            "--no-plots",
        ]
    )
    assert code == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"].startswith("diverged at t =")
    assert len(read_timeseries(tmp_path / "timeseries.csv")["time"]) == summary["steps"]


def test_bad_config_is_one_line_error_not_traceback(tmp_path, capsys):
    assert main(["run", "ch7_pid_test1", "--set", "controller.kq=1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "tarek: error:" in err and "controller.kq: unknown key" in err and "Traceback" not in err


def test_info_prints_the_limits_in_the_configs_units_and_the_total_mass(capsys):
    """tarek info: the URDF's limits per joint in degrees (revolute) or metres (prismatic), '-'
    where none is given, and the arm's total mass (two-link arm: 3 + 2 kg, limits of the URDF:
    +-pi rad = +-180 deg, 10 rad/s = 573 deg/s, 200 N m; the Panda's fingers: 0 .. 0.04 m)."""
    assert main(["info", "urdf/two_link_arm.urdf"]) == 0
    out = capsys.readouterr().out
    assert "total mass (kg): 5\n" in out
    assert re.search(r"joint1 +-180 \.\. 180 deg +573 deg/s +200 N m", out), out
    assert main(["info", "panda"]) == 0
    assert re.search(r"panda_finger_joint1 +0 \.\. 0\.04 m +0\.2 m/s +100 N\n", capsys.readouterr().out)


def test_info_prints_base_parameters(capsys):
    assert main(["info", "urdf/two_link_planar.urdf"]) == 0
    out = capsys.readouterr().out
    assert "base inertial parameters (4 of 20 standard)" in out and "Izz_1 + 0.140625 m_2" in out


@pytest.mark.slow
def test_reproduce_regenerates_the_report(tmp_path):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "other.png").write_bytes(b"not reproduce's")  # e.g. docs/figures/robustness_*.png
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "figures" / "other.png").read_bytes() == b"not reproduce's"
    text = (tmp_path / "reproduction.md").read_text()
    for heading in ("## Section 7.2.2", "## Table 7.3", "## Sample rate", "## Section 7.2.3", "## Figures"):
        assert heading in text
    assert "150.4" in text and "99.8" in text
    # simulated numbers: the SMC and SMFC rows of section 7.2.2 are what tarek run gives for the configs
    from tarek.config.build import load_experiment

    for config, label in (("ch7_smc", "SMC"), ("ch7_smfc", "SMFC")):
        result = load_experiment(config).run()
        e = np.rad2deg(result.q - result.q_ref)
        signed = e[np.argmax(np.abs(e), axis=0), [0, 1]]  # the largest error per joint, with its sign
        errors = ", ".join(f"{v:.3g}" for v in signed)
        torques = ", ".join(f"{v:.4g}" for v in np.abs(result.tau).max(axis=0))
        row = next(line for line in text.splitlines() if line.startswith(f"| {label} (tarek) |"))
        assert f"| {errors} |" in row and row.endswith(f"| {torques} |"), row
    for number, (_, config, png) in __import__("tarek.apps.dissertation", fromlist=["FIGURES"]).FIGURES.items():
        assert (tmp_path / "figures" / config / png).is_file(), number


def test_run_without_argument_is_the_tarek_reproduction(tmp_path):
    assert main(["run", "--out", str(tmp_path), "--set", "duration=0.05", "--quiet", "--no-plots"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["config"] == "ch9_tarek.yaml" and summary["theta_names"] == ["p1", "p2", "p3", "p4"]
    assert summary["theta_true"] == pytest.approx([0.24, 0.06, 0.09, 0.0], abs=1e-12)
    columns = read_timeseries(tmp_path / "timeseries.csv")
    assert {"q_hat[1]", "v_hat[2]", "theta_hat[4]", "nis[1]"} <= set(columns)


def test_a_closed_pipe_ends_tarek_info_quietly():
    """``tarek info ur5 | head -4``: the reader goes away; no BrokenPipeError traceback."""
    import subprocess
    import sys

    process = subprocess.Popen(
        [sys.executable, "-m", "tarek.apps.cli", "info", "ur5"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    process.stdout.close()  # before tarek writes its first line
    err = process.stderr.read().decode()
    assert process.wait(timeout=120) == 141
    assert err == ""


@pytest.mark.parametrize(
    "args",
    [
        ["run", "ch7_pid_test1", "--out", "{file}"],
        ["run", "ch7_pid_test1", "--out", "{file}/below"],
        ["cosim", "ch7_pid_test1", "--out", "{file}"],
        ["export-fmu", "ch7_pid_test1", "-o", "{file}"],
        ["export-fmu", "ch7_pid_test1", "-o", "{file}/x.fmu"],
        ["identify", "identify_two_link", "--out", "{file}"],
        ["sweep", "sweep_ch7_payload", "--out", "{file}"],
        ["reproduce", "--out", "{file}"],
    ],
)
def test_an_output_that_is_a_file_is_one_error_before_any_work(tmp_path, capsys, monkeypatch, args):
    import tarek.config.build

    def no_work(*_, **__):
        raise AssertionError("the output was not checked first")

    monkeypatch.setattr(tarek.config.build, "build", no_work)
    file = tmp_path / "a_file"
    file.write_text("keep me")
    assert main([a.format(file=file) for a in args]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert file.read_text() == "keep me"


def test_record_rate_and_parquet_keep_the_summary_of_every_sample(tmp_path):
    """output.record_rate_hz thins the time series, not the metrics; Parquet holds the same numbers as CSV."""
    base = ["run", "ch7_smfc", "--set", "duration=0.5", "--no-plots", "--quiet"]
    assert main([*base, "--out", str(tmp_path / "full")]) == 0
    assert (
        main(
            [
                *base,
                "--out",
                str(tmp_path / "thin"),
                "--set",
                "output.record_rate_hz=1000",
                "--set",
                "output.format=parquet",
            ]
        )
        == 0
    )
    full = json.loads((tmp_path / "full" / "summary.json").read_text())
    thin = json.loads((tmp_path / "thin" / "summary.json").read_text())
    for key in ("max_abs_position_error_deg", "rms_position_error_deg", "max_abs_torque_nm", "steps"):
        assert thin[key] == full[key]
    every = read_timeseries(tmp_path / "full" / "timeseries.csv")
    rows = read_timeseries(tmp_path / "thin" / "timeseries.parquet")
    assert not (tmp_path / "thin" / "timeseries.csv").exists()
    assert len(every["time"]) == full["steps"] == 5000 and len(rows["time"]) == 500
    for name, values in rows.items():
        assert np.array_equal(values, every[name][::10]), name  # exact: CSV numbers round-trip
    from tarek.config import load_config
    from tarek.errors import ConfigError

    with pytest.raises(ConfigError, match="output.record_rate_hz = 20000 is above control_rate_hz = 10000"):
        load_config("ch7_smfc", ["output.record_rate_hz=20000"])


def test_version_and_list(capsys):
    from tarek import __version__

    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"tarek {__version__}"
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "experiments (tarek run NAME):" in out and "identifications (tarek identify NAME):" in out
    assert "ch9_tarek " in out and "identify_tiago " in out and "sweep_ch7_payload " in out


def test_a_config_of_another_kind_names_its_command_and_an_unwritable_output_is_refused_first(capsys):
    assert main(["run", "identify_tiago", "--quiet"]) == 2
    assert "is a config for `tarek identify`: run `tarek identify identify_tiago`" in capsys.readouterr().err
    assert main(["run", "sweep_ch7_payload", "--quiet"]) == 2
    assert "`tarek sweep`" in capsys.readouterr().err
    assert main(["run", "ch7_pid_test1", "--out", "/proc/tarek-out", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tarek: error: --out /proc/tarek-out: cannot write in /proc (") and "running" not in err


@pytest.mark.parametrize(
    "config, overrides",
    [("ch9_tarek", ["duration=100"]), ("ch7_pid_test1", ["duration=600", "backend=vm"])],
    ids=["compiled loop", "vm loop"],
)
def test_ctrl_c_during_a_run_is_one_line_and_exit_130_and_keeps_the_steps_run(tmp_path, config, overrides):
    """SIGINT once the loop runs (the progress bar is the event waited for, not a fixed time): the
    steps run so far are written, with the status interrupted, into a folder that held an earlier run."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    sets = [a for o in overrides for a in ("--set", o)]
    assert main(["run", config, "--out", str(out), "--no-plots", "--quiet", "--set", "duration=0.1"]) == 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "tarek.apps.cli", "run", config, *sets, "--no-plots", "--out", str(out)],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
    )
    seen, deadline = b"", time.time() + 240
    while b"simulating" not in seen and time.time() < deadline and proc.poll() is None:
        seen += proc.stderr.read1(4096)
    assert b"simulating" in seen, seen[-2000:]
    proc.send_signal(signal.SIGINT)
    rest = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130
    assert b"Traceback" not in seen + rest
    assert rest.decode().splitlines()[-1] == f"tarek: interrupted: kept the {_steps(out)} steps run in {out}"
    summary = json.loads((out / "summary.json").read_text())
    total = int(round(float(overrides[0].split("=")[1]) * summary["control_rate_hz"]))
    assert summary["run_status"] == "interrupted" and 0 < summary["steps"] < total
    assert summary["status"].startswith("interrupted at t = ") and f"of {total} control steps" in summary["status"]
    series = read_timeseries(out / "timeseries.csv")
    assert len(series["time"]) == summary["steps"] and np.all(np.isfinite(series["q[1]"]))
    assert series["time"][-1] == pytest.approx((summary["steps"] - 1) / summary["control_rate_hz"])


def _steps(out) -> int:
    return json.loads((out / "summary.json").read_text())["steps"]


def test_vm_without_a_cxx_compiler_or_cached_dynamics_is_one_error_line(tmp_path):
    """backend: vm needs the arm's generated dynamics, which the C++ generator makes: with no
    compiler on PATH and an empty cache the run is one `tarek: error:` line, and no 'Exception
    ignored' traceback of a half-made PipelineStep follows it."""
    import os
    import shutil
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("CC", "CXX")}
    env.update(PATH=str(tmp_path), TAREK_CACHE_DIR=str(tmp_path / "cache"))
    assert shutil.which("g++", path=env["PATH"]) is None
    run = subprocess.run(
        [sys.executable, "-m", "tarek.apps.cli", "run", "ch7_pid_test1", "--set", "backend=vm", "--quiet",
         "--out", str(tmp_path / "out"), "--set", "duration=0.05"],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2
    errors = [line for line in run.stderr.splitlines() if not line.startswith("running ")]
    assert len(errors) == 1 and errors[0].startswith("tarek: error: no C++ compiler found (set CXX or install g++)")
