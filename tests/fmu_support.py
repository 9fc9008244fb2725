"""What the FMU tests share: the configs exported, the steps compared, and a plain fmpy loop over a
pipeline FMU and a plant FMU (the fixtures ``fmus`` and ``fmus3`` in conftest.py build them once)."""

import numpy as np

CONFIGS = ["ch7_smfc", "ch9_tarek"]
STEPS = 1500


def cosimulate_fmus(pipeline, plant, k0, k1, n=2):
    """A plain fmpy loop over steps k0..k1-1: rows of the plant's q, v and the pipeline's tau."""
    q_v = plant.refs("q", n) + plant.refs("v", n)
    meas = pipeline.refs("q_meas", n) + (pipeline.refs("v_meas", n) if "v_meas[1]" in pipeline.vr else [])
    tau_out, tau_in = pipeline.refs("tau", n), plant.refs("tau", n)
    rows = []
    for k in range(k0, k1):
        x = plant.slave.getReal(q_v)
        pipeline.slave.setReal(meas, x[: len(meas)])
        pipeline.slave.doStep(k * pipeline.dt, pipeline.dt)
        tau = pipeline.slave.getReal(tau_out)
        plant.slave.setReal(tau_in, tau)
        plant.slave.doStep(k * pipeline.dt, pipeline.dt)
        rows.append(x + tau)
    return np.array(rows)
