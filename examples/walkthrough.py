# %% [markdown]
# # tarek from Python: an experiment made of objects
#
# Everything `tarek run` does with a YAML config can be built from Python objects: load an arm,
# choose a trajectory and a controller, assemble a pipeline and a plant, run, compare, plot and
# export the pipeline as an FMU. This file is a notebook in percent format (open it in Jupyter
# with jupytext, in VS Code or in Spyder, or run it as a script); the test suite runs it.
#
# Outputs go to `$TAREK_WALKTHROUGH_OUT` (default `results/walkthrough`).

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tarek  # noqa: E402

OUT = Path(os.environ.get("TAREK_WALKTHROUGH_OUT", "results/walkthrough"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The arm
# The two-link arm of chapter II from tarek's `urdf/` (any URDF path or an example-robot-data
# name such as `"ur5"` works the same). The plant is the URDF's arm (m1 = 3 kg, m2 = 2 kg); the
# controllers get a model with the dissertation's estimated masses (2.5 kg each, Table 7.1).

# %%
robot = tarek.RobotModel.load("urdf/two_link_arm.urdf")
estimate = robot.with_link_masses({"link1": 2.5, "link2": 2.5})
print(robot.name, robot.n, "joints:", robot.joint_names)

# %% [markdown]
# ## The motion
# A smooth Fourier motion on both joints around 15 degrees (SI units: rad, s).

# %%
duration = 3.0
profile = tarek.Fourier(0.5, cos=(np.deg2rad(10.0),))
trajectory = tarek.JointTrajectory([profile] * robot.n, offsets=np.deg2rad([15.0, 15.0]))
plant = tarek.Plant(robot, dt=1e-4)

# %% [markdown]
# ## PID computed torque and sliding mode fuzzy control
# The PID of chapter III at 1 kHz; the SMFC of chapter VI at 10 kHz, its gains computed from the
# mass errors it must tolerate (0.88 and 0.76 kg, Table 7.1) over the region the motion visits.

# %%
pid = tarek.PIDComputedTorque(estimate, kp=100.0, kd=20.0, ki=500.0, dt=1e-3)
pid_run = tarek.Experiment(plant, tarek.Pipeline(pid, trajectory), duration, name="walkthrough_pid")

smfc = tarek.SlidingModeFuzzyController.designed(
    estimate,
    lam=250.0,
    n_layer=[0.025, 0.030],
    dt=1e-4,
    uncertainty=tarek.Uncertainty(mass_error={"link1": 0.88, "link2": 0.76}),
    region=tarek.operating_region(trajectory, duration, margin=0.1),
)
smfc_run = tarek.Experiment(plant, tarek.Pipeline(smfc, trajectory), duration, name="walkthrough_smfc")

results = {"PID": pid_run.run(), "SMFC": smfc_run.run()}
summaries = {"PID": tarek.summarize(results["PID"], pid_run), "SMFC": tarek.summarize(results["SMFC"], smfc_run)}
for label, summary in summaries.items():
    print(f"{label:5} {summary.message}: max |e| = {summary.max_abs_position_error_deg} deg")

# %% [markdown]
# The time series is a pyarrow Table (``.to_pandas()`` makes a DataFrame when pandas is
# installed); its columns are those of `timeseries.csv`.

# %%
table = results["SMFC"].table()
print(table.num_rows, "rows;", ", ".join(table.column_names[:8]), "...")

# %% [markdown]
# ## Compare

# %%
fig, axes = plt.subplots(robot.n, 1, sharex=True, figsize=(7, 5))
for label, result in results.items():
    error = np.abs(np.rad2deg(result.q - result.q_ref))
    for j, ax in enumerate(axes):
        ax.semilogy(result.t[1:], error[1:, j], label=label)  # the first sample is on the trajectory
        ax.set_ylabel(f"|e{j + 1}| (deg)")
        ax.grid(True, which="both", alpha=0.3)
axes[0].legend()
axes[-1].set_xlabel("t (s)")
fig.suptitle("Position error, PID (1 kHz) and SMFC (10 kHz)")
fig.savefig(OUT / "position_errors.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## Export the SMFC pipeline as an FMU and co-simulate it
# `build_fmu` takes the experiment object; `cosimulate` couples the pipeline and plant FMUs with
# fmpy on the same step order, and gives the same run.

# %%
fmu = tarek.build_fmu(smfc_run, OUT)
print("wrote", fmu, f"({fmu.stat().st_size // 1024} KB)")
cosim = tarek.cosimulate(smfc_run).result
worst = np.abs(cosim.q - results["SMFC"].q).max()
print(f"co-simulation vs in-process run: max |dq| = {worst:.3g} rad")

# %% [markdown]
# ## The same pipeline against MuJoCo
# `MujocoPlant` stands where `Plant` does: MuJoCo steps the arm (here the same URDF, its point
# masses kept exactly, MuJoCo's RK4 at the same step), the pipeline is unchanged, and the closed
# loop is still one compiled call ([docs/mujoco.md](../docs/mujoco.md)). On the same arm the two
# engines agree to round-off; an MJCF with armature, damping or motor limits is a plant the
# design never saw.

# %%
mujoco_plant = tarek.MujocoPlant("urdf/two_link_arm.urdf", robot, dt=1e-4, integrator="RK4")
mujoco_run = tarek.Experiment(mujoco_plant, smfc_run.pipeline, duration, name="walkthrough_smfc_mujoco").run()
engines = np.abs(mujoco_run.q - results["SMFC"].q).max()
print(f"SMFC on MuJoCo vs on tarek's plant: max |dq| = {engines:.3g} rad ({mujoco_run.wall_time_s:.3g} s)")
