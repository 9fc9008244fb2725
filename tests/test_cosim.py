"""Co-simulation of the exported FMUs against the in-process run: ``tarek cosim`` (the pipeline
and plant FMUs through :func:`tarek.simulation.simulate.simulate`'s loop) equals ``tarek run`` bit for bit;
a tunable FMU parameter acts like the same config override; the example master
(examples/fmpy_loop.py) runs and agrees with the in-process run.
"""

import subprocess

import numpy as np
import pytest
from fmu_support import CONFIGS

from tarek.config.build import load_experiment
from tarek.fmu import build_fmu, cosimulate
from tarek.fmu.cosim import FMUInstance


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("version", [2, 3])
def test_cosimulation_equals_in_process_run(config, version):
    overrides = ["duration=0.6"]
    cosim = cosimulate(config, overrides, fmi_version=version).result
    run = load_experiment(config, overrides).run()
    assert cosim.status == run.status == "ok" and cosim.steps == run.steps
    assert np.array_equal(cosim.q, run.q) and np.array_equal(cosim.tau, run.tau)  # bit for bit
    if config == "ch9_tarek":
        assert np.array_equal(cosim.signals["theta_hat"], run.signals["theta_hat"])
        assert "nis" in run.signals and "nis" not in cosim.signals  # not an FMU output: absent, not NaN


def test_tunable_parameter_acts_like_a_config_override(tmp_path):
    path = build_fmu("ch7_pid_test1", tmp_path)
    fmu = FMUInstance(path, {"kp[1]": 150.0, "kp[2]": 150.0, "use_reference_inputs": False})
    try:
        pipeline = load_experiment("ch7_pid_test1", ["controller.kp=150"]).pipeline
        context = pipeline.new_context()
        q = np.deg2rad([25.0, 24.0])
        s = fmu.slave
        for k in range(20):
            t = k * 1e-3
            s.setReal(fmu.refs("q_meas", 2), (q + 1e-3 * k).tolist())
            s.setReal(fmu.refs("v_meas", 2), [0.01, -0.02])
            s.doStep(t, 1e-3)
            expected = pipeline.step(context, t, q + 1e-3 * k, np.array([0.01, -0.02]))
            assert s.getReal(fmu.refs("tau", 2)) == pytest.approx(expected.tolist(), rel=1e-12, abs=1e-12)
    finally:
        fmu.close()


def test_example_master_loop_runs(tmp_path):
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "examples" / "fmpy_loop.py"
    run = subprocess.run(
        [sys.executable, str(script), "ch7_smfc", "--duration", "0.05", "--folder", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    import ast
    import re

    found = re.search(r"ch7_smfc: 500 steps of 0.0001 s; final q = (\[.*?\]) rad, tau = (\[.*?\]) N m", run.stdout)
    assert found, run.stdout
    q, tau = (ast.literal_eval(group) for group in found.groups())
    # the same loop in process: row 500 holds q after the 500th step, row 499 the last torque (the whole
    # config's run: a shorter duration would design the SMFC's gains for a smaller region)
    result = load_experiment("ch7_smfc").run()
    assert q == [round(x, 6) for x in result.q[500]]
    assert tau == [round(x, 4) for x in result.tau[499]]


def test_the_cosim_command_couples_fmi3_fmus(tmp_path, capsys):
    """`tarek cosim --fmi-version 3` writes what `tarek run` writes, with the same numbers, and
    keeps the FMUs that ran in its folder; its summary says that FMUs ran (backend fmu-fmi3)."""
    import json

    from fmpy import read_model_description

    from tarek.apps.cli import main

    overrides = ["--set", "duration=0.3"]
    for _ in range(2):  # the second replaces the first's folder, FMUs included
        assert (
            main(
                [
                    "cosim",
                    "ch7_pid_test1",
                    "--fmi-version",
                    "3",
                    "--out",
                    str(tmp_path / "c"),
                    "--no-plots",
                    "--quiet",
                    *overrides,
                ]
            )
            == 0
        )
    assert main(["run", "ch7_pid_test1", "--out", str(tmp_path / "r"), "--no-plots", "--quiet", *overrides]) == 0
    cosim, run = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("c", "r"))
    assert cosim["max_abs_position_error_deg"] == run["max_abs_position_error_deg"]
    assert cosim["max_abs_torque_nm"] == run["max_abs_torque_nm"]
    assert (cosim["backend"], run["backend"]) == ("fmu-fmi3", "compiled")
    fmus = sorted((tmp_path / "c").glob("*.fmu"))
    assert [f.name for f in fmus] == ["ch7_pid_test1_pipeline.fmu", "ch7_pid_test1_plant.fmu"]
    assert [read_model_description(str(f)).fmiVersion for f in fmus] == ["3.0", "3.0"]
    assert "the FMUs that ran: ch7_pid_test1_pipeline.fmu, ch7_pid_test1_plant.fmu" in capsys.readouterr().out
    # a run does not replace a folder with FMUs in it (tarek export-fmu's fmu/ could be one)
    assert main(["run", "ch7_pid_test1", "--out", str(tmp_path / "c"), "--no-plots", "--quiet"]) == 2
    assert "holds files a run does not write (ch7_pid_test1_pipeline.fmu" in capsys.readouterr().err


@pytest.mark.parametrize("version", [2, 3])
def test_an_importer_rebuilds_the_binary_from_sources_with_fmpy(version, fmus, fmus3, tmp_path):
    """fmpy's build_platform_binary (CMake, from <SourceFiles> in FMI 2, buildDescription.xml in
    FMI 3) compiles sources/ into a binary that gives the same run."""
    import zipfile

    from fmpy.build import build_platform_binary

    path = (fmus if version == 2 else fmus3)["ch7_smfc"][0]
    folder = tmp_path / "unzipped"
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    for binary in (folder / "binaries").rglob("*.so"):
        binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "build")
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in folder.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(folder).as_posix())
    assert any((folder / "binaries").rglob("*.so"))
    reference, copy = FMUInstance(path), FMUInstance(rebuilt)
    meas = reference.refs("q_meas", 2) + reference.refs("v_meas", 2)
    for k in range(50):
        for fmu in (reference, copy):
            fmu.set_reals(meas, [0.43 + 1e-4 * k, 0.43, 0.01, -0.02])
            fmu.do_step(k * fmu.dt, fmu.dt)
        assert reference.get_reals(reference.refs("tau", 2)) == copy.get_reals(copy.refs("tau", 2))


def test_the_cosim_of_an_estimator_has_no_nis_column_and_no_nis_warning(tmp_path, capsys):
    """The NIS is not an output of the pipeline FMU: `tarek cosim ch9_tarek` once wrote NaN for
    every nis[1] and then warned that the mean NIS (NaN) put estimator.R in doubt. Now the column
    is absent, filter_nis_mean is null, and there is no NIS warning."""
    import csv
    import json

    from tarek.apps.cli import main

    out = tmp_path / "c"
    assert main(["cosim", "ch9_tarek", "--out", str(out), "--no-plots", "--quiet", "--set", "duration=0.3"]) == 0
    with open(out / "timeseries.csv") as f:
        header = next(csv.reader(f))
    assert "theta_hat[1]" in header and not any(name.startswith("nis") for name in header)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["filter_nis_mean"] is None
    assert not any("NIS" in w for w in summary.get("warnings", []))
    assert "NIS" not in capsys.readouterr().err
