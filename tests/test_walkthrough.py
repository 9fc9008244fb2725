"""The Python API walkthrough (examples/walkthrough.py, a notebook in percent format) runs, and
what it shows holds: experiments made from objects equal the same experiments from a config,
and the co-simulation of the exported FMUs equals the in-process run."""

import runpy
from pathlib import Path

import numpy as np

import tarek
from tarek.config.build import load_experiment

WALKTHROUGH = Path(__file__).resolve().parent.parent / "examples" / "walkthrough.py"


def test_the_walkthrough_runs_and_its_claims_hold(tmp_path, monkeypatch):
    monkeypatch.setenv("TAREK_WALKTHROUGH_OUT", str(tmp_path))
    namespace = runpy.run_path(str(WALKTHROUGH), run_name="__main__")
    results, summaries = namespace["results"], namespace["summaries"]
    assert all(s.ok for s in summaries.values())
    pid, smfc = (max(summaries[k].max_abs_position_error_deg) for k in ("PID", "SMFC"))
    assert smfc < pid / 100  # the SMFC tracks two orders of magnitude better here
    assert np.array_equal(namespace["cosim"].q, results["SMFC"].q)  # the FMUs give the same run
    assert namespace["mujoco_run"].backend == "compiled" and namespace["engines"] < 1e-6  # MuJoCo: the same arm
    assert (tmp_path / "position_errors.png").stat().st_size > 10_000
    assert (tmp_path / "walkthrough_smfc_pipeline.fmu").exists()
    assert namespace["table"].num_rows == results["SMFC"].steps
    assert namespace["table"].column("q[2]").to_numpy().tolist() == results["SMFC"].q[:, 1].tolist()


def test_an_experiment_from_objects_equals_the_same_experiment_from_its_config():
    """ch7_pid_test1 built by hand (the URDF arm, the estimated masses, the difficult trajectory,
    the PID at 1 kHz, RK4 at 10 kHz) gives the config's run bit for bit."""
    config = load_experiment("ch7_pid_test1", ["duration=0.5"])
    robot = tarek.RobotModel.load("urdf/two_link_arm.urdf")
    estimate = robot.with_link_masses({"link1": 2.5, "link2": 2.5})
    trajectory = tarek.JointTrajectory([tarek.Difficult(np.deg2rad(15.0), np.deg2rad(5.0))] * 2)
    pid = tarek.PIDComputedTorque(estimate, kp=100.0, kd=20.0, ki=500.0, dt=1e-3)
    made = tarek.Experiment(tarek.Plant(robot, dt=1e-4), tarek.Pipeline(pid, trajectory), 0.5)
    a, b = config.run(), made.run()
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    summary = tarek.summarize(b, made)
    assert summary.config == "experiment" and summary.controller == "pid" and summary.ok
    assert summary.max_abs_position_error_deg == tarek.summarize(a, config).max_abs_position_error_deg


def test_an_experiment_from_objects_writes_the_outputs_of_a_run(tmp_path):
    from tarek.outputs.results import write_outputs

    robot = tarek.RobotModel.load("urdf/two_link_arm.urdf")
    pid = tarek.PIDComputedTorque(robot, kp=100.0, kd=20.0, ki=0.0, dt=1e-3)
    experiment = tarek.Experiment(
        tarek.Plant(robot, dt=1e-4), tarek.Pipeline(pid, tarek.JointTrajectory([tarek.Constant(0.3)] * 2)), 0.2
    )
    summary = write_outputs(experiment.run(), experiment, tmp_path, plots=False)
    assert summary.ok and summary.message == "ok"
    assert {p.name for p in tmp_path.iterdir()} == {"summary.json", "timeseries.csv"}  # no config to write back


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    """The code block of the README's "From Python" section, as written."""
    readme = (WALKTHROUGH.parents[1] / "README.md").read_text()
    section = readme.split("## From Python", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["run"].summary.ok and namespace["table"].num_rows == 3000
    assert namespace["fmu"].exists()
